-- A different gust speed on every request (10 to 30 m/s in steps of 1e-6 m/s, per thread),
-- so no two requests share a cache entry: every answer is a fresh smooth-road search.
local counter = 0
local offset = 0
function setup(thread)
  offset = offset + 1
  thread:set("offset", offset)
end
function request()
  counter = counter + 1
  local gust = 10 + ((counter * 7 + offset * 1000003) % 20000000) * 1e-6
  local body = string.format('{"gust_speed_ms": %.6f}', gust)
  return wrk.format("POST", "/accident-speed", {["Content-Type"] = "application/json"}, body)
end
