#!/usr/bin/env python3
"""Sequential uncached smooth-road /accident-speed requests, timed with a monotonic clock.

Every request has a different gust speed, so none is a cache hit. Prints client-side
percentiles and, from the service's own /metrics before and after, the mean time a request
spent in the service and the mean time inside the model: their difference is the service's
overhead (parsing, validation, cache lookup, scheduling, serialisation).
"""
import http.client
import json
import re
import sys
import time

port = int(sys.argv[1])
count = int(sys.argv[2]) if len(sys.argv) > 2 else 3000


def metrics():
    c = http.client.HTTPConnection("127.0.0.1", port)
    c.request("GET", "/metrics")
    text = c.getresponse().read().decode()
    def value(pattern):
        m = re.search(pattern + r" ([0-9.e+-]+)", text)
        return float(m.group(1)) if m else 0.0
    return {
        "req_sum": value(r'http_request_duration_seconds_sum\{route="/accident-speed"\}'),
        "req_count": value(r'http_request_duration_seconds_count\{route="/accident-speed"\}'),
        "solve_sum": value(r'gustlimit_solve_duration_seconds_sum\{operation="accident_speed"\}'),
        "solve_count": value(r'gustlimit_solve_duration_seconds_count\{operation="accident_speed"\}'),
    }


before = metrics()
conn = http.client.HTTPConnection("127.0.0.1", port)
latencies = []
start = time.perf_counter()
for i in range(count):
    body = json.dumps({"gust_speed_ms": 10 + (i * 7919 % 2000000) * 1e-5 + time.time() % 1e-3})
    t = time.perf_counter()
    conn.request("POST", "/accident-speed", body, {"Content-Type": "application/json"})
    r = conn.getresponse()
    payload = r.read()
    latencies.append(time.perf_counter() - t)
    if r.status != 200 or b'"cached":false' not in payload:
        sys.exit(f"unexpected answer {r.status}: {payload[:200]!r}")
elapsed = time.perf_counter() - start
after = metrics()
latencies.sort()
q = lambda p: latencies[min(len(latencies) - 1, int(p * len(latencies)))] * 1000
n = after["req_count"] - before["req_count"]
in_service = (after["req_sum"] - before["req_sum"]) / n * 1000
in_model = (after["solve_sum"] - before["solve_sum"]) / (after["solve_count"] - before["solve_count"]) * 1000
print(f"uncached sequential: {count} requests in {elapsed:.1f} s ({count / elapsed:.0f}/s)")
print(f"client-side latency: p50 {q(0.5):.2f} ms, p90 {q(0.9):.2f} ms, p99 {q(0.99):.2f} ms, max {latencies[-1] * 1000:.2f} ms")
print(f"server-side mean: {in_service:.3f} ms per request, {in_model:.3f} ms of it in the model")
print(f"service overhead: {in_service - in_model:.3f} ms per request")
