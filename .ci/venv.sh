# Sourced from the project's root by .ci/run and the scripts it calls: CI's Python tools live in
# a virtual environment under target/ (made on first use), never in the machine's own Python.
# `ci_tool NAME SPEC` installs SPEC from PyPI into it unless NAME is already there.
VENV="$PWD/target/ci-venv"
if [ ! -x "$VENV/bin/python3" ]; then
  python3 -m venv "$VENV"
fi
export PATH="$VENV/bin:$PATH"
ci_tool() {
  [ -x "$VENV/bin/$1" ] || "$VENV/bin/python3" -m pip install --quiet "$2"
}
