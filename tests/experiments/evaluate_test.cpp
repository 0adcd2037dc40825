// The fixed policies' measurement (experiments/evaluate.hpp): seeded test episodes, their
// summary, the paired difference, and the exact expectation over the shot tree.
#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "experiments/evaluate.hpp"
#include "tests/sim/sim_helpers.hpp"

namespace {

using namespace sanrl::experiments;
using namespace sanrl::sim::test;
using sanrl::sim::builtin_map;
using sanrl::sim::FixedPolicyKind;
using sanrl::sim::Map;

TEST(Evaluate, SummarizesSeededTestEpisodes) {
  const Map paper = *builtin_map("paper");
  const auto r = evaluate_policy(paper, "always-go", {1.0, 1.0}, 400, 11);
  EXPECT_EQ(r.policy, "always-go");
  EXPECT_EQ(r.map, "paper");
  EXPECT_EQ(r.episodes, 400U);
  EXPECT_EQ(r.goals, (std::vector<std::string>{"reach_target", "stay_safe"}));
  EXPECT_NEAR(r.death_rate + r.reach_rate + r.timeout_rate, 1.0, 1e-12);
  EXPECT_GT(r.death_rate, 0.0);
  EXPECT_NEAR(r.reward.mean, 0.5 * r.mean_components[0] + 0.5 * r.mean_components[1], 1e-12);
  EXPECT_NEAR(r.reward.high - r.reward.mean, 1.96 * r.reward.sd / 20.0, 1e-12);  // √400 = 20
  EXPECT_NEAR(r.reward.mean - r.reward.low, r.reward.high - r.reward.mean, 1e-12);
  EXPECT_GE(r.mean_time_reached, 7.8 - 1e-9);  // min_time
  // Episode i is seeded mix_seed(seed, i): the first episode alone is episode 0 of the run.
  const auto runs = run_policy(paper, FixedPolicyKind::always_go, 400, 11);
  PolicyHarness h(FixedPolicyKind::always_go, paper);
  EXPECT_EQ(h.run(sanrl::agent::mix_seed(11, 0)).components, runs[0].components);
  EXPECT_EQ(h.run(sanrl::agent::mix_seed(11, 399)).components, runs[399].components);
}

TEST(Evaluate, RejectsUnknownPoliciesAndBadPriorities) {
  const Map paper = *builtin_map("paper");
  EXPECT_THROW(evaluate_policy(paper, "run-away", {1, 1}, 1, 0), std::invalid_argument);
  EXPECT_THROW(evaluate_policy(paper, "always-go", {1}, 1, 0), std::invalid_argument);
  EXPECT_THROW(evaluate_policy(paper, "always-go", {1, -1}, 1, 0), std::invalid_argument);
}

TEST(Evaluate, ThePairedDifferenceIsTakenOverTheSameEpisodeSeeds) {
  const Map paper = *builtin_map("paper");
  const auto c = compare_policies(paper, {1.0, 1.0}, 300, 5);
  EXPECT_NEAR(c.difference.mean, c.b.reward.mean - c.a.reward.mean, 1e-12);
  EXPECT_EQ(c.a.reward.mean, evaluate_policy(paper, "always-go", {1, 1}, 300, 5).reward.mean);
  EXPECT_EQ(c.b.reward.mean, evaluate_policy(paper, "hide-when-enemy", {1, 1}, 300, 5).reward.mean);
  EXPECT_NEAR(c.difference.high - c.difference.mean, 1.96 * c.difference.sd / std::sqrt(300.0), 1e-12);
  // Common random numbers: the policies' rewards move together, so the paired spread is
  // below what two independent samples would give.
  EXPECT_LT(c.difference.sd, std::hypot(c.a.reward.sd, c.b.reward.sd));
}

TEST(Evaluate, WritesJson) {
  const auto c = compare_policies(*builtin_map("paper"), {1.1, 1.0}, 50, 1);
  const auto j = to_json(c);
  EXPECT_EQ(j["a"]["policy"], "always-go");
  EXPECT_EQ(j["b"]["policy"], "hide-when-enemy");
  EXPECT_EQ(j["a"]["priorities"]["reach_target"], 1.1);
  EXPECT_EQ(j["b"]["components"]["stay_safe"], c.b.mean_components[1]);
  EXPECT_EQ(j["difference"]["mean"], c.difference.mean);
  EXPECT_EQ(j["difference"]["ci95"][0], c.difference.low);
  for (const char* key : {"death_rate", "reach_rate", "timeout_rate", "mean_time", "mean_time_reached", "ci95"})
    EXPECT_TRUE(j["a"].contains(key)) << key;
}

TEST(ExpectedOutcome, IsOneEpisodeWhenNothingIsRandom) {
  Map m = *builtin_map("paper");
  m.enemies[0].hit_k = 0;  // shots never hit
  const auto e = expected_outcome(m, FixedPolicyKind::always_go, {1, 1});
  EXPECT_EQ(e.branches, 1U);
  EXPECT_NEAR(e.reward, 0.0, 1e-9);
  EXPECT_NEAR(e.reach_rate, 1.0, 1e-12);
  EXPECT_EQ(e.reward_sd, 0.0);
}

TEST(ExpectedOutcome, WeighsEveryHitSequenceByItsProbability) {
  // Always-go on the paper map: shots at 6 m (p = 1/6), then from within 5 m (p = 0.2).
  const auto e = expected_outcome(*builtin_map("paper"), FixedPolicyKind::always_go, {1, 1});
  EXPECT_NEAR(e.death_rate + e.reach_rate + e.timeout_rate, 1.0, 1e-12);
  EXPECT_GT(e.branches, 3U);
  EXPECT_GT(e.death_rate, 0.0);
  // No hit at all: (5/6)·0.8·0.8 of the mass, and exactly then the reward is 0; any hit
  // costs at least 0.3. So E[R] <= −0.3 · (1 − 0.5333).
  EXPECT_LT(e.reward, -0.3 * (1 - 5.0 / 6 * 0.64) + 1e-12);
  EXPECT_NEAR(e.mean_hits, 1.0 / 6 + 0.2 + 0.2, 0.05);  // three shots unless dead first
  const auto j = to_json(e);
  EXPECT_EQ(j["policy"], "always-go");
  EXPECT_EQ(j["reward"], e.reward);
}

TEST(ExpectedOutcome, RefusesAnEndlessShotTree) {
  // 40 s inside a fire range that cannot kill: 20 shots, 2^20 hit/miss sequences.
  Map m = with_enemy(open_map(), {0, 50});
  m.target = {0, 100};
  m.enemies[0].fire_range = 60;
  m.robot.hit_damage = 0;
  EXPECT_THROW(expected_outcome(m, FixedPolicyKind::always_go, {1, 1}, 1000), std::length_error);
}

}  // namespace
