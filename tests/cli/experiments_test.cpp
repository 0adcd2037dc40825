// `sanrl evaluate` and `sanrl reproduce` as a user runs them.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::run_process;
using sanrl::test::TempDir;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

json evaluate(std::vector<std::string> args) {
  args.insert(args.begin(), {SANRL_CLI, "evaluate"});
  const auto r = run_process(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return json::parse(r.out);
}

TEST(Evaluate, PrintsTheMeasuresOfAFixedPolicy) {
  const auto j = evaluate({"--map", "paper", "--policy", "always-go", "--episodes", "400", "--seed", "3"});
  for (const char* key : {"mean_reward", "ci95", "components", "death_rate", "reach_rate", "mean_time"})
    EXPECT_TRUE(j.contains(key)) << key;
  ASSERT_EQ(j["ci95"].size(), 2U);
  EXPECT_LT(j["ci95"][0].get<double>(), j["mean_reward"].get<double>());
  EXPECT_GT(j["ci95"][1].get<double>(), j["mean_reward"].get<double>());
  EXPECT_TRUE(j["components"].contains("reach_target"));
  EXPECT_TRUE(j["components"].contains("stay_safe"));
  const double mean = j["mean_reward"].get<double>();
  const double combined =
      0.5 * j["components"]["reach_target"].get<double>() + 0.5 * j["components"]["stay_safe"].get<double>();
  EXPECT_NEAR(mean, combined, 1e-9) << "equal priorities weigh the components 0.5 : 0.5";
  // Always driving straight through the fire: some deaths, every survivor reaches the target.
  EXPECT_GT(j["death_rate"].get<double>(), 0.0);
  EXPECT_NEAR(j["death_rate"].get<double>() + j["reach_rate"].get<double>(), 1.0, 1e-9);
}

TEST(Evaluate, PrioritiesReweighTheSameEpisodes) {
  const auto equal = evaluate({"--map", "paper", "--policy", "hide-when-enemy", "--episodes", "300"});
  const auto target = evaluate(
      {"--map", "paper", "--policy", "hide-when-enemy", "--episodes", "300", "--priorities", "reach_target=1.1"});
  EXPECT_EQ(equal["components"], target["components"]) << "a fixed policy does not depend on priorities";
  const double t = target["components"]["reach_target"].get<double>();
  const double h = target["components"]["stay_safe"].get<double>();
  EXPECT_NEAR(target["mean_reward"].get<double>(), (1.1 * t + h) / 2.1, 1e-9);
  EXPECT_EQ(equal["death_rate"], 0.0) << "hiding keeps the robot alive on the paper map";
}

TEST(Evaluate, SameSeedSameResult) {
  const auto a = evaluate({"--map", "fig6", "--policy", "always-go", "--episodes", "200", "--seed", "9"});
  const auto b = evaluate({"--map", "fig6", "--policy", "always-go", "--episodes", "200", "--seed", "9"});
  const auto c = evaluate({"--map", "fig6", "--policy", "always-go", "--episodes", "200", "--seed", "10"});
  EXPECT_EQ(a, b);
  EXPECT_NE(a["mean_reward"], c["mean_reward"]);
}

TEST(Evaluate, RejectsBadInputNamingIt) {
  TempDir dir;
  const auto bad_map = dir.write("map.json", R"({"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0},
    "enemies":[{"position":{"x":4,"y":0},"fire_range":-2}]})");
  const struct {
    std::vector<std::string> args;
    const char* message;
  } cases[] = {
      {{"--map", "paper", "--policy", "sprint"}, R"(--policy: unknown policy "sprint")"},
      {{"--map", "moon", "--policy", "always-go"}, R"(--map: no built-in map "moon")"},
      {{"--map", bad_map, "--policy", "always-go"}, "enemies[0].fire_range: must be > 0"},
      {{"--map", "paper", "--policy", "always-go", "--priorities", "speed=1"}, R"(unknown goal "speed")"},
      {{"--map", "paper", "--policy", "always-go", "--priorities", "stay_safe=-2"}, "stay_safe: must be >= 0"},
      {{"--map", "paper", "--policy", "always-go", "--episodes", "0"}, "--episodes: must be between"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> argv = {SANRL_CLI, "evaluate"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const auto r = run_process(argv);
    EXPECT_EQ(r.exit_code, 2) << c.message;
    EXPECT_EQ(r.out, "");
    EXPECT_NE(r.err.find(c.message), std::string::npos) << "expected " << c.message << " in: " << r.err;
  }
}

json reproduce(const std::string& dir, std::vector<std::string> args) {
  args.insert(args.begin(), {SANRL_CLI, "reproduce", "--out", dir});
  const auto r = run_process(args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("reproduce:"), std::string::npos) << "progress goes to stderr";
  return json::parse(slurp(dir + "/report.json"));
}

TEST(Reproduce, WritesTheReportFiguresAndCurvesDeterministically) {
  TempDir dir;
  const std::vector<std::string> quick = {"--runs", "2", "--policy-episodes", "300", "--seed", "5"};
  const auto a = reproduce(dir.path() + "/a", quick);
  const auto b = reproduce(dir.path() + "/b", quick);
  EXPECT_EQ(slurp(dir.path() + "/a/report.json"), slurp(dir.path() + "/b/report.json"));
  for (const char* name : {"report.md", "learning_san_rl.csv", "learning_q_learning.csv", "sweep.csv",
                           "fig4_learning.svg", "fig5_policies.svg", "fig6_transfer.svg", "sweep.svg"}) {
    const auto text = slurp(dir.path() + "/a/" + name);
    EXPECT_FALSE(text.empty()) << name;
    if (std::string(name).ends_with(".svg")) {
      EXPECT_EQ(text.rfind("<svg", 0), 0U) << name;
      EXPECT_NE(text.find("</svg>"), std::string::npos) << name;
    }
  }
  EXPECT_EQ(a["learning"]["san_rl"]["curve"].size(), 20U) << "200 episodes in blocks of 10";
  EXPECT_EQ(a["learning"]["q_learning"]["curve"].size(), 20U);
  for (const char* path : {"/before_learning/san_rl/mean_reward", "/before_learning/q_learning/mean_reward",
                           "/before_learning/q_learning/wasted_decisions", "/reconfigure/equal/enemy_action",
                           "/reconfigure/target_1_1/enemy_action", "/transfer/reach_rate", "/transfer/death_rate",
                           "/policies/always_go/mean_reward", "/policies/hide_when_enemy/mean_reward"})
    EXPECT_TRUE(a.contains(json::json_pointer(path))) << path;
  ASSERT_EQ(a["reconfigure"]["sweep"].size(), 16U) << "0.5 to 2.0 in steps of 0.1";
  for (const auto& point : a["reconfigure"]["sweep"])
    for (const char* key : {"priority", "enemy_action", "mean_reward", "regret", "learner"})
      EXPECT_TRUE(point.contains(key)) << key;

  const auto other = reproduce(dir.path() + "/c", {"--runs", "2", "--policy-episodes", "300", "--seed", "6"});
  EXPECT_NE(other["learning"]["san_rl"]["curve"], a["learning"]["san_rl"]["curve"]);
}

TEST(Reproduce, RejectsBadArguments) {
  const auto r = run_process({SANRL_CLI, "reproduce", "--runs", "0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--runs: must be between 1 and 1000"), std::string::npos) << r.err;
  const auto bad_dir = run_process({SANRL_CLI, "reproduce", "--runs", "1", "--out", "/proc/no/such/dir"});
  EXPECT_EQ(bad_dir.exit_code, 2);
  EXPECT_NE(bad_dir.err.find("--out: cannot create"), std::string::npos) << bad_dir.err;
}

// The paper's four claims (ALGORITHM.md §6) on the default run: 30 runs, seed 1. It takes
// seconds optimised and minutes in a Debug or sanitizer build, so it runs in the release
// suite (the README's test command runs that too).
TEST(Reproduce, ThePapersClaimsHoldOnTheDefaultRun) {
#ifndef SANRL_OPTIMIZED
  GTEST_SKIP() << "runs in the release preset";
#endif
  TempDir dir;
  const auto j = reproduce(dir.path(), {});
  const auto& before = j["before_learning"];
  // 1. Goal-directed before learning; Q-learning wastes decisions on modules that cannot run.
  EXPECT_EQ(before["san_rl"]["wasted_decisions"], 0.0);
  EXPECT_GT(before["q_learning"]["wasted_decisions"].get<double>(), 0.5);
  EXPECT_GT(before["san_rl"]["reach_rate"]["mean"].get<double>(), 0.8);
  EXPECT_GT(before["san_rl"]["reward"]["ci95"][0].get<double>(), before["q_learning"]["reward"]["ci95"][1].get<double>());
  // 2. Learning: SAN-RL's test reward is at the level of the better policy by about episode 50.
  const double best = std::max(j["policies"]["always_go"]["mean_reward"].get<double>(),
                               j["policies"]["hide_when_enemy"]["mean_reward"].get<double>());
  const auto& san = j["learning"]["san_rl"];
  ASSERT_FALSE(san["settled_by_episode"].is_null());
  EXPECT_LE(san["settled_by_episode"].get<int>(), 60);
  EXPECT_LT(std::abs(san["final_block"]["mean"].get<double>() - best), 0.02);
  // 3. Transfer: on fig6 the learned policy reaches the target and dies less than driving straight.
  EXPECT_GT(j["transfer"]["reach_rate"].get<double>(), 0.8);
  EXPECT_LT(j["transfer"]["death"]["ci95"][1].get<double>(), j["transfer"]["always_go"]["death_rate"].get<double>());
  // 4. Configurable: +0.1 for the target runs straight, +0.1 for safety hides; no retraining.
  EXPECT_EQ(j["reconfigure"]["target_1_1"]["enemy_action"], "GoToTarget");
  EXPECT_GE(j["reconfigure"]["target_1_1"]["go_fraction"].get<double>(), 0.9);
  EXPECT_EQ(j["reconfigure"]["safe_1_1"]["enemy_action"], "Hide");
  EXPECT_LE(j["reconfigure"]["safe_1_1"]["go_fraction"].get<double>(), 0.1);
  const auto& sweep = j["reconfigure"]["sweep"];
  EXPECT_EQ(sweep.front()["enemy_action"], "Hide");
  EXPECT_EQ(sweep.back()["enemy_action"], "GoToTarget");
  ASSERT_FALSE(j["reconfigure"]["behaviour_flip_priority"].is_null());
  EXPECT_NEAR(j["reconfigure"]["behaviour_flip_priority"].get<double>(), 1.1, 0.15);
}

}  // namespace
