// The churn that used to hang the daemon, against the real binaries for a minute: 100 stream
// clients that keep dropping and reconnecting (sanrl_ws_load --churn), about 1,000 REST
// requests a second, and a max-pace training run. The daemon must answer every request
// throughout and exit 0 on SIGTERM. Release only (it is long).
#include <signal.h>

#include <atomic>
#include <chrono>
#include <future>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::TempDir;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(Churn, ReconnectingClientsRestLoadAndTrainingDoNotHangTheDaemon) {
#if !defined(SANRL_OPTIMIZED) || !defined(SANRL_WS_LOAD)
  GTEST_SKIP() << "a minute of load: run in the Release suite";
#else
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto created = d.post("/v1/agents", {{"network", "navigation"},
                                             {"learner", "san-rl"},
                                             {"world", {{"kind", "sim"}, {"map", "paper"}}},
                                             {"seed", 5}});
  ASSERT_EQ(created.status, 201) << created.body;
  const auto id = created.json()["id"].get<std::int64_t>();
  const auto base = "/v1/agents/" + std::to_string(id);
  // Training at pace max all through: a new run whenever one ends.
  std::atomic<bool> stop{false};
  auto trainer = std::async(std::launch::async, [&] {
    int runs = 0;
    while (!stop) {
      const auto r = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 100000}});
      if (r.status == 202) ++runs;
      while (!stop && d.get(base).json()["run"].is_object()) std::this_thread::sleep_for(200ms);
    }
    return runs;
  });
  constexpr int k_seconds = 60;
  auto churn = std::async(std::launch::async, [&] {
    return sanrl::test::run_process({SANRL_WS_LOAD, "--port", std::to_string(d.port()), "--agent", std::to_string(id),
                                     "--clients", "100", "--seconds", std::to_string(k_seconds), "--churn", "1000",
                                     "--reconnect"});
  });
  // About 1,000 requests a second from four clients, each answered, none slower than 5 s.
  std::atomic<long> requests{0}, failures{0};
  std::atomic<long> slowest_ms{0};
  std::vector<std::thread> rest;
  const auto until = Clock::now() + std::chrono::seconds(k_seconds);
  for (int t = 0; t < 4; ++t) {
    rest.emplace_back([&, t] {
      sanrl::test::HttpClient http(d.port());
      const std::map<std::string, std::string> json_body = {{"Content-Type", "application/json"}};
      auto next = Clock::now();
      for (long i = 0; Clock::now() < until && i < 60 * 300; ++i) {
        next += 4ms;  // 250 a second per client
        std::this_thread::sleep_until(next);
        const auto sent = Clock::now();
        int status = 0;
        try {
          switch ((i + t) % 4) {
            case 0: status = http.request("GET", base).status; break;
            case 1: status = http.request("GET", base + "/policy").status; break;
            case 2:
              status = http.request("PUT", base + "/priorities",
                                    json({{"reach_target", 1.0 + static_cast<double>(i % 20) / 100}}).dump(), json_body)
                           .status;
              break;
            default: status = http.request("GET", "/v1/health").status; break;
          }
        } catch (const std::exception&) {
          status = -1;
        }
        const long ms = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - sent).count();
        for (long seen = slowest_ms; ms > seen && !slowest_ms.compare_exchange_weak(seen, ms);) {
        }
        ++requests;
        if (status != 200) ++failures;
      }
    });
  }
  for (auto& t : rest) t.join();
  const auto load = churn.get();
  stop = true;
  const int runs = trainer.get();
  ASSERT_EQ(load.exit_code, 0) << load.err;
  const auto report = json::parse(load.out);
  EXPECT_EQ(failures.load(), 0) << "of " << requests.load() << " requests";
  // The four clients pace 1,000 a second; alone on 2 cores they get all of it through, but a
  // machine starved by its host got only 240 a second in one CI run (every request answered, the
  // slowest within the bound). This only checks that the load was applied: a sixth of it.
  EXPECT_GT(requests.load(), 10000) << "the load was not applied";
  RecordProperty("requests_per_second", static_cast<int>(requests.load() / k_seconds));
  RecordProperty("slowest_ms", static_cast<int>(slowest_ms.load()));
  RecordProperty("connections", static_cast<int>(report["connections"].get<long>()));
  EXPECT_LT(slowest_ms.load(), 5000) << "a request waited " << slowest_ms.load() << " ms";
  EXPECT_GT(report["connections"].get<long>(), 1000) << "the clients churned: " << load.out;
  EXPECT_EQ(report["connect_failures"], 0) << load.out;
  EXPECT_GT(report["frames"].get<long>(), 10000) << load.out;
  EXPECT_GE(runs, 1);
  EXPECT_EQ(d.get("/v1/health").json()["status"], "ok");
  d.signal(SIGTERM);
  EXPECT_EQ(d.wait(15s), 0) << d.log();
#endif
}

}  // namespace
