#!/usr/bin/env bash
# HTTP benchmarks on loopback (Debian packages `wrk` and `hey`): starts the release binary on a
# spare port, runs each load for a fixed time, stops the service. Figures go to
# docs/performance.md by hand.
#
# Latencies come from hey (Go's monotonic clock) and from a Python client (time.perf_counter):
# on this project's VMs wrk's latency figures are inconsistent with its own throughput (a 2 ms
# mean at one connection and 10,000 requests/s), so wrk is used for throughput only.
set -euo pipefail
cd "$(dirname "$0")/../.."
PORT=${PORT:-18099}
DURATION=${DURATION:-15}
cargo build --release --quiet
GUSTLIMIT_SERVER__PORT=$PORT GUSTLIMIT_LOG__LEVEL=warn target/release/gustlimit serve &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
# Ready, not only alive: the sites' tables are computed in the background at start-up, and a
# load run that starts before they are ready measures the service beside them.
for _ in $(seq 600); do curl -fs "http://127.0.0.1:$PORT/readyz" >/dev/null && break; sleep 0.1; done
url="http://127.0.0.1:$PORT/accident-speed"
body='{"gust_speed_ms": 20}'
curl -fs -H 'content-type: application/json' -d "$body" "$url" >/dev/null # warm the cache entry

echo "== cached /accident-speed, throughput: wrk, 2 threads, 32 connections"
wrk -t2 -c32 -d"${DURATION}s" -s benches/http/cached.lua "$url" | grep -E "Requests/sec|Non-2xx|Socket errors" || true
for c in 8 16 32; do
  echo "== cached /accident-speed, latency: hey, $c connections"
  hey -z "${DURATION}s" -c "$c" -m POST -T application/json -d "$body" "$url" \
    | grep -E "Requests/sec|  (50|90|99)% in|\[[0-9]{3}\]"
done
echo "== uncached smooth-road /accident-speed, throughput: wrk, 2 connections (one per worker)"
wrk -t1 -c2 -d"${DURATION}s" -s benches/http/uncached.lua "$url" | grep -E "Requests/sec|Non-2xx|Socket errors" || true
echo "== uncached smooth-road /accident-speed, sequential, with the service's own overhead"
python3 benches/http/uncached_latency.py "$PORT" 3000
