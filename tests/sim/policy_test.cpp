// The two fixed policies of Figure 5 run through agent::run_episode, and their evaluation.
#include <optional>
#include <set>
#include <type_traits>
#include <stdexcept>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/learner.hpp"
#include "sim/evaluate.hpp"
#include "tests/sim/sim_helpers.hpp"

namespace {

using namespace sanrl::sim;
using namespace sanrl::sim::test;
using sanrl::agent::Decision;
using sanrl::agent::State;

struct Decisions : sanrl::agent::EpisodeObserver {
  std::vector<std::pair<bool, std::size_t>> made;  // (Enemy held, module chosen)
  void on_decision(const State& s, const Decision& d, std::span<const double>) override {
    made.emplace_back(s.condition(1), d.module);  // navigation: conditions AtTarget, Enemy
  }
};

constexpr std::size_t k_go = 0, k_hide_module = 1;  // modules of the navigation network

TEST(FixedPolicy, NamesAndKinds) {
  EXPECT_EQ(fixed_policy_from_string("always-go"), FixedPolicyKind::always_go);
  EXPECT_EQ(fixed_policy_from_string("hide-when-enemy"), FixedPolicyKind::hide_when_enemy);
  EXPECT_FALSE(fixed_policy_from_string("hide").has_value());
  for (auto name : fixed_policy_names()) EXPECT_EQ(to_string(*fixed_policy_from_string(name)), name);
  FixedPolicy p(navigation_network(), FixedPolicyKind::hide_when_enemy);
  EXPECT_EQ(p.name(), "hide-when-enemy");
  EXPECT_EQ(p.policy(), FixedPolicyKind::hide_when_enemy);
}

TEST(FixedPolicy, NeedsTheNavigationModules) {
  auto other = sanrl::agent::parse_network(R"({"name": "n", "conditions": ["A"],
      "modules": [{"name": "M", "pre": [], "add": ["A"]}], "goals": []})");
  ASSERT_TRUE(other.ok()) << other.error().what();
  EXPECT_THROW(FixedPolicy(std::make_shared<const sanrl::agent::SpreadingNetwork>(std::move(other).value()),
                           FixedPolicyKind::always_go),
               std::invalid_argument);
}

TEST(FixedPolicy, AlwaysGoChoosesGoToTargetAtEveryDecision) {
  PolicyHarness h(FixedPolicyKind::always_go, *builtin_map("paper"));
  Decisions d;
  const auto r = h.run(4, &d);
  // Decisions at the start, on entering and on leaving the sensor range (if alive).
  ASSERT_GE(d.made.size(), 2U);
  EXPECT_EQ(r.decisions, d.made.size());
  EXPECT_EQ(r.wasted_decisions, 0U);
  for (const auto& [enemy, module] : d.made) EXPECT_EQ(module, k_go);
  EXPECT_TRUE(d.made[1].first);  // the second decision is the enemy coming into view
}

TEST(FixedPolicy, HideWhenEnemyHidesExactlyWhileAnEnemyIsInRange) {
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  Decisions d;
  const auto r = h.run(4, &d);
  EXPECT_EQ(h.world.outcome(), Outcome::reached);
  std::set<std::size_t> modules;
  for (const auto& [enemy, module] : d.made) {
    EXPECT_EQ(module, enemy ? k_hide_module : k_go);
    modules.insert(module);
  }
  EXPECT_EQ(modules.size(), 2U);
  EXPECT_EQ(r.wasted_decisions, 0U);
}

