"""Two replicas sharing one PostgreSQL database behind nginx, against one instance alone.

The replicas (ports A and B, behind the balancer's round robin) keep the example bridge's
readings and postings in the database of GUSTLIMIT_TEST_POSTGRES_URL; the reference is one
instance alone on a SQLite file of its own. Every reading goes to both, in the same batches:

1. a storm over two hours, 4 readings a batch, the batches alternating between the replicas;
2. 100 readings 30 s apart in batches of 5 as fast as they are answered, replica A killed with
   SIGKILL while they arrive (a batch that fails is sent again, as a logger would), A restarted,
   then every batch sent again (a gateway replaying its buffer);
3. a gale that closes the bridge, both replicas killed with SIGKILL and restarted, then calm.

After each, the postings in force and the log (GET …/postings, GET …/changes) through the
balancer must equal the reference's but for row ids and the clock's times of writing: any
interleaving of the replicas gives the postings one service gives. Every reading is taken
exactly once (the `taken` of every answer adds up to the readings sent), the restarted replicas
load the site's table from the database rather than computing it, after the gale the bridge is
still closed, and a change written by one replica reaches a live stream (Server-Sent Events)
opened through the balancer on whichever.
"""

import atexit
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

binary, balancer, port_a, port_b, port_ref, pg_url, work = sys.argv[1:8]
SITE = "example-bridge"
ROUTE = f"/sites/{SITE}"
os.makedirs(f"{work}/sites", exist_ok=True)
with open("config/sites/example-bridge.toml") as f, open(f"{work}/sites/example-bridge.toml", "w") as g:
    g.write(f.read())

made = subprocess.run([binary, "key", "--name", "logger", "--role", "ingest"], capture_output=True, text=True, check=True)
KEY, _, ENTRY = made.stdout.strip().split("\n")


spawned = []
# Whatever happens, no instance outlives the script.
atexit.register(lambda: [p.kill() for p in spawned if p.poll() is None])


def spawn(port, log, store):
    env = dict(os.environ)
    env.pop("RUST_LOG", None)
    env.update(
        {
            "GUSTLIMIT_SERVER__BIND": "127.0.0.1",
            "GUSTLIMIT_SERVER__PORT": str(port),
            "GUSTLIMIT_SERVER__MAX_CONNECTIONS_PER_CLIENT": "0",
            "GUSTLIMIT_SITES__DIR": f"{work}/sites",
            "GUSTLIMIT_AUTH__KEYS": f"[{ENTRY}]",
            "GUSTLIMIT_LOG__LEVEL": "info",
            "GUSTLIMIT_STORE__PATH": store.get("path", ""),
            "GUSTLIMIT_STORE__POSTGRES_URL": store.get("postgres_url", ""),
        }
    )
    process = subprocess.Popen([binary, "serve"], env=env, stdout=open(log, "w"), stderr=subprocess.STDOUT)
    spawned.append(process)
    started = time.monotonic()
    while True:
        try:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/readyz", timeout=5) as r:
                if r.status == 200:
                    return process, time.monotonic() - started
        except (urllib.error.URLError, ConnectionError, OSError):
            pass
        assert process.poll() is None, f"the instance on {port} exited: {open(log).read()[-2000:]}"
        assert time.monotonic() - started < 300, f"the instance on {port} was not ready"
        time.sleep(0.05)


def kill(process):
    process.send_signal(signal.SIGKILL)
    process.wait()


def request(base, method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    headers = {"content-type": "application/json", "authorization": f"Bearer {KEY}"}
    req = urllib.request.Request(base + path, data=data, headers=headers, method=method)
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read()), r.headers.get("x-upstream")


def post(base, readings, retries=0):
    """Posts a batch; sent again (up to `retries` times) while the answer is not a 200."""
    for attempt in range(retries + 1):
        try:
            return request(base, "POST", ROUTE + "/readings", {"readings": readings})
        except (urllib.error.URLError, ConnectionError, OSError) as e:
            if attempt == retries:
                raise
            time.sleep(0.2)


def view(base, since):
    """The postings in force and the log, but for row ids and the clock's times of writing."""
    in_force, _ = request(base, "GET", ROUTE + "/postings")
    changes, _ = request(base, "GET", f"{ROUTE}/changes?since={since}&limit=10000")
    strip = lambda c: c and {k: v for k, v in c.items() if k not in ("id", "recorded", "retracts")}
    return {
        "latest_reading": in_force["latest_reading"],
        "table_id": in_force["table_id"],
        "postings": [(p["class"], p["posting"], strip(p["since"])) for p in in_force["postings"]],
        "changes": [strip(c) for c in changes["changes"]],
        "truncated": changes["truncated"],
    }


def iso(t):
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def reading(t, gust, direction=300):
    return {"time": iso(t), "gust_ms": round(gust, 2), "direction_from_deg": direction}


