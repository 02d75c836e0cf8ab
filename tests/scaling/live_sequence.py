"""A live posting sequence through a load balancer and against one instance alone.

A storm over two hours at the example site, a reading a minute, sent 4 readings a call with the
state of each answer passed into the next call. Through the balancer the calls must reach both
instances in turn (nginx's round robin; each answer names its upstream); the answers must equal,
call for call, those of one instance alone.
"""

import json
import math
import sys
import urllib.request

balancer, single, upstream_a, upstream_b = sys.argv[1:5]
ROUTE = "/sites/example-bridge/postings"


def storm():
    # Rises to 27 m/s at one hour, falls back; the direction veers from 300 to 360 degrees.
    for minute in range(120):
        gust = 6.0 + 21.0 * math.exp(-(((minute - 60) / 25.0) ** 2))
        yield {
            "time": f"2026-01-10T{10 + minute // 60:02d}:{minute % 60:02d}:00Z",
            "gust_ms": round(gust, 2),
            "direction_from_deg": 300 + minute // 2,
        }


def call(base, state, readings):
    body = json.dumps({"state": state, "readings": readings}).encode()
    request = urllib.request.Request(base + ROUTE, data=body, headers={"content-type": "application/json"})
    with urllib.request.urlopen(request, timeout=30) as response:
        return json.loads(response.read()), response.headers.get("x-upstream")


def sequence(base):
    readings = list(storm())
    state, answers, upstreams = None, [], []
    for i in range(0, len(readings), 4):
        answer, upstream = call(base, state, readings[i : i + 4])
        answers.append(answer)
        upstreams.append(upstream)
        state = answer["state"]
    return answers, upstreams


through, upstreams = sequence(balancer)
alone, _ = sequence(single)
assert len(through) == len(alone) == 30, (len(through), len(alone))
# Round robin: the calls alternate between the two instances.
assert set(upstreams) == {upstream_a, upstream_b}, set(upstreams)
switches = sum(1 for x, y in zip(upstreams, upstreams[1:]) if x != y)
assert switches == len(upstreams) - 1, upstreams

def without_token(answer):
    # The token carries its issue time (the service's clock), which differs between the runs;
    # the rest of the answer must be equal.
    return {k: v for k, v in answer.items() if k != "state"}


for i, (x, y) in enumerate(zip(through, alone)):
    assert without_token(x) == without_token(y), f"call {i}: through the balancer {x} but alone {y}"
changes = sum(len(a["changes"]) for a in through)
assert changes > 0, "the storm changed no posting"
final = [p["posting"] for p in through[-1]["postings"]]
print(
    f"load balancer: 30 live calls alternated between {upstream_a} and {upstream_b}; "
    f"answers equal one instance's, {changes} changes of posting, final {final}"
)
