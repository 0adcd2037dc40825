-- bench/soak.sh's REST load for wrk, paced at RATE requests/s per wrk thread: of each 10
-- requests, 5 GET /v1/agents/A, 4 GET /v1/agents/A/policy and 1 PUT /v1/agents/A/priorities.
--   wrk -t2 -c32 -d60s --timeout 10s -s bench/soak.lua http://127.0.0.1:PORT -- RATE A
-- wrk has no rate flag: delay() hands each request of a thread the next slot of a clock
-- (every 1/RATE s; a thread more than 100 ms behind drops the slots it missed rather than
-- bursting), so the rate holds whatever the latency while the connections outnumber what it
-- needs. done() prints one line, "SOAK {json}": requests, responses that were not 2xx, and
-- wrk's socket errors, each an error for the soak.
local ffi = require("ffi")
ffi.cdef [[
  typedef struct { long tv_sec; long tv_nsec; } soak_timespec;
  int clock_gettime(int clock, soak_timespec *t);
]]
local ts = ffi.new("soak_timespec")
local function now_ms()
  ffi.C.clock_gettime(1, ts) -- CLOCK_MONOTONIC
  return tonumber(ts.tv_sec) * 1000 + tonumber(ts.tv_nsec) / 1e6
end

local threads = {}
function setup(thread)
  table.insert(threads, thread)
end

local interval, due, n, agent
bad, by_status = 0, {}
function init(args)
  interval = 1000 / tonumber(args[1] or "500")
  agent = args[2] or "1"
  n = 0
end

local json = { ["Content-Type"] = "application/json" }
function request()
  n = n + 1
  local k = n % 10
  if k % 2 == 1 then
    return wrk.format("GET", "/v1/agents/" .. agent)
  elseif k ~= 0 then
    return wrk.format("GET", "/v1/agents/" .. agent .. "/policy")
  end
  return wrk.format("PUT", "/v1/agents/" .. agent .. "/priorities", json,
                    string.format('{"reach_target":%.1f}', 1 + (n % 70) / 70))
end

function delay()
  local t = now_ms()
  if due == nil or due < t - 100 then due = t end
  due = due + interval
  return math.max(0, math.floor(due - t))
end

function response(status, headers, body)
  if status < 200 or status > 299 then
    bad = bad + 1
    by_status[status] = (by_status[status] or 0) + 1
  end
end

function done(summary, latency, requests)
  local non2xx, counts, statuses = 0, {}, {}
  for _, t in ipairs(threads) do
    non2xx = non2xx + t:get("bad")
    for s, c in pairs(t:get("by_status")) do counts[s] = (counts[s] or 0) + c end
  end
  for s, c in pairs(counts) do statuses[#statuses + 1] = string.format('"%d":%d', s, c) end
  local e = summary.errors
  io.write(string.format(
    'SOAK {"requests":%d,"duration_s":%.3f,"non2xx":%d,"non2xx_by_status":{%s},' ..
    '"connect":%d,"read":%d,"write":%d,"timeout":%d,"status":%d,' ..
    '"latency_p50_ms":%.3f,"latency_p99_ms":%.3f,"latency_max_ms":%.3f}\n',
    summary.requests, summary.duration / 1e6, non2xx, table.concat(statuses, ","),
    e.connect, e.read, e.write, e.timeout, e.status,
    latency:percentile(50) / 1000, latency:percentile(99) / 1000, latency.max / 1000))
end
