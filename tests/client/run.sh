#!/usr/bin/env bash
# A client generated from the committed openapi/openapi.json by a real generator
# (openapi-python-client, PyPI) must have every operation with no warning, and must call
# /accident-speed and /speed-limits of the running release service. Output under target/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PORT=${PORT:-18211}
source .ci/venv.sh
ci_tool openapi-python-client 'openapi-python-client>=0.29,<0.30'
out=target/client
rm -rf "$out"
mkdir -p "$out"
log=$(openapi-python-client generate --path openapi/openapi.json --meta none \
  --config tests/client/config.yml --output-path "$out/gustlimit_client" 2>&1)
echo "$log"
if grep -qiE 'warning|unable|error' <<<"$log"; then echo "the generator warned"; exit 1; fi
# Every operation of the document has its function.
ops=$(python3 -c 'import json; d=json.load(open("openapi/openapi.json")); print(sum(len(v) for v in d["paths"].values()))')
made=$(find "$out/gustlimit_client/api" -name '*.py' ! -name '__init__.py' | wc -l)
echo "operations: $ops in the document, $made generated"
[ "$ops" = "$made" ] || { echo "operations missing from the client"; exit 1; }
GUSTLIMIT_SERVER__BIND=127.0.0.1 GUSTLIMIT_SERVER__PORT=$PORT GUSTLIMIT_LOG__LEVEL=error target/release/gustlimit serve &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
# Ready once its sites' tables are computed (a few seconds after start-up).
for _ in $(seq 600); do curl -fs "http://127.0.0.1:$PORT/readyz" >/dev/null 2>&1 && break; sleep 0.1; done
PYTHONPATH="$out" python3 tests/client/call.py "http://127.0.0.1:$PORT"
echo "generated client passed"
