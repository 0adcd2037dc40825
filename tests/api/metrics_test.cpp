// /metrics as Prometheus's own linter reads it (`promtool check metrics`, from Debian's
// prometheus package), scraped from a daemon that has served requests, a stream and a run: a
// missing HELP or TYPE, a bad unit suffix or a counter without _total fails the test.
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using namespace std::chrono_literals;

TEST(Metrics, PromtoolFindsNothingToLint) {
  ASSERT_TRUE(std::ifstream(SANRL_PROMTOOL).good())
      << "promtool is not installed at " << SANRL_PROMTOOL << " (docker/install-deps.sh installs prometheus)";
  sanrl::test::TempDir dir;
  sanrl::test::Daemon d(dir.path() + "/sanrl.db");
  const auto agent = d.post("/v1/agents", {{"network", "navigation"},
                                           {"learner", "san-rl"},
                                           {"world", {{"kind", "sim"}, {"map", "paper"}}},
                                           {"seed", 3}});
  ASSERT_EQ(agent.status, 201) << agent.body;
  const auto id = std::to_string(agent.json()["id"].get<std::int64_t>());
  sanrl::test::StreamClient stream(d.port(), "/v1/agents/" + id + "/stream");
  const auto run = d.post("/v1/agents/" + id + "/runs", {{"mode", "train"}, {"episodes", 50}});
  ASSERT_EQ(run.status, 202) << run.body;
  EXPECT_TRUE(stream.until([](const json& f) { return f["type"] == "run" && f["run"]["status"] == "completed"; }, 60s));
  EXPECT_EQ(d.get("/v1/agents/999").status, 404);
  EXPECT_EQ(d.post("/v1/agents", json{{"network", 1}}).status, 400);
  (void)d.get("/v1/agents/" + id + "/policy");

  const auto metrics = d.get("/metrics");
  ASSERT_EQ(metrics.status, 200);
  EXPECT_NE(metrics.body.find("sanrl_episodes_total{agent=\"" + id + "\",mode=\"train\"} 50"), std::string::npos)
      << "the run is counted: " << metrics.body;
  EXPECT_NE(metrics.body.find("sanrl_stream_frames_total{type=\"run\"}"), std::string::npos);
  const auto file = dir.write("metrics.txt", metrics.body);
  const auto lint = sanrl::test::run_process({"/bin/sh", "-c", std::string(SANRL_PROMTOOL) + " check metrics < '" + file + "'"});
  EXPECT_EQ(lint.exit_code, 0) << lint.out << lint.err;
}

}  // namespace
