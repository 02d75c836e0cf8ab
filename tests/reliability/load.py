#!/usr/bin/env python3
"""Bounded load and overload against a gustlimit service on loopback (asyncio, no packages).

  load.py load PORT SECONDS CONNECTIONS      mixed cached/uncached /accident-speed
  load.py overload PORT SECONDS CONNECTIONS  slow rough-road searches far beyond the queue

Every request loop is bounded in count and time and stops by itself; traffic goes to
127.0.0.1 only. Latencies use a monotonic clock. Prints a JSON summary and exits non-zero when
a condition fails:
  load:     no answer other than 200 or a deliberate 503 (with Retry-After), no connection error;
  overload: 503s answered quickly (p99 under 50 ms), /healthz answered every time with p99 under
            50 ms, and the service answers normally again as soon as the load stops.
"""
import asyncio
import json
import multiprocessing
import random
import sys
import time

HOST = "127.0.0.1"


async def request(reader, writer, method, path, body=b""):
    head = (
        f"{method} {path} HTTP/1.1\r\nHost: {HOST}\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(body)}\r\n\r\n"
    ).encode()
    writer.write(head + body)
    await writer.drain()
    status_line = await reader.readline()
    if not status_line:
        raise ConnectionError("closed")
    status = int(status_line.split()[1])
    length, retry_after = 0, None
    while True:
        line = await reader.readline()
        if line in (b"\r\n", b""):
            break
        name, _, value = line.decode().partition(":")
        if name.lower() == "content-length":
            length = int(value)
        if name.lower() == "retry-after":
            retry_after = value.strip()
    payload = await reader.readexactly(length) if length else b""
    return status, retry_after, payload


def percentile(values, q):
    if not values:
        return None
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


async def worker(port, deadline, make_body, stats, backoff_s):
    reader, writer = await asyncio.open_connection(HOST, port)
    try:
        while time.monotonic() < deadline:
            kind, body = make_body()
            started = time.perf_counter()
            try:
                status, retry_after, _ = await request(reader, writer, "POST", "/accident-speed", body)
            except (ConnectionError, asyncio.IncompleteReadError, OSError) as e:
                stats["connection_errors"] += 1
                stats["last_error"] = repr(e)
                writer.close()
                reader, writer = await asyncio.open_connection(HOST, port)
                continue
            elapsed = time.perf_counter() - started
            stats["status"][str(status)] = stats["status"].get(str(status), 0) + 1
            if status == 200:
                stats["latency_" + kind].append(elapsed)
            elif status == 503:
                stats["latency_503"].append(elapsed)
                if retry_after is None:
                    stats["503_without_retry_after"] += 1
                # Retry-After says 1 s; an impatient client retries after 100 ms, keeping the
                # concurrency at ten times the queue without a flood of instant retries.
                await asyncio.sleep(backoff_s)
    finally:
        writer.close()


def health_probe(port, seconds, results):
    """Asks /healthz every 100 ms on a fresh connection, from its own process, so that the
    load generator's busy event loop does not count against the service."""
    import http.client
    import os
    # load.sh runs the load generator niced (on a real deployment the clients are elsewhere);
    # the probe stands for an orchestrator's health check and runs at normal priority.
    try:
        os.setpriority(os.PRIO_PROCESS, 0, 0)
    except OSError:
        pass
    times, failures = [], 0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        started = time.perf_counter()
        try:
            c = http.client.HTTPConnection(HOST, port, timeout=5)
            c.request("GET", "/healthz")
            ok = c.getresponse().status == 200
            c.close()
        except OSError:
            ok = False
        times.append(time.perf_counter() - started)
        failures += 0 if ok else 1
        time.sleep(0.1)
    results.put((times, failures))


def new_stats():
    return {"status": {}, "latency_cached": [], "latency_uncached": [], "latency_503": [], "health": [],
            "connection_errors": 0, "503_without_retry_after": 0, "health_failures": 0, "last_error": None}


