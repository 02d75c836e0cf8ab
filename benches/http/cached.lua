-- The same smooth-road request every time: after the first, every answer is a cache hit.
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"gust_speed_ms": 20}'
