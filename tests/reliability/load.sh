#!/usr/bin/env bash
# Load and overload on loopback, bounded in time (about 80 s): starts the release service,
# runs tests/reliability/load.py, reads the service's peak RSS, stops the service.
#   1. 60 s at 64 connections, half cached and half uncached /accident-speed: only 200s and
#      deliberate 503s; p99 reported. The cache is capped at 2,000 entries while the uncached
#      half inserts far more, so a growing cache would show in the RSS.
#   2. 15 s of slow searches at 10x the queue capacity (2 workers + 4 places, 60 connections):
#      503s answered quickly, /healthz within 50 ms, recovery as soon as the load stops.
set -euo pipefail
cd "$(dirname "$0")/../.."
LOAD_S=${LOAD_S:-60}
OVERLOAD_S=${OVERLOAD_S:-15}

run_phase() { # name port seconds connections env...
  local name=$1 port=$2 seconds=$3 connections=$4
  shift 4
  # Every connection of the load comes from 127.0.0.1, standing for many clients: the bound per
  # client is off (tests/service_connections.rs shows it).
  env GUSTLIMIT_SERVER__BIND=127.0.0.1 GUSTLIMIT_SERVER__PORT="$port" GUSTLIMIT_LOG__LEVEL=error \
    GUSTLIMIT_SERVER__MAX_CONNECTIONS_PER_CLIENT=0 "$@" \
    target/release/gustlimit serve &
  local pid=$!
  for _ in $(seq 100); do curl -fs "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && break; sleep 0.1; done
  local rss_start
  rss_start=$(awk '/VmRSS/ {print $2}' "/proc/$pid/status")
  local status=0
  # The load generator shares the service's two cores; niced, it stands for clients on other
  # machines (its /healthz probe process restores normal priority when it may).
  nice -n 10 python3 tests/reliability/load.py "$name" "$port" "$seconds" "$connections" || status=$?
  local peak
  peak=$(awk '/VmHWM/ {print $2}' "/proc/$pid/status")
  echo "$name: RSS at start ${rss_start} kB, peak ${peak} kB"
  curl -fs "http://127.0.0.1:$port/metrics" | grep -E '^gustlimit_(cache_entries|solver_rejected_total|solver_queue_depth|solver_running) '
  kill -TERM "$pid"
  wait "$pid" || status=$?
  if [ "$peak" -gt 400000 ]; then echo "$name: peak RSS ${peak} kB is over 400 MB"; status=1; fi
  return "$status"
}

echo "== load: ${LOAD_S} s, 64 connections, cached and uncached"
run_phase load 18202 "$LOAD_S" 64 GUSTLIMIT_CACHE__MAX_ENTRIES=2000
echo "== overload: ${OVERLOAD_S} s, 60 connections against 2 workers + 4 queue places"
run_phase overload 18203 "$OVERLOAD_S" 60 GUSTLIMIT_SOLVER__WORKERS=2 GUSTLIMIT_SOLVER__QUEUE_CAPACITY=4
echo "load and overload passed"
