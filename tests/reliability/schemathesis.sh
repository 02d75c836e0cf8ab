#!/usr/bin/env bash
# Schema fuzzing: schemathesis (PyPI, v4) against the running release service and its own
# committed openapi/openapi.json, every endpoint, every check, at least 1,000 cases.
#
# positive_data_acceptance included: every body the schema allows is answered, or refused by
# the cost budget alone (422 urn:gustlimit:problem:over-budget; schemathesis.toml accepts 422 for
# that check and schemathesis_hooks.py fails any other 422 to a schema-valid body).
set -euo pipefail
cd "$(dirname "$0")/../.."
PORT=${PORT:-18201}
EXAMPLES=${EXAMPLES:-150}
# HOGS=N runs N busy loops at normal priority beside the service for the whole run (CI: one
# per core), so that the run shows that an admitted request finishes on a busy machine.
HOGS=${HOGS:-0}
source .ci/venv.sh
ci_tool schemathesis 'schemathesis>=4,<5'
# Every solver request's work is bounded by limits.max_steps_per_request: its worst case at
# validation, or (sequential rough-road sampling) its steps as it runs. Here the budget is a
# quarter of a million steps, at most about 0.3 s of one idle core: the solver's threads run at
# nice 10, so beside a busy loop at nice 0 they get about a tenth of a core, and an admitted
# request still finishes within about 3 s, inside the script's 5 s time limit (at half a million
# steps a characteristic-wind request of 0.56 CPU-s did not). Larger requests are refused, or
# stopped, with the documented 422 over-budget problem, which is part of what is fuzzed. The
# road points a request may generate are cut in the same proportion (64 million to 500,000):
# a rough road of 2^20 points (its FFT and interpolation, whatever the steps) took over the 5 s
# beside the busy loops.
# The system of record in a folder of its own, and a key of role ingest that every request
# carries, so that the readings route is fuzzed past its credential (its refusals without one
# are tested in tests/system_of_record.rs).
data=$(mktemp -d)
KEY=schemathesis-key-0123456789abcdef0123456789abcdef
SHA=$(printf %s "$KEY" | sha256sum | cut -d' ' -f1)
GUSTLIMIT_SERVER__BIND=127.0.0.1 GUSTLIMIT_SERVER__PORT=$PORT GUSTLIMIT_LOG__LEVEL=error \
  GUSTLIMIT_SERVER__REQUEST_TIMEOUT_S=5 GUSTLIMIT_LIMITS__MAX_STEPS_PER_REQUEST=250000.0 \
  GUSTLIMIT_LIMITS__MAX_ROAD_POINTS_PER_REQUEST=500000.0 \
  GUSTLIMIT_STORE__PATH="$data/store.sqlite3" \
  GUSTLIMIT_AUTH__KEYS="[{name=\"schemathesis\",role=\"ingest\",sha256=\"$SHA\"}]" \
  target/release/gustlimit serve &
pid=$!
hogs=()
trap 'kill -TERM $pid ${hogs[*]:-} 2>/dev/null; wait $pid 2>/dev/null || true; rm -rf "$data"' EXIT
# Ready once its sites' tables and policy audits are computed (about 10 s of both cores after
# start-up). The busy loops start after that: they stand for a busy machine under the requests,
# and beside them the tables' low-priority thread would take minutes.
ready=0
for _ in $(seq 3000); do
  curl -fs "http://127.0.0.1:$PORT/readyz" >/dev/null 2>&1 && { ready=1; break; }
  sleep 0.1
done
[ "$ready" -eq 1 ] || { echo "schemathesis: the service was not ready within 300 s"; exit 1; }
for _ in $(seq "$HOGS"); do
  timeout 1800 python3 -c 'while True: pass' &
  hogs+=($!)
done
[ "$HOGS" -gt 0 ] && echo "schemathesis: $HOGS busy loops beside the service"
out=$(mktemp)
status=0
SCHEMATHESIS_HOOKS=tests/reliability/schemathesis_hooks.py \
  schemathesis --config-file tests/reliability/schemathesis.toml \
  run openapi/openapi.json --url "http://127.0.0.1:$PORT" --checks all \
  --header "Authorization: Bearer $KEY" \
  --max-examples "$EXAMPLES" --seed 1 \
  --request-timeout 20 --continue-on-failure >"$out" 2>&1 || status=$?
# The whole report when something failed (each failure with its curl), the summary otherwise.
if [ "$status" -ne 0 ]; then cat "$out"; else tail -20 "$out"; fi
cases=$(grep -oE '[0-9]+ generated' "$out" | grep -oE '[0-9]+' | tail -1)
echo "schemathesis: ${cases:-0} cases generated, exit status $status"
[ "${cases:-0}" -ge 1000 ] || { echo "fewer than 1,000 cases"; exit 1; }
exit "$status"
