#!/usr/bin/env bash
# HTTP benchmarks on loopback with wrk (Debian package `wrk`): starts the release binary on a
# spare port, runs each load for a fixed time, stops the service. Figures go to
# docs/performance.md by hand.
set -euo pipefail
cd "$(dirname "$0")/../.."
PORT=${PORT:-18099}
DURATION=${DURATION:-15s}
cargo build --release --quiet
GUSTLIMIT_SERVER__PORT=$PORT GUSTLIMIT_LOG__LEVEL=warn target/release/gustlimit serve &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
for _ in $(seq 50); do curl -fs "http://127.0.0.1:$PORT/healthz" >/dev/null && break; sleep 0.1; done
url="http://127.0.0.1:$PORT/accident-speed"
curl -fs -H 'content-type: application/json' -d '{"gust_speed_ms": 20}' "$url" >/dev/null # warm the cache entry

echo "== cached /accident-speed: 2 threads, 32 connections"
wrk -t2 -c32 -d"$DURATION" --latency -s benches/http/cached.lua "$url"
echo "== uncached smooth-road /accident-speed: 1 thread, 2 connections (one per solver worker)"
wrk -t1 -c2 -d"$DURATION" --latency -s benches/http/uncached.lua "$url"
echo "== uncached smooth-road /accident-speed, one at a time (service overhead = latency - in-process solve)"
wrk -t1 -c1 -d"$DURATION" --latency -s benches/http/uncached.lua "$url"
curl -fs "http://127.0.0.1:$PORT/metrics" | grep -E '^gustlimit_(cache|solver_runs)'
