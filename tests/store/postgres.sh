#!/usr/bin/env bash
# The system of record in PostgreSQL: Debian's server (installed when missing) started in a
# folder of its own as an unprivileged user on a loopback port, then the store's tests that need
# it (tests/system_of_record.rs, `--ignored`: `cargo test --release` alone needs no database)
# against it; or, given a command, that command instead (tests/scaling/replicas.py: replicas
# sharing the database). Leaves nothing behind.
set -euo pipefail
cd "$(dirname "$0")/../.."
PORT=${PORT:-18260}
BIN=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1 || true)
if [ -z "$BIN" ] || [ ! -x "$BIN/initdb" ]; then
  export DEBIAN_FRONTEND=noninteractive
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends postgresql >/dev/null
  BIN=$(ls -d /usr/lib/postgresql/*/bin | sort -V | tail -1)
fi
# initdb refuses to run as root: as root, the cluster is the `postgres` user's (Debian's).
AS=()
if [ "$(id -u)" -eq 0 ]; then AS=(runuser -u postgres --); fi
work=$(mktemp -d)
chmod 755 "$work"
data="$work/data"
"${AS[@]}" mkdir -p "$data" 2>/dev/null || { mkdir -p "$data"; [ "${#AS[@]}" -eq 0 ] || chown postgres "$data"; }
cleanup() {
  "${AS[@]}" "$BIN/pg_ctl" -D "$data" -m immediate stop >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
"${AS[@]}" "$BIN/initdb" -D "$data" -U gustlimit --auth=trust -E UTF8 >/dev/null
"${AS[@]}" "$BIN/pg_ctl" -D "$data" -l "$data/log" -w \
  -o "-c listen_addresses=127.0.0.1 -c port=$PORT -c unix_socket_directories=$data -c fsync=on" start >/dev/null
"$BIN/createdb" -h 127.0.0.1 -p "$PORT" -U gustlimit gustlimit_test
export GUSTLIMIT_TEST_POSTGRES_URL="postgres://gustlimit@127.0.0.1:$PORT/gustlimit_test"
echo "postgres: $("$BIN/postgres" --version) on 127.0.0.1:$PORT"
if [ "$#" -gt 0 ]; then
  "$@"
else
  cargo test --release --test integration -- system_of_record:: --ignored
fi
