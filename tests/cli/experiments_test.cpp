// `sanrl evaluate` and `sanrl reproduce` as a user runs them.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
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

// More episodes than one block (experiments::k_policy_block, 1024), so that two threads
// share them: the very same digits as one thread.
TEST(Evaluate, TheSameOutputForAnyThreadCount) {
  auto run = [](const char* threads) {
    const auto r = run_process({SANRL_CLI, "evaluate", "--map", "paper", "--policy", "hide-when-enemy", "--episodes",
                                "2500", "--seed", "4", "--threads", threads});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.out;
  };
  const auto one = run("1");
  EXPECT_EQ(json::parse(one)["episodes"], 2500);
  EXPECT_EQ(one, run("2"));
  EXPECT_EQ(one, run("3"));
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
      {{"--map", "paper", "--policy", "always-go", "--seed", "-1"}, "--seed: expected an integer"},
      {{"--map", "paper", "--policy", "always-go", "--threads", "0"}, "--threads: must be an integer from 1 to 256"},
      {{"--map", "paper", "--policy", "always-go", "--threads", "-2"}, "--threads: must be an integer from 1 to 256"},
      {{"--map", "paper", "--policy", "always-go", "--threads", "two"}, R"(--threads: must be an integer from 1 to 256, got "two")"},
      {{"--map", "paper", "--policy", "always-go", "--threads", "257"}, "--threads: must be an integer from 1 to 256"},
      {{"--map", "paper", "--policy", "always-go", "--threads", "99999999999999999999"}, "--threads: must be"},
      {{"--map", "paper", "--policy", "always-go", "--threads", "2.5"}, "--threads: must be"},
      {{"--map", "paper", "--policy", "always-go", "--threads", ""}, "--threads: must be"},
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

// Every file of a reproduction, by name.
std::map<std::string, std::string> files_in(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    files[entry.path().filename().string()] = slurp(entry.path().string());
  return files;
}

// The same files, byte for byte (a name at a time, so that a failure says which).
void expect_same_files(const std::string& a, const std::string& b) {
  const auto fa = files_in(a), fb = files_in(b);
  EXPECT_GT(fa.size(), 3U);
  ASSERT_EQ(fa.size(), fb.size());
  for (const auto& [name, contents] : fa) {
    ASSERT_TRUE(fb.contains(name)) << name;
    EXPECT_TRUE(contents == fb.at(name)) << name << " differs";
  }
}

// One thread and two: the same seeds, the same report (the runs and blocks of episodes are
// merged in their order, never in the order the threads finished them).
TEST(Reproduce, WritesTheReportFiguresAndCurvesDeterministically) {
  TempDir dir;
  const std::vector<std::string> quick = {"--runs", "2", "--policy-episodes", "1100", "--seed", "5", "--no-study"};
  auto with_threads = [&](const char* sub, const char* threads) {
    auto args = quick;
    args.insert(args.end(), {"--threads", threads});
    return reproduce(dir.path() + sub, args);
  };
  const auto a = with_threads("/a", "1");
  const auto b = with_threads("/b", "2");
  EXPECT_EQ(slurp(dir.path() + "/a/report.json"), slurp(dir.path() + "/b/report.json"));
  expect_same_files(dir.path() + "/a", dir.path() + "/b");
  EXPECT_EQ(a["policies"]["always_go"]["reward"]["n"], 1100) << "more episodes than one block of 1024";
  for (const char* name : {"report.md", "learning_san_rl.csv", "learning_q_learning.csv", "learning_san_rl_vector.csv",
                           "sweep.csv", "fig4_learning.svg", "fig5_policies.svg", "fig6_transfer.svg", "sweep.svg",
                           "sweep_stay_safe.svg", "sweep_regret.svg"}) {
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
  // Both goals' priorities swept from 0.5 to 2.0 in steps of 0.1, for two learners trained
  // once and two retrained at each point.
  const auto& sweep = a["reconfigure"]["sweep"];
  ASSERT_EQ(sweep.size(), 2U * 16U * 4U);
  std::map<std::pair<std::string, std::string>, int> points;
  for (const auto& point : sweep) {
    for (const char* key : {"learner", "goal", "priority", "priorities", "enemy_action", "mean_reward",
                            "best_fixed_policy", "regret", "regret_ci95"})
      EXPECT_TRUE(point.contains(key)) << key;
    ++points[{point["learner"].get<std::string>(), point["goal"].get<std::string>()}];
    const double p = point["priority"].get<double>();
    EXPECT_EQ(point["priorities"][point["goal"].get<std::string>()].get<double>(), p);
  }
  for (const char* learner : {"san-rl", "san-rl-vector", "q-learning", "san-rl-retrained"})
    for (const char* goal : {"reach_target", "stay_safe"})
      EXPECT_EQ((points[{learner, goal}]), 16) << learner << " " << goal;
  // Total regret and the expected utility over the sweep (EUM), per learner.
  for (const char* learner : {"san-rl", "san-rl-vector", "q-learning", "san-rl-retrained"}) {
    const auto& s = a["reconfigure"]["summary"][learner];
    double total = 0, utility = 0;
    for (const auto& point : sweep)
      if (point["learner"] == learner) {
        total += point["regret"].get<double>();
        utility += point["mean_reward"].get<double>() / 32.0;
      }
    EXPECT_NEAR(s["total_regret"]["mean"].get<double>(), total, 1e-9) << learner;
    EXPECT_NEAR(s["eum"].get<double>(), utility, 1e-9) << learner;
  }
  EXPECT_TRUE(a["reconfigure"]["summary"]["best-fixed"].contains("eum"));
  EXPECT_TRUE(a.contains(json::json_pointer("/reconfigure/vector_minus_san_rl_total_regret/ci95")));
  EXPECT_EQ(a["learning"]["san_rl_vector"]["curve"], a["learning"]["san_rl"]["curve"])
      << "at equal priorities the per-goal values add up to SAN-RL's own";

  const auto other = reproduce(dir.path() + "/c", {"--runs", "1", "--policy-episodes", "300", "--seed", "6", "--no-study"});
  EXPECT_NE(other["learning"]["san_rl"]["curve"], a["learning"]["san_rl"]["curve"]);
}

// The other domains, with the study of every learner (navigation's experiments are the test
// above; its study is the same code on another world): the same files for 1 and 2 threads.
TEST(Reproduce, EveryDomainWritesTheSameFilesForAnyThreadCount) {
  TempDir dir;
  const std::vector<std::vector<std::string>> domains = {
      {"--domain", "office", "--runs", "2"},
      {"--domain", "jobs", "--runs", "3"},
  };
  int i = 0;
  for (auto args : domains) {
    args.insert(args.end(), {"--seed", "2", "--study-episodes", "2"});
    const auto name = dir.path() + "/" + std::to_string(i++);
    auto one = args, two = args;
    one.insert(one.end(), {"--threads", "1"});
    two.insert(two.end(), {"--threads", "2"});
    const auto a = reproduce(name + "-1", one);
    reproduce(name + "-2", two);
    EXPECT_TRUE(a.contains("study")) << args[1];
    SCOPED_TRACE(args[1]);
    expect_same_files(name + "-1", name + "-2");
  }
}

TEST(Reproduce, RejectsBadArguments) {
  const auto r = run_process({SANRL_CLI, "reproduce", "--runs", "0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--runs: must be between 1 and 1000"), std::string::npos) << r.err;
  const auto bad_dir = run_process({SANRL_CLI, "reproduce", "--runs", "1", "--out", "/proc/no/such/dir"});
  EXPECT_EQ(bad_dir.exit_code, 2);
  EXPECT_NE(bad_dir.err.find("--out: cannot create"), std::string::npos) << bad_dir.err;
  for (const char* threads : {"0", "-1", "257", "many", "1e2"}) {
    const auto bad = run_process({SANRL_CLI, "reproduce", "--domain", "jobs", "--runs", "1", "--threads", threads});
    EXPECT_EQ(bad.exit_code, 2) << threads;
    EXPECT_NE(bad.err.find("--threads: must be an integer from 1 to 256"), std::string::npos) << threads << ": " << bad.err;
  }
  for (const char* omega : {"-1", "nan", "1e7", "much"}) {
    const auto bad_omega = run_process({SANRL_CLI, "reproduce", "--domain", "office", "--runs", "1", "--omega", omega});
    EXPECT_EQ(bad_omega.exit_code, 2) << omega;
    EXPECT_NE(bad_omega.err.find("--omega"), std::string::npos) << omega << ": " << bad_omega.err;
  }
}

// --omega sets the weight of the learned values for every agent of the reproduction: the
// report says so, and with the values weighing nothing the per-goal learner has nothing to
// re-weigh, so it behaves as SAN-RL does at every point of the sweep.
TEST(ReproduceOffice, OmegaWeighsTheLearnedValues) {
  TempDir dir;
  const std::vector<std::string> quick = {"--domain", "office", "--runs", "1", "--seed", "3", "--no-study"};
  auto with = [&](const char* sub, const char* omega) {
    auto args = quick;
    if (omega) args.insert(args.end(), {"--omega", omega});
    return reproduce(dir.path() + sub, args);
  };
  const auto standard = with("/a", nullptr), none = with("/b", "0");
  EXPECT_EQ(standard["settings"]["omega"], 20.0);
  EXPECT_EQ(none["settings"]["omega"], 0.0);
  EXPECT_NE(none["learning"]["san_rl"]["curve"], standard["learning"]["san_rl"]["curve"]);
  const auto& sweep = none["reconfigure"]["sweep"];
  for (std::size_t i = 0; i + 1 < sweep.size(); i += 2) {
    ASSERT_EQ(sweep[i]["learner"], "san-rl");
    ASSERT_EQ(sweep[i + 1]["learner"], "san-rl-vector");
    EXPECT_EQ(sweep[i]["mean_reward"], sweep[i + 1]["mean_reward"]) << sweep[i]["priorities"].dump();
  }
}

// The paper's four claims (docs/algorithm.md; README, "The paper's experiments") on the default run: 30 runs, seed 1. It takes
// seconds optimised and minutes in a Debug or sanitizer build, so it runs in the release
// suite (the README's test command runs that too).
// The default run, made once for the tests that read it.
const json& default_run() {
  static const json report = [] {
    TempDir dir;
    return reproduce(dir.path(), {});
  }();
  return report;
}

// The points of one learner's sweep of one goal's priority, in order.
std::vector<json> sweep_of(const json& report, const std::string& learner, const std::string& goal) {
  std::vector<json> points;
  for (const auto& p : report["reconfigure"]["sweep"])
    if (p["learner"] == learner && p["goal"] == goal) points.push_back(p);
  return points;
}

TEST(Reproduce, ThePapersClaimsHoldOnTheDefaultRun) {
#ifndef SANRL_OPTIMIZED
  GTEST_SKIP() << "runs in the release preset";
#endif
  const auto& j = default_run();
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
  const auto sweep = sweep_of(j, "san-rl", "reach_target");
  ASSERT_EQ(sweep.size(), 16U);
  EXPECT_EQ(sweep.front()["enemy_action"], "Hide");
  EXPECT_EQ(sweep.back()["enemy_action"], "GoToTarget");
  ASSERT_FALSE(j["reconfigure"]["behaviour_flip_priority"].is_null());
  EXPECT_NEAR(j["reconfigure"]["behaviour_flip_priority"].get<double>(), 1.1, 0.15);
}

// The §4.4 sweep of both goals' priorities on the default run: san-rl and san-rl-vector
// trained once at 1:1, san-rl and a Q-learner retrained at each point. On the paper's map
// SAN-RL's reconfiguration is already at the better fixed policy at every point (its goal
// activations flip it at 1.1, just past the rewards' crossing), so per-goal values can at best
// tie it: asserted is that they do no worse, paired by run, and that trained once it does no
// worse than retrained at each point.
TEST(Reproduce, TheSweepComparesTheLearnersOnTheDefaultRun) {
#ifndef SANRL_OPTIMIZED
  GTEST_SKIP() << "runs in the release preset";
#endif
  const auto& rc = default_run()["reconfigure"];
  const auto& summary = rc["summary"];
  const auto ci = [&](const char* learner, std::size_t bound) {
    return summary[learner]["total_regret"]["ci95"][bound].get<double>();
  };
  EXPECT_LT(std::abs(summary["san-rl"]["total_regret"]["mean"].get<double>()), 0.05);
  EXPECT_LE(rc["vector_minus_san_rl_total_regret"]["ci95"][1].get<double>(), 0.01)
      << "san-rl-vector's total regret is no higher than san-rl's";
  EXPECT_GT(ci("q-learning", 0), ci("san-rl", 1)) << "retraining Q-learning at each point does worse than both";
  EXPECT_LE(rc["trained_once_minus_retrained_total_regret"]["ci95"][1].get<double>(), 0.01)
      << "reconfigured without retraining, san-rl does no worse than retrained at each point";
  EXPECT_LT(ci("san-rl-retrained", 1), ci("q-learning", 0));
  EXPECT_GT(summary["san-rl"]["eum"].get<double>(), summary["best-fixed"]["eum"].get<double>() - 0.01);
  EXPECT_GT(summary["san-rl-vector"]["eum"].get<double>(), summary["q-learning"]["eum"].get<double>());
}

// Every learner side by side on jobs: the files, the report's shape, the same twice; a map is
// for navigation only, and an unknown one is named.
TEST(ReproduceStudy, JobsSetsEveryLearnerSideBySideDeterministically) {
  TempDir dir;
  const std::vector<std::string> quick = {"--domain", "jobs", "--runs", "2", "--seed", "4", "--study-episodes", "10"};
  const auto a = reproduce(dir.path() + "/a", quick);
  reproduce(dir.path() + "/b", quick);
  EXPECT_EQ(slurp(dir.path() + "/a/report.json"), slurp(dir.path() + "/b/report.json"));
  for (const char* name : {"report.md", "jobs_learning.csv", "jobs_learning.svg", "jobs_sweep.csv", "jobs_regret.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir.path() + "/a/" + name)) << name;
  const auto& study = a["study"];
  const std::vector<std::string> learners{"san-rl", "q-learning", "san-rl (sound)", "q-learning (sound)",
                                          "san-rl-vector", "san-rl-consistent", "san-rl (omega 0)"};
  for (const auto& l : learners) {
    ASSERT_TRUE(study["summary"].contains(l)) << l;
    EXPECT_EQ(study["summary"][l]["total_regret"]["n"], 2) << l;
    EXPECT_EQ(study["learning"][l]["curve"].size(), 20U) << l;
    EXPECT_EQ(study["learning"][l]["undecided_decisions_per_episode"]["n"], 2) << l;
  }
  EXPECT_EQ(study["sweep"].size(), 13 * learners.size()) << "goal_b over 10 values, goal_a over 3";
  EXPECT_EQ(study["best_reference"], "A first") << "at 1:1 the short job first";
  EXPECT_GT(study["learning"]["q-learning"]["wasted_decisions_per_episode"]["mean"].get<double>(), 0.0);
  EXPECT_EQ(study["learning"]["san-rl-consistent"]["wasted_decisions_per_episode"]["mean"], 0.0);
  const auto md = slurp(dir.path() + "/a/report.md");
  EXPECT_NE(md.find("| san-rl-consistent |"), std::string::npos) << md;

  const auto office_map = run_process({SANRL_CLI, "reproduce", "--domain", "office", "--map", "ambush", "--runs", "1"});
  EXPECT_EQ(office_map.exit_code, 2);
  EXPECT_NE(office_map.err.find("--map: only with --domain navigation"), std::string::npos) << office_map.err;
  const auto only = run_process({SANRL_CLI, "reproduce", "--domain", "jobs", "--no-study"});
  EXPECT_EQ(only.exit_code, 2);
  EXPECT_NE(only.err.find("--no-study: the paper's experiments run on"), std::string::npos) << only.err;
  const auto few = run_process({SANRL_CLI, "reproduce", "--domain", "jobs", "--study-episodes", "0"});
  EXPECT_EQ(few.exit_code, 2);
  EXPECT_NE(few.err.find("--study-episodes: must be between 1 and 100000"), std::string::npos) << few.err;
  const auto nowhere = run_process({SANRL_CLI, "reproduce", "--map", "nowhere", "--runs", "1"});
  EXPECT_EQ(nowhere.exit_code, 2);
  EXPECT_NE(nowhere.err.find("--map: no built-in map \"nowhere\""), std::string::npos) << nowhere.err;
}

// Issue 18: on lookout (an enemy seen from 10 m that fires within 5 m) knowing the distance
// pays. The scripted hide-when-near beats both of the paper's fixed policies on the same
// episodes, and san-rl over the continuous network's table learns to use EnemyNear and beats
// the best of them by more than both intervals, which boolean san-rl cannot (it ties always-go:
// in {Enemy} its choice is one for every distance). The same twice; the files; bad flags.
TEST(ReproduceContinuous, KnowingTheDistanceToTheEnemyPaysOnLookout) {
  TempDir dir;
  const std::vector<std::string> quick = {"--domain", "navigation-continuous", "--map", "lookout", "--runs", "6",
                                          "--train-episodes", "1500", "--study-episodes", "40"};
  const auto a = reproduce(dir.path() + "/a", quick);
  auto two = quick;
  two.insert(two.end(), {"--threads", "1"});
  reproduce(dir.path() + "/b", two);
  for (const char* name : {"report.json", "report.md", "continuous.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(dir.path() + "/a/" + name)) << name;
    EXPECT_EQ(slurp(dir.path() + "/a/" + name), slurp(dir.path() + "/b/" + name)) << name;
  }
  EXPECT_EQ(a["domain"], "navigation-continuous");
  const auto& c = a["continuous"];
  EXPECT_EQ(c["settings"]["train_episodes"], 1500);
  ASSERT_EQ(c["maps"].size(), 1U);
  const auto& m = c["maps"][0];
  EXPECT_EQ(m["map"], "lookout");
  const double go = m["fixed"]["always-go"]["mean"], hide = m["fixed"]["hide-when-enemy"]["mean"];
  EXPECT_EQ(m["best_fixed"], go > hide ? "always-go" : "hide-when-enemy");
  const auto& best = m["fixed"][m["best_fixed"].get<std::string>()];
  EXPECT_GT(m["scripted"]["hide-when-near"]["minus_best_fixed"]["ci95"][0].get<double>(), 0.05) << m.dump(1);
  const auto& learners = m["learners"];
  for (const char* l : {"san-rl (boolean)", "san-rl (continuous, table)", "san-rl (continuous, linear)"}) {
    ASSERT_TRUE(learners.contains(l)) << l;
    EXPECT_EQ(learners[l]["reward"]["n"], 6) << l;
    EXPECT_GT(learners[l]["decisions_per_episode"]["mean"].get<double>(), 1.0) << l;
  }
  const auto& table = learners["san-rl (continuous, table)"];
  EXPECT_TRUE(table["beats_best_fixed"].get<bool>()) << m.dump(1);
  EXPECT_GT(table["reward"]["ci95"][0].get<double>(), best["ci95"][1].get<double>()) << m.dump(1);
  EXPECT_FALSE(learners["san-rl (boolean)"]["beats_best_fixed"].get<bool>()) << m.dump(1);
  EXPECT_GT(learners["san-rl (continuous, table)"]["decisions_per_episode"]["mean"].get<double>(),
            learners["san-rl (boolean)"]["decisions_per_episode"]["mean"].get<double>())
      << "a truth's move is a decision too";
  EXPECT_EQ(c["beaten_on"], json::array({"lookout: san-rl (continuous, table)"})) << m.dump(1);
  const auto md = slurp(dir.path() + "/a/report.md");
  EXPECT_NE(md.find("| hide-when-near (scripted) | navigation-continuous |"), std::string::npos) << md;
  EXPECT_NE(md.find("**Beats the best fixed policy:** lookout: san-rl (continuous, table)."), std::string::npos) << md;

  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {{"--domain", "navigation-continuous", "--train-episodes", "0"}, "--train-episodes: must be between 1 and 1000000"},
      {{"--domain", "navigation-continuous", "--train-episodes", "x"}, "train-episodes"},
      {{"--domain", "jobs", "--train-episodes", "10"}, "--train-episodes: only with --domain navigation-continuous"},
      {{"--domain", "navigation-continuous", "--no-study"}, "--no-study: navigation-continuous has no study"},
      {{"--domain", "navigation-continuous", "--map", "nowhere"}, "--map: no built-in map \"nowhere\""},
      {{"--domain", "continuous"}, "--domain: unknown domain \"continuous\" (use navigation, navigation-continuous"},
      {{"--domain", "navigation-continuous", "--policy-episodes", "7"}, "--policy-episodes: navigation-continuous"},
  };
  for (const auto& [args, message] : bad) {
    auto full = args;
    full.insert(full.begin(), {SANRL_CLI, "reproduce", "--out", dir.path() + "/bad"});
    const auto r = run_process(full);
    EXPECT_EQ(r.exit_code, 2) << args[1];
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() + "/bad")) << "a bad flag writes nothing";

  // One run has no interval: no verdict, whatever its mean.
  const auto one = reproduce(dir.path() + "/one", {"--domain", "navigation-continuous", "--map", "lookout", "--runs", "1",
                                                   "--train-episodes", "300", "--study-episodes", "5"});
  EXPECT_TRUE(one["continuous"]["beaten_on"].empty()) << one.dump(1);
  for (const auto& [name, l] : one["continuous"]["maps"][0]["learners"].items())
    EXPECT_FALSE(l["beats_best_fixed"].get<bool>()) << name;
  EXPECT_EQ(one["continuous"]["settings"]["omega"], 20.0) << "navigation-continuous's own";
}

// Issue 13 on the paper map (the default run's study): Q-learning with time costing reward
// as it passes (and the maximum over modules that can run) settles on the better fixed
// policy where the paper's does not; no new learner is ever left without a choice.
TEST(ReproduceStudy, TheSoundQLearningBaselineSettlesOnThePaperMap) {
#ifndef SANRL_OPTIMIZED
  GTEST_SKIP() << "runs in the release preset";
#endif
  const auto& learning = default_run()["study"]["learning"];
  EXPECT_GT(learning["q-learning (sound)"]["final_block_minus_best_reference"]["mean"].get<double>(), -0.03)
      << learning["q-learning (sound)"].dump();
  EXPECT_LT(learning["q-learning"]["final_block_minus_best_reference"]["ci95"][1].get<double>(), -0.03)
      << "the paper's baseline does not settle";
  for (const char* l : {"san-rl (sound)", "san-rl-consistent"})
    EXPECT_EQ(learning[l]["undecided_decisions_per_episode"]["mean"], 0.0) << l;
}

// A map of one's own: the study alone (the paper's experiments are the paper map's), every
// learner trained and swept on it, the report named after it.
TEST(ReproduceStudy, RunsEveryLearnerOnAMapFile) {
  TempDir dir;
  dir.write("corridor.json", R"({"name": "corridor", "start": {"x": 0, "y": 0}, "target": {"x": 12, "y": 0},
    "enemies": [{"position": {"x": 6, "y": 1}}]})");
  const auto j = reproduce(dir.path() + "/out", {"--map", dir.path() + "/corridor.json", "--runs", "1",
                                                 "--study-episodes", "2", "--seed", "2"});
  EXPECT_EQ(j["domain"], "navigation (corridor)");
  EXPECT_FALSE(j.contains("learning")) << "the paper's experiments run on the paper map";
  EXPECT_EQ(j["study"]["sweep"].size(), 32U * 7U);
  for (const char* name : {"report.md", "navigation_learning.csv", "navigation_sweep.csv", "navigation_regret.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir.path() + "/out/" + name)) << name;
}

// The reconfiguration claims of issue 13 on the default run (30 runs, seed 1). On jobs the
// reward-optimal order is A first up to goal_b 9 : 1, where san-rl flips at 1.1; on ambush
// hiding is best at every priority of the sweep, where san-rl runs into fire above 1.0.
TEST(ReproduceStudy, TheConsistentLearnerChoosesByTheRewardOnJobsAndAmbush) {
#ifndef SANRL_OPTIMIZED
  GTEST_SKIP() << "runs in the release preset";
#endif
  TempDir dir;
  const auto jobs = reproduce(dir.path() + "/jobs", {"--domain", "jobs"})["study"]["summary"];
  const auto& jc = jobs["san-rl-consistent"];
  EXPECT_LT(jc["minus_san_rl_total_regret"]["ci95"][1].get<double>(), 0.0) << jobs.dump(1);
  EXPECT_LT(jc["total_regret"]["mean"].get<double>(), 0.3 * jobs["san-rl"]["total_regret"]["mean"].get<double>());
  EXPECT_LT(jc["total_regret"]["ci95"][1].get<double>(), 0.1) << jobs.dump(1);
  const auto ambush = reproduce(dir.path() + "/ambush", {"--map", "ambush"})["study"]["summary"];
  EXPECT_GT(ambush["san-rl"]["total_regret"]["mean"].get<double>(), 3.0) << "the goal-driven flip drives into fire";
  EXPECT_LE(ambush["san-rl-consistent"]["total_regret"]["mean"].get<double>(),
            0.1 * ambush["san-rl"]["total_regret"]["mean"].get<double>())
      << ambush.dump(1);
}

// The office domain: a quick run writes its report, figures and curves, the same twice.
TEST(ReproduceOffice, WritesItsReportDeterministicallyAndOnlyQLearningWastesDecisions) {
  TempDir dir;
  const std::vector<std::string> quick = {"--domain", "office", "--runs", "2", "--seed", "3", "--study-episodes", "5"};
  const auto a = reproduce(dir.path() + "/a", quick);
  reproduce(dir.path() + "/b", quick);
  EXPECT_EQ(slurp(dir.path() + "/a/report.json"), slurp(dir.path() + "/b/report.json"));
  for (const char* name : {"report.md", "office_learning.csv", "office_learning.svg", "office_sweep.csv",
                           "office_sweep_regret.svg", "office_study_learning.csv", "office_study_sweep.csv",
                           "office_study_regret.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir.path() + "/a/" + name)) << name;
  EXPECT_TRUE(slurp(dir.path() + "/a/office_sweep.csv").starts_with("learner,goal,priority,mean_reward,best_order"))
      << "the study writes beside the office sweep, not over it";
  EXPECT_EQ(a["domain"], "office");
  const auto& learn = a["learning"];
  EXPECT_EQ(learn["san_rl"]["curve"].size(), 20U);
  EXPECT_EQ(learn["san_rl"]["wasted_decisions_per_episode"]["mean"], 0.0);
  EXPECT_GT(learn["q_learning"]["wasted_decisions_per_episode"]["mean"].get<double>(), 1.0);
  EXPECT_EQ(a["reconfigure"]["sweep"].size(), 28U) << "2 learners x 2 goals x 7 priorities";
  EXPECT_TRUE(a["reconfigure"]["mail_urgent"]["san-rl"].contains("mail_first_fraction"));
  const auto bad = run_process({SANRL_CLI, "reproduce", "--domain", "kitchen"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--domain: unknown domain \"kitchen\""), std::string::npos) << bad.err;
}

// The office claims on the default run (30 runs, seed 1): SAN-RL reaches 95 % of the best
// observed return in fewer episodes than Q-learning, wastes no decision where Q-learning
// wastes many, and an urgent package (deliver_mail 2:1) makes it fetch the mail first.
TEST(ReproduceOffice, SanRlLearnsFasterThanQLearningOnTheDefaultRun) {
#ifndef SANRL_OPTIMIZED
  GTEST_SKIP() << "runs in the release preset";
#endif
  TempDir dir;
  const auto j = reproduce(dir.path(), {"--domain", "office"});
  const auto& learn = j["learning"];
  ASSERT_FALSE(learn["san_rl"]["episodes_to_95"].is_null());
  const auto q = learn["q_learning"]["episodes_to_95"];
  if (!q.is_null()) {
    EXPECT_LT(learn["san_rl"]["episodes_to_95"].get<int>(), q.get<int>());
  }
  EXPECT_GT(learn["san_rl"]["runs_reaching_95"].get<int>(), learn["q_learning"]["runs_reaching_95"].get<int>());
  EXPECT_EQ(learn["san_rl"]["wasted_decisions_per_episode"]["mean"], 0.0);
  EXPECT_GT(learn["q_learning"]["wasted_fraction"].get<double>(), 0.3);
  const auto& rc = j["reconfigure"];
  EXPECT_GT(rc["mail_urgent"]["san-rl"]["mail_first_fraction"].get<double>(),
            rc["equal"]["san-rl"]["mail_first_fraction"].get<double>() + 0.2);
  EXPECT_LT(rc["mail_urgent"]["san-rl"]["mail_time"].get<double>(), rc["equal"]["san-rl"]["mail_time"].get<double>());
}

}  // namespace