ref_url = f"http://127.0.0.1:{port_ref}"
reference, _ = spawn(port_ref, f"{work}/reference.log", {"path": f"{work}/reference.sqlite3"})
a, cold_s = spawn(port_a, f"{work}/a.log", {"postgres_url": pg_url})
# B starts once A has kept the table: it loads it from the database.
b, warm_s = spawn(port_b, f"{work}/b.log", {"postgres_url": pg_url})
assert "loaded from the store" in open(f"{work}/b.log").read(), "B computed the table A kept"
taken = 0
sent = 0

# 1. A storm over two hours, the batches alternating between the replicas.
t0 = (int(time.time()) // 60) * 60 - 3 * 3600
storm = [reading(t0 + 60 * m, 6.0 + 21.0 * math.exp(-(((m - 60) / 25.0) ** 2)), 300 + m // 2) for m in range(120)]
upstreams = []
for i in range(0, len(storm), 4):
    answer, upstream = post(balancer, storm[i : i + 4])
    taken += answer["taken"]
    upstreams.append(upstream)
    post(ref_url, storm[i : i + 4])
sent += len(storm)
switches = sum(1 for x, y in zip(upstreams, upstreams[1:]) if x != y)
assert len(set(upstreams)) == 2 and switches == len(upstreams) - 1, upstreams
since = iso(t0)
alone = view(ref_url, since)
assert alone["changes"], "the storm changed no posting"
assert view(balancer, since) == alone, "alternated replicas and one instance differ after the storm"

# 2. Batches as fast as they are answered, A killed mid-stream, restarted, everything again.
t1 = t0 + 120 * 60
gusty = [reading(t1 + 30 * k, 14.0 + 10.0 * math.sin(k / 7.0), 310) for k in range(100)]
batches = [gusty[i : i + 5] for i in range(0, len(gusty), 5)]
answered = []


def poster():
    for batch in batches:
        answer, _ = post(balancer, batch, retries=50)
        answered.append(answer)


thread = threading.Thread(target=poster)
thread.start()
while len(answered) < 5:
    time.sleep(0.001)
kill(a)
at_kill = len(answered)
thread.join()
assert at_kill < len(batches), "A was killed after the last batch"
a, restart_s = spawn(port_a, f"{work}/a.log", {"postgres_url": pg_url})
assert "loaded from the store" in open(f"{work}/a.log").read(), "the restarted A computed its table"
taken += sum(x["taken"] for x in answered)
for batch in batches:
    answer, _ = post(balancer, batch)
    assert answer["taken"] == 0 and answer["duplicates"] == len(batch), answer
    post(ref_url, batch)
sent += len(gusty)
assert taken == sent, f"{taken} readings taken of {sent} sent: a reading was lost or doubled"
alone = view(ref_url, since)
assert view(balancer, since) == alone, "after the kill the replicas and one instance differ"

# 3. A gale closes the bridge (a live stream through the balancer sees it); both replicas are
# killed and restarted; calm readings follow within the hold.
events = []


# Resumed after the log's last row: a stream that opens after the gale is posted still gets it.
last_id = request(balancer, "GET", ROUTE + "/changes?last=1")[0]["changes"][-1]["id"]


def follow():
    req = urllib.request.Request(f"{balancer}{ROUTE}/events?after={last_id}", headers={"accept": "text/event-stream"})
    with urllib.request.urlopen(req, timeout=60) as stream:
        for line in stream:
            if line.startswith(b"event: change"):
                events.append(time.monotonic())
                return


follower = threading.Thread(target=follow, daemon=True)
follower.start()
time.sleep(0.5)
t2 = t1 + 100 * 30
gale = [reading(t2 + 60 * m, 34.0, 300) for m in range(5)]
posted_at = time.monotonic()
answer, _ = post(balancer, gale)
taken += answer["taken"]
post(ref_url, gale)
sent += len(gale)
closed = [p["posting"]["status"] for p in answer["in_force"]["postings"]]
assert set(closed) == {"closed"}, closed
follower.join(timeout=10)
assert events, "no change reached the live stream through the balancer"
kill(a)
kill(b)
a, _ = spawn(port_a, f"{work}/a.log", {"postgres_url": pg_url})
b, _ = spawn(port_b, f"{work}/b.log", {"postgres_url": pg_url})
calm = [reading(t2 + 60 * 5 + 30 * k, 5.0, 300) for k in range(2)]
answer, _ = post(balancer, calm)
taken += answer["taken"]
post(ref_url, calm)
sent += len(calm)
after = [p["posting"]["status"] for p in answer["in_force"]["postings"]]
assert set(after) == {"closed"}, f"a restart in a storm relaxed the bridge: {after}"
assert taken == sent, f"{taken} readings taken of {sent} sent"
assert view(balancer, since) == view(ref_url, since), "after the restart the replicas and one instance differ"
for p in (a, b, reference):
    p.terminate()
    p.wait()
print(
    f"replicas on PostgreSQL: {sent} readings taken once each through nginx, a replica killed mid-stream "
    f"(after {at_kill} of {len(batches)} batches) and both in a gale, the postings and log equal one instance's; the bridge stayed closed; ready in "
    f"{cold_s:.1f} s cold, {warm_s:.1f} s from the database, {restart_s:.1f} s after the kill; a change reached "
    f"the stream {events[0] - posted_at:.2f} s after its batch was posted"
)