// A scripted policy, no learner: training episodes change nothing. A SAN-RL learner in the
// same training episodes changes its values (so they are episodes one learns from), while the
// fixed policy keeps choosing by its rule, never explores, and repeats an episode exactly.
TEST(FixedPolicy, NeverLearns) {
  static_assert(!std::is_base_of_v<sanrl::agent::Learner, FixedPolicy>);
  using sanrl::agent::EpisodeMode;
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  auto learner = sanrl::agent::make_learner(sanrl::agent::LearnerKind::san_rl, h.net, {}, 3);
  std::vector<State> states;
  for (const char* literals : {"", "Enemy", "AtTarget", "AtTarget,Enemy"})
    states.push_back(sanrl::agent::parse_state(h.net->network(), literals).value());
  auto choices = [&](const sanrl::agent::Policy& p) {
    std::vector<std::optional<std::size_t>> out;
    for (const auto& st : states) out.push_back(p.greedy_choice(st));
    return out;
  };
  const std::vector<std::optional<std::size_t>> rule = {k_go, k_hide_module, k_go, k_hide_module};
  ASSERT_EQ(choices(h.policy), rule);
  const auto learner_before = learner->q_table().rows();
  const auto first = sanrl::agent::run_episode(h.policy, h.world, h.binding, 3, EpisodeMode::train);
  EXPECT_EQ(first.outcome, to_string(h.world.outcome()));
  EXPECT_EQ(first.duration, h.world.time());

  Decisions d;
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const auto fixed = sanrl::agent::run_episode(h.policy, h.world, h.binding, seed, EpisodeMode::train, &d);
    EXPECT_EQ(fixed.explored_decisions, 0U) << "seed " << seed << ": a fixed policy never explores";
    (void)sanrl::agent::run_episode(*learner, h.world, h.binding, seed, EpisodeMode::train);
  }
  EXPECT_NE(learner->q_table().rows(), learner_before) << "the episodes are ones a learner learns from";
  ASSERT_GT(d.made.size(), 30U);
  std::set<bool> enemy_seen;
  for (const auto& [enemy, module] : d.made) {
    EXPECT_EQ(module, enemy ? k_hide_module : k_go) << "every training decision is the rule's";
    enemy_seen.insert(enemy);
  }
  EXPECT_EQ(enemy_seen.size(), 2U) << "decisions with and without an enemy";
  EXPECT_EQ(choices(h.policy), rule) << "its greedy choices are still the rule";
  for (double a : h.policy.activation()) EXPECT_EQ(a, 0.0);

  const auto again = sanrl::agent::run_episode(h.policy, h.world, h.binding, 3, EpisodeMode::train);
  EXPECT_EQ(again.reward, first.reward);
  EXPECT_EQ(again.components, first.components);
  EXPECT_EQ(again.outcome, first.outcome);
  EXPECT_EQ(again.decisions, first.decisions);
  EXPECT_EQ(again.ticks, first.ticks);
}

TEST(Evaluate, SummarizesSeededTestEpisodes) {
  const Map paper = *builtin_map("paper");
  const auto r = evaluate_policy(paper, "always-go", {1.0, 1.0}, 400, 11);
  EXPECT_EQ(r.policy, "always-go");
  EXPECT_EQ(r.map, "paper");
  EXPECT_EQ(r.episodes, 400U);
  EXPECT_EQ(r.goals, (std::vector<std::string>{"reach_target", "stay_safe"}));
  EXPECT_NEAR(r.death_rate + r.reach_rate + r.timeout_rate, 1.0, 1e-12);
  EXPECT_GT(r.death_rate, 0.0);
  EXPECT_NEAR(r.mean_reward, 0.5 * r.mean_components[0] + 0.5 * r.mean_components[1], 1e-12);
  EXPECT_NEAR(r.ci95.high - r.mean_reward, 1.96 * r.reward_sd / 20.0, 1e-12);  // √400 = 20
  EXPECT_NEAR(r.mean_reward - r.ci95.low, r.ci95.high - r.mean_reward, 1e-12);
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
  EXPECT_NEAR(c.difference, c.b.mean_reward - c.a.mean_reward, 1e-12);
  EXPECT_EQ(c.a.mean_reward, evaluate_policy(paper, "always-go", {1, 1}, 300, 5).mean_reward);
  EXPECT_EQ(c.b.mean_reward, evaluate_policy(paper, "hide-when-enemy", {1, 1}, 300, 5).mean_reward);
  EXPECT_NEAR(c.ci95.high - c.difference, 1.96 * c.difference_sd / std::sqrt(300.0), 1e-12);
  // Common random numbers: the policies' rewards move together, so the paired spread is
  // below what two independent samples would give.
  EXPECT_LT(c.difference_sd, std::hypot(c.a.reward_sd, c.b.reward_sd));
}

TEST(Evaluate, WritesJson) {
  const auto c = compare_policies(*builtin_map("paper"), {1.1, 1.0}, 50, 1);
  const auto j = to_json(c);
  EXPECT_EQ(j["a"]["policy"], "always-go");
  EXPECT_EQ(j["b"]["policy"], "hide-when-enemy");
  EXPECT_EQ(j["a"]["priorities"]["reach_target"], 1.1);
  EXPECT_EQ(j["b"]["components"]["stay_safe"], c.b.mean_components[1]);
  EXPECT_EQ(j["difference"]["mean"], c.difference);
  EXPECT_EQ(j["difference"]["ci95"][0], c.ci95.low);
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