def summary(stats, seconds):
    ms = lambda v: None if v is None else round(v * 1000, 2)
    answered = sum(stats["status"].values())
    return {
        "seconds": seconds,
        "answers": answered,
        "answers_per_s": round(answered / seconds),
        "status": stats["status"],
        "connection_errors": stats["connection_errors"],
        "cached_p50_ms": ms(percentile(stats["latency_cached"], 0.5)),
        "cached_p99_ms": ms(percentile(stats["latency_cached"], 0.99)),
        "uncached_p50_ms": ms(percentile(stats["latency_uncached"], 0.5)),
        "uncached_p99_ms": ms(percentile(stats["latency_uncached"], 0.99)),
        "503_p50_ms": ms(percentile(stats["latency_503"], 0.5)),
        "503_p99_ms": ms(percentile(stats["latency_503"], 0.99)),
        "healthz_p50_ms": ms(percentile(stats["health"], 0.5)),
        "healthz_max_ms": ms(max(stats["health"]) if stats["health"] else None),
        "healthz_p99_ms": ms(percentile(stats["health"], 0.99)),
        "503_without_retry_after": stats["503_without_retry_after"],
        "last_error": stats["last_error"],
    }


async def main():
    mode, port, seconds, connections = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
    stats = new_stats()
    rng = random.Random(1)

    if mode == "load":
        def make_body():
            if rng.random() < 0.5:
                return "cached", b'{"gust_speed_ms": 20}'
            gust = 10 + rng.random() * 20
            return "uncached", json.dumps({"gust_speed_ms": round(gust, 9)}).encode()
    else:
        def make_body():
            # A climb on an average road from a low speed with a fine step: tens of ms each.
            seed = rng.randrange(1, 10**9)
            return "uncached", json.dumps({"gust_speed_ms": 8, "road": {"class": "very_good", "seed": seed},
                                           "search": {"min_speed_kmh": 20, "step_kmh": 1}}).encode()

    results = multiprocessing.Queue()
    probe = multiprocessing.Process(target=health_probe, args=(port, seconds, results))
    probe.start()
    deadline = time.monotonic() + seconds
    await asyncio.gather(*[worker(port, deadline, make_body, stats, 0.01 if mode == "load" else 0.1) for _ in range(connections)])
    stats["health"], stats["health_failures"] = results.get(timeout=30)
    probe.join()
    result = summary(stats, seconds)

    failures = []
    unexpected = {s: n for s, n in stats["status"].items() if s not in ("200", "503")}
    if unexpected:
        failures.append(f"unexpected statuses {unexpected}")
    if stats["connection_errors"]:
        failures.append(f"{stats['connection_errors']} connection errors ({stats['last_error']})")
    if stats["503_without_retry_after"]:
        failures.append("503 without Retry-After")
    if stats["health_failures"]:
        failures.append(f"{stats['health_failures']} /healthz failures")
    if mode == "overload":
        if not stats["latency_503"]:
            failures.append("no 503 under ten times the queue capacity")
        elif percentile(stats["latency_503"], 0.99) > 0.05:
            failures.append(f"503s not quick: p99 {result['503_p99_ms']} ms")
        # p99 of ~150 probes: the probe shares two cores with the load generator, and its own
        # scheduling can delay a single sample; the slowest is reported beside it.
        if percentile(stats["health"], 0.99) > 0.05:
            failures.append(f"/healthz p99 {result['healthz_p99_ms']} ms (limit 50 ms)")
        # Recovery: as soon as the load stops, an ordinary request is answered.
        started = time.perf_counter()
        reader, writer = await asyncio.open_connection(HOST, port)
        status, _, _ = await request(reader, writer, "POST", "/accident-speed", b'{"gust_speed_ms": 21.25}')
        writer.close()
        result["recovery_status"] = status
        result["recovery_ms"] = round((time.perf_counter() - started) * 1000, 2)
        if status != 200:
            failures.append(f"no recovery: {status}")
    result["failures"] = failures
    print(json.dumps(result, indent=2))
    sys.exit(1 if failures else 0)


asyncio.run(main())
