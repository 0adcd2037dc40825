// The learners against a scripted world whose decisions are known in advance.
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/episode.hpp"
#include "agent/learner.hpp"
#include "tests/support/scripted_world.hpp"

namespace {

using namespace sanrl::agent;
using sanrl::test::ScriptedWorld;

std::shared_ptr<const SpreadingNetwork> navigation(double omega = 20) {
  auto doc = nlohmann::json::parse(R"({
    "name": "navigation",
    "conditions": ["AtTarget", "Enemy"],
    "modules": [
      {"name": "GoToTarget", "pre": ["!AtTarget"], "add": ["AtTarget"]},
      {"name": "Hide", "pre": ["Enemy"], "add": ["!Enemy"]}
    ],
    "goals": [
      {"name": "reach_target", "literal": "AtTarget"},
      {"name": "stay_safe", "literal": "!Enemy"}
    ]
  })");
  doc["params"]["omega"] = omega;
  auto net = network_from_json(doc);
  EXPECT_TRUE(net.ok());
  return std::make_shared<const SpreadingNetwork>(std::move(net).value());
}

constexpr std::size_t k_go = 0, k_hide = 1;  // module indices in navigation()
constexpr double k_time = -0.4, k_health = -0.2, k_reward = -0.3;  // equal priorities: the mean

State state(const Network& n, const char* literals) { return parse_state(n, literals).value(); }

struct Harness {
  std::shared_ptr<const SpreadingNetwork> net = navigation();
  ScriptedWorld world;
  WorldBinding binding;
  std::unique_ptr<Learner> learner;

  Harness(LearnerKind kind, std::vector<ScriptedWorld::Step> script, std::size_t behaviour_ticks,
          LearnerParams params = {0.9, 0.1, 0.0})
      : world(std::move(script), behaviour_ticks, k_time, k_health),
        binding(WorldBinding::bind(net->network(), world).value()),
        learner(make_learner(kind, net, params, 42)) {}

  EpisodeResult run(std::uint64_t seed, EpisodeMode mode = EpisodeMode::train) {
    return run_episode(*learner, world, binding, seed, mode);
  }
  const Network& network() const { return net->network(); }
};

// {Enemy} for 3 ticks, then {} until the target at tick 6: decisions (s1, x1), ({}, Go).
TEST(SanRl, UpdatesEachPairOfTheHistoryByItsDiscountFromTheEnd) {
  Harness h(LearnerKind::san_rl, {{0, false, true}, {3, false, false}, {6, true, false}}, 100);
  const auto result = h.run(1);
  EXPECT_DOUBLE_EQ(result.reward, k_reward);
  EXPECT_EQ(result.decisions, 2U);
  const auto& n = h.network();
  const auto& q = h.learner->q_table();
  const auto first = h.world.started().at(0) == 0 ? k_hide : k_go;  // world behaviour 0 is Hide
  // i = 1 for the first pair, i = 0 for the last: α γ^i r from Q = 0.
  EXPECT_NEAR(q.value(state(n, "Enemy"), first), 0.1 * 0.9 * k_reward, 1e-12);
  EXPECT_NEAR(q.value(state(n, ""), k_go), 0.1 * k_reward, 1e-12);
  EXPECT_EQ(q.value(state(n, "Enemy"), first == k_go ? k_hide : k_go), 0.0);
  EXPECT_EQ(q.value(state(n, ""), k_hide), 0.0) << "Hide is never executable in {}";

  // A second episode moves each value a step α toward γ^i r again.
  h.run(2);
  EXPECT_NEAR(q.value(state(n, ""), k_go), -0.03 + 0.1 * (k_reward + 0.03), 1e-12);
}

// Four decisions: ({Enemy},x1) ({},Go) ({Enemy},x3) ({},Go), i = 3, 2, 1, 0; the repeated
// pair ({},Go) is updated twice in order, first with γ^2 r, then with r.
TEST(SanRl, DiscountGrowsWithDistanceFromTheEnd) {
  Harness h(LearnerKind::san_rl,
            {{0, false, true}, {2, false, false}, {4, false, true}, {6, false, false}, {8, true, false}}, 100);
  const auto result = h.run(5);
  ASSERT_EQ(result.decisions, 4U);
  const auto& started = h.world.started();
  const auto& n = h.network();
  const auto& q = h.learner->q_table();
  const double r = k_reward, a = 0.1, g = 0.9;
  const double go_after_first = a * g * g * r;
  EXPECT_NEAR(q.value(state(n, ""), k_go), go_after_first + a * (r - go_after_first), 1e-12);
  const auto x1 = started[0] == 0 ? k_hide : k_go;
  const auto x3 = started[2] == 0 ? k_hide : k_go;
  if (x1 == x3) {
    const double after = a * g * g * g * r;
    EXPECT_NEAR(q.value(state(n, "Enemy"), x1), after + a * (g * r - after), 1e-12);
  } else {
    EXPECT_NEAR(q.value(state(n, "Enemy"), x1), a * g * g * g * r, 1e-12);
    EXPECT_NEAR(q.value(state(n, "Enemy"), x3), a * g * r, 1e-12);
  }
}

TEST(SanRl, TestEpisodesDoNotLearn) {
  Harness h(LearnerKind::san_rl, {{0, false, true}, {3, false, false}, {6, true, false}}, 100);
  h.run(1, EpisodeMode::test);
  EXPECT_EQ(h.learner->q_table().states(), 0U);
}

TEST(SanRl, NeverStartsABehaviourThatIsNotExecutable) {
  Harness h(LearnerKind::san_rl, {{0, false, false}, {2, false, true}, {5, false, false}, {9, true, false}}, 2,
            {0.9, 0.1, 0.5});
  for (std::uint64_t e = 0; e < 200; ++e) {
    const auto result = h.run(e);
    EXPECT_EQ(result.wasted_decisions, 0U);
  }
  EXPECT_EQ(h.learner->q_table().value(state(h.network(), ""), k_hide), 0.0);
}

TEST(SanRl, SameSeedSameQTable) {
  auto train = [](std::uint64_t seed) {
    Harness h(LearnerKind::san_rl, {{0, false, true}, {3, false, false}, {6, true, false}}, 100, {0.9, 0.1, 0.3});
    h.learner = make_learner(LearnerKind::san_rl, h.net, {0.9, 0.1, 0.3}, seed);
    for (std::uint64_t e = 0; e < 30; ++e) h.run(mix_seed(seed, e));
    return h.learner->q_table();
  };
  EXPECT_EQ(train(9), train(9));
  EXPECT_NE(train(9), train(10));
}

// A copy of the values decides every test episode as the learner itself does, and a test
// episode on it changes none of the original's values (the daemon's split test runs).
TEST(CloneValues, ACopyOfTheValuesRunsTheSameTestEpisodes) {
  for (auto kind : {LearnerKind::san_rl, LearnerKind::q_learning, LearnerKind::san_rl_vector,
                    LearnerKind::san_rl_consistent}) {
    SCOPED_TRACE(std::string(to_string(kind)));
    const std::vector<ScriptedWorld::Step> script = {{0, false, true}, {3, false, false}, {6, true, false}};
    Harness h(kind, script, 2, default_params(kind));
    for (std::uint64_t e = 0; e < 40; ++e) h.run(mix_seed(5, e));
    ASSERT_TRUE(h.learner->set_priorities({0.3, 1.0}) == std::nullopt);
    const auto copy = clone_values(*h.learner);
    EXPECT_EQ(copy->kind(), kind);
    EXPECT_EQ(copy->priorities(), h.learner->priorities());
    ASSERT_EQ(copy->q_tables().size(), h.learner->q_tables().size());
    for (std::size_t t = 0; t < copy->q_tables().size(); ++t) EXPECT_EQ(copy->q_tables()[t], h.learner->q_tables()[t]);
    EXPECT_EQ(copy->visits(), h.learner->visits());
    std::vector<QTable> before(h.learner->q_tables().begin(), h.learner->q_tables().end());
    ScriptedWorld other(script, 2, k_time, k_health);
    for (std::uint64_t e = 40; e < 50; ++e) {
      const auto seed = mix_seed(5, e);
      const auto a = run_episode(*copy, other, h.binding, seed, EpisodeMode::test);
      const auto b = h.run(seed, EpisodeMode::test);
      EXPECT_EQ(a.reward, b.reward);
      EXPECT_EQ(a.components, b.components);
      EXPECT_EQ(a.decisions, b.decisions);
      EXPECT_EQ(a.ticks, b.ticks);
      EXPECT_EQ(a.outcome, b.outcome);
    }
    for (std::size_t t = 0; t < before.size(); ++t) EXPECT_EQ(h.learner->q_tables()[t], before[t]);
  }
}

// Q({Enemy}, Hide) = 0.5 and Q({}, Go) = 0.2 make greedy choices known: Hide, then Go.
TEST(QLearning, OneStepUpdateAfterEveryDecisionAndTerminalTargetIsTheReward) {
  Harness h(LearnerKind::q_learning, {{0, false, true}, {3, false, false}, {6, true, false}}, 100);
  const auto& n = h.network();
  auto& q = h.learner->q_table();
  q.at(state(n, "Enemy"), k_hide) = 0.5;
  q.at(state(n, ""), k_go) = 0.2;
  const auto result = h.run(1);
  EXPECT_EQ(result.decisions, 2U);
  EXPECT_EQ(result.wasted_decisions, 0U);
  EXPECT_NEAR(q.value(state(n, "Enemy"), k_hide), 0.5 + 0.1 * (0.9 * 0.2 - 0.5), 1e-12);
  EXPECT_NEAR(q.value(state(n, ""), k_go), 0.2 + 0.1 * (k_reward - 0.2), 1e-12);
}

// Q({}, Hide) = 0.9 makes it pick Hide where Hide cannot run: the behaviour halts after 3
// ticks and it chooses again in the same state, at ticks 0, 3, 6 and 9, until the target.
TEST(QLearning, PicksNonExecutableModulesAndCountsTheWaste) {
  Harness h(LearnerKind::q_learning, {{0, false, false}, {10, true, false}}, 3);
  const auto& n = h.network();
  auto& q = h.learner->q_table();
  q.at(state(n, ""), k_hide) = 0.9;
  const auto result = h.run(1);
  EXPECT_EQ(result.decisions, 4U);
  EXPECT_EQ(result.wasted_decisions, 4U);
  double v = 0.9;
  for (int i = 0; i < 3; ++i) v += 0.1 * (0.9 * v - v);  // s' = s: max Q(s,·) is Hide itself
  v += 0.1 * (k_reward - v);
  EXPECT_NEAR(q.value(state(n, ""), k_hide), v, 1e-12);
}

// ---- the sound estimates (learner parameters, off in the paper's learners) ----

LearnerParams sound(LearnerParams p = {1.0, 0.1, 0.0}) {
  p.first_visit = true;
  p.alpha_min = 0.05;
  return p;
}

// One executable module whose value drives its activation to 0 in every cycle: the paper's
// SAN-RL chooses nothing (the freeze, counted as undecided); with fallback, the module.
TEST(SoundEstimates, FallbackChoosesTheOnlyExecutableModuleWhateverItsValue) {
  const auto net = navigation(1.0);
  const auto& n = net->network();
  for (const bool fallback : {false, true}) {
    LearnerParams p{0.9, 0.1, 0.0};
    p.fallback = fallback;
    auto learner = make_learner(LearnerKind::san_rl, net, p, 1);
    learner->q_table().at(state(n, ""), k_go) = -1000;  // ωQ = -1000 a cycle
    learner->begin_episode(1, EpisodeMode::test);
    const auto d = learner->decide(state(n, ""));
    if (!fallback) {
      EXPECT_FALSE(d) << "the freeze of the paper's rule";
    } else {
      ASSERT_TRUE(d);
      EXPECT_EQ(d->module, k_go);
      EXPECT_TRUE(d->fallback);
    }
  }
  // In an episode the freeze is counted; the consistent learner never has one.
  Harness paper(LearnerKind::san_rl, {{0, false, false}, {4, true, false}}, 100, {0.9, 0.1, 0.0});
  paper.learner = make_learner(LearnerKind::san_rl, navigation(1.0), {0.9, 0.1, 0.0}, 1);
  paper.learner->q_table().at(state(n, ""), k_go) = -1000;
  EXPECT_GE(paper.run(1, EpisodeMode::test).undecided, 1U);
  auto consistent = make_learner(LearnerKind::san_rl_consistent, navigation(1.0),
                                 default_params(LearnerKind::san_rl_consistent), 1);
  for (auto& table : consistent->q_tables()) table.at(state(n, ""), k_go) = -1000;
  consistent->begin_episode(1, EpisodeMode::test);
  EXPECT_TRUE(consistent->decide(state(n, "")));
}

// ({Enemy},x1) ({},Go) ({Enemy},x3) ({},Go): at its first visit only, ({},Go) takes one
// update, from γ = 1 the episode's reward; the visit-aware first step takes it whole.
TEST(SoundEstimates, FirstVisitAndVisitAwareStepsEstimateTheReward) {
  Harness h(LearnerKind::san_rl,
            {{0, false, true}, {2, false, false}, {4, false, true}, {6, false, false}, {8, true, false}}, 100,
            sound());
  ASSERT_EQ(h.run(5).decisions, 4U);
  const auto& n = h.network();
  EXPECT_DOUBLE_EQ(h.learner->q_table().value(state(n, ""), k_go), k_reward) << "α_1 = 1, γ = 1";
  EXPECT_EQ(h.learner->visits().value(state(n, ""), k_go), 1.0) << "one update for the repeated pair";
  const auto& t = h.learner->touched();
  EXPECT_EQ(std::count(t.begin(), t.end(), Touched{state(n, ""), k_go}), 1);
  h.run(6);
  EXPECT_DOUBLE_EQ(h.learner->q_table().value(state(n, ""), k_go), k_reward) << "the mean of two equal returns";
  EXPECT_EQ(h.learner->visits().value(state(n, ""), k_go), 2.0);
  // The paper's rule, every occurrence at a constant α, for contrast.
  Harness paper(LearnerKind::san_rl,
                {{0, false, true}, {2, false, false}, {4, false, true}, {6, false, false}, {8, true, false}}, 100,
                {1.0, 0.1, 0.0});
  paper.run(5);
  EXPECT_EQ(paper.learner->visits().value(state(n, ""), k_go), 2.0);
  EXPECT_NEAR(paper.learner->q_table().value(state(n, ""), k_go), 0.1 * k_reward + 0.1 * (k_reward - 0.1 * k_reward), 1e-12);
}

// Reward-to-go: each decision is credited with the reward less what had accrued when it was
// taken: health had lost 0.1 by tick 3, so ({}, Go) at tick 3 answers for the other 0.1.
TEST(SoundEstimates, RewardToGoCreditsEachDecisionWithWhatCameAfterIt) {
  auto p = sound();
  p.reward_to_go = true;
  Harness h(LearnerKind::san_rl_vector, {{0, false, true}, {3, false, false}, {6, true, false}}, 100, p);
  h.world.accrue(3, -0.1, 0.0);
  ASSERT_EQ(h.run(1).decisions, 2U);
  const auto& n = h.network();
  const auto reach = *n.find_goal("reach_target"), safe = *n.find_goal("stay_safe");
  const auto first = h.world.started().at(0) == 0 ? k_hide : k_go;
  const auto q = h.learner->q_tables();
  EXPECT_DOUBLE_EQ(q[safe].value(state(n, "Enemy"), first), k_health);
  EXPECT_DOUBLE_EQ(q[safe].value(state(n, ""), k_go), k_health + 0.1);
  EXPECT_DOUBLE_EQ(q[reach].value(state(n, ""), k_go), k_time);
}

// ({Enemy}, {}, {Enemy}, {}), half the decisions exploring. Held, the second {Enemy} decision
// repeats the first whatever it was; free, it is drawn again and differs at times.
TEST(SoundEstimates, AHeldChoiceRepeatsAtEveryVisitOfItsState) {
  const std::vector<ScriptedWorld::Step> script{
      {0, false, true}, {2, false, false}, {4, false, true}, {6, false, false}, {8, true, false}};
  for (const bool hold : {true, false}) {
    auto p = sound();
    p.epsilon = 0.5;
    p.hold_choice = hold;
    Harness h(LearnerKind::san_rl_vector, script, 100, p);
    int differ = 0;
    for (std::uint64_t seed = 1; seed <= 40; ++seed) {
      ASSERT_EQ(h.run(seed).decisions, 4U);
      differ += h.world.started().at(0) != h.world.started().at(2);
    }
    if (hold) EXPECT_EQ(differ, 0);
    else EXPECT_GT(differ, 0);
  }
}

// A held choice holds only while the priorities do: a change mid-episode is a new task, and
// the next decision in the state is made afresh (the network spreading at the new ones).
TEST(SoundEstimates, APriorityChangeMidEpisodeReleasesTheHeldChoices) {
  const auto net = navigation(0.0);
  const auto& n = net->network();
  const auto enemy = state(n, "Enemy");
  auto p = default_params(LearnerKind::san_rl_consistent);
  p.epsilon = 0;
  auto learner = make_learner(LearnerKind::san_rl_consistent, net, p, 1);
  const std::vector<double> safe{0.2, 1.0}, hurry{5.0, 1.0};
  ASSERT_FALSE(learner->set_priorities(safe));
  const auto at_safe = learner->greedy_choice(enemy);
  ASSERT_FALSE(learner->set_priorities(hurry));
  const auto at_hurry = learner->greedy_choice(enemy);
  ASSERT_TRUE(at_safe && at_hurry);
  ASSERT_NE(*at_safe, *at_hurry) << "the goal term decides between them";

  ASSERT_FALSE(learner->set_priorities(safe));
  learner->begin_episode(1, EpisodeMode::test);
  const auto first = learner->decide(enemy);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->module, *at_safe);
  (void)learner->decide(state(n, ""));
  const auto again = learner->decide(enemy);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->module, *at_safe) << "held";
  EXPECT_GT(again->cycles, 0U) << "the network spreads at a held decision too";
  ASSERT_FALSE(learner->set_priorities(hurry));
  (void)learner->decide(state(n, ""));
  const auto after = learner->decide(enemy);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->module, *at_hurry) << "chosen afresh after the change";
}

// An exploration with balanced_exploration takes the module tried least in the state.
TEST(SoundEstimates, BalancedExplorationTriesTheLeastTriedModule) {
  const auto net = navigation(1.0);
  const auto& n = net->network();
  auto p = default_params(LearnerKind::san_rl_consistent);
  p.epsilon = 1;
  auto learner = make_learner(LearnerKind::san_rl_consistent, net, p, 3);
  learner->visits().at(state(n, "Enemy"), k_go) = 5;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    learner->begin_episode(seed, EpisodeMode::train);
    const auto d = learner->decide(state(n, "Enemy"));
    ASSERT_TRUE(d);
    EXPECT_TRUE(d->explored);
    EXPECT_EQ(d->module, k_hide);
  }
}

// Known values overrule the network only by a gap beyond their own uncertainty: the same
// gap of 0.1 overrules when the returns never varied, and not when they spread by ±1.
TEST(SanRlConsistent, KnownValuesOverruleTheNetworkOnlyByAConfidentGap) {
  const auto net = navigation(0.0);  // ω = 0: the values act through the review alone
  const auto& n = net->network();
  const auto enemy = state(n, "Enemy");
  auto learner = make_learner(LearnerKind::san_rl_consistent, net, default_params(LearnerKind::san_rl_consistent), 1);
  const auto chosen = learner->greedy_choice(enemy);
  ASSERT_TRUE(chosen);
  const std::size_t other = *chosen == k_go ? k_hide : k_go;
  auto& consistent = dynamic_cast<SanRlConsistentLearner&>(*learner);
  auto set = [&](double spread) {
    for (const std::size_t x : {*chosen, other}) {
      const double mean = x == other ? -0.2 : -0.3;
      learner->visits().at(enemy, x) = 100;
      for (auto& q : learner->q_tables()) q.at(enemy, x) = mean;
      // moments: (g, g) then (g, h): each goal's return spread by ±spread, the goals independent
      auto m = consistent.moments();
      ASSERT_EQ(m.size(), 3U);
      m[0].at(enemy, x) = mean * mean + spread * spread;
      m[1].at(enemy, x) = mean * mean;
      m[2].at(enemy, x) = mean * mean + spread * spread;
    }
  };
  set(0.0);
  EXPECT_EQ(learner->greedy_choice(enemy), other) << "a certain gap of 0.1 overrules";
  set(1.0);
  EXPECT_EQ(learner->greedy_choice(enemy), chosen) << "within two standard errors (0.11 each)";
  LearnerParams bad = default_params(LearnerKind::san_rl_consistent);
  bad.confidence = -1;
  ASSERT_TRUE(validate(bad));
  EXPECT_EQ(validate(bad)->path, "confidence");
}

// Q-learning with reward_to_go: time costs reward as it passes. By tick 3, when the second
// decision is taken, health had accrued −0.1 and time −0.2 (−0.15 at 1:1): the first step's
// target is that, where the paper's Q-learning sees 0 until the end.
TEST(QLearning, RewardAsItAccruesMakesTheStepsCostWhatTheyCost) {
  for (const bool to_go : {true, false}) {
    LearnerParams p{1.0, 1.0, 0.0};
    p.reward_to_go = to_go;
    p.executable_max = true;
    Harness h(LearnerKind::q_learning, {{0, false, true}, {3, false, false}, {6, true, false}}, 100, p);
    h.world.accrue(3, -0.1, -0.2);
    const auto r = h.run(1);
    ASSERT_GE(r.decisions, 2U);
    const auto first = h.world.started().at(0) == 0 ? k_hide : k_go;
    const double q = h.learner->q_table().value(state(h.network(), "Enemy"), first);
    if (to_go) EXPECT_DOUBLE_EQ(q, -0.15);
    else EXPECT_DOUBLE_EQ(q, 0.0);
  }
}

// A cancelled episode never happened: what Q-learning updated on its way is put back.
TEST(QLearning, ACancelledEpisodeLeavesItsValuesAsTheyWere) {
  struct CancelAfter final : EpisodeObserver {
    int ticks = 0;
    void on_tick(const World&) override { ++ticks; }
    bool cancelled() const override { return ticks >= 5; }
  };
  Harness h(LearnerKind::q_learning, {{0, false, false}, {10, true, false}}, 3, {0.9, 0.1, 0.0});
  const auto& n = h.network();
  h.learner->q_table().at(state(n, ""), k_hide) = 0.9;
  const auto q_before = h.learner->q_table();
  const auto visits_before = h.learner->visits();
  CancelAfter cancel;
  const auto result = run_episode(*h.learner, h.world, h.binding, 1, EpisodeMode::train, &cancel);
  ASSERT_TRUE(result.cancelled);
  ASSERT_GE(result.decisions, 2U) << "it updated on its way";
  EXPECT_EQ(h.learner->q_table(), q_before);
  EXPECT_EQ(h.learner->visits(), visits_before);
  EXPECT_TRUE(h.learner->touched().empty());
}

// executable_max: the bootstrap takes the best module that can run in s', not a value
// learned for one that cannot.
TEST(QLearning, TheExecutableMaximumBootstrapsOverModulesThatCanRun) {
  LearnerParams p{0.9, 0.1, 0.0};
  p.executable_max = true;
  Harness h(LearnerKind::q_learning, {{0, false, true}, {3, false, false}, {6, true, false}}, 100, p);
  const auto& n = h.network();
  auto& q = h.learner->q_table();
  q.at(state(n, "Enemy"), k_hide) = 0.5;
  q.at(state(n, ""), k_go) = 0.2;
  q.at(state(n, ""), k_hide) = -0.1;  // Hide cannot run in {}: with the plain maximum it would not count either
  q.at(state(n, "Enemy"), k_go) = 0.1;
  h.run(1);
  EXPECT_NEAR(q.value(state(n, "Enemy"), k_hide), 0.5 + 0.1 * (0.9 * 0.2 - 0.5), 1e-12);
  Harness big(LearnerKind::q_learning, {{0, false, true}, {3, false, false}, {6, true, false}}, 100, p);
  auto& qb = big.learner->q_table();
  qb.at(state(n, "Enemy"), k_hide) = 0.5;
  qb.at(state(n, ""), k_go) = 0.2;
  qb.at(state(n, ""), k_hide) = 3.0;  // a value for a module that cannot run in {}: greedy picks it, the bootstrap does not count it
  big.run(1);
  EXPECT_NEAR(qb.value(state(n, "Enemy"), k_hide), 0.5 + 0.1 * (0.9 * 0.2 - 0.5), 1e-12);
}

TEST(Learner, PrioritiesAreValidatedAndSteerTheGreedyChoice) {
  auto net = navigation();
  SanRlLearner learner(net, {}, 1);
  const auto enemy = state(net->network(), "Enemy");
  EXPECT_FALSE(learner.set_priorities({1.1, 1.0}));
  EXPECT_EQ(learner.greedy_choice(enemy), k_go);
  EXPECT_FALSE(learner.set_priorities({1.0, 1.1}));
  EXPECT_EQ(learner.greedy_choice(enemy), k_hide);

  auto negative = learner.set_priorities({-1.0, 1.0});
  ASSERT_TRUE(negative);
  EXPECT_EQ(negative->what(), "reach_target: must be >= 0");
  EXPECT_TRUE(learner.set_priorities({1.0, std::nan("")}));
  EXPECT_TRUE(learner.set_priorities({1.0}));
  EXPECT_EQ(learner.priorities()[1], 1.1) << "a rejected change leaves the priorities as they were";
}

TEST(Learner, ParametersAreValidated) {
  EXPECT_EQ(validate(LearnerParams{1.5, 0.1, 0.1})->path, "gamma");
  EXPECT_EQ(validate(LearnerParams{0.9, -0.1, 0.1})->path, "alpha");
  EXPECT_EQ(validate(LearnerParams{0.9, 0.1, std::nan("")})->path, "epsilon");
  EXPECT_FALSE(validate(LearnerParams{}));
  EXPECT_THROW(SanRlLearner(navigation(), LearnerParams{0.9, 2.0, 0.1}, 1), std::invalid_argument);
}

TEST(Reward, CombinedByTheCurrentPriorities) {
  const double c[] = {-0.4, -0.2};
  const double equal[] = {1.0, 1.0};
  const double target[] = {1.1, 1.0};
  const double none[] = {0.0, 0.0};
  EXPECT_DOUBLE_EQ(combine_reward(c, equal), -0.3);
  EXPECT_DOUBLE_EQ(combine_reward(c, target), (1.1 * -0.4 + 1.0 * -0.2) / 2.1);
  EXPECT_DOUBLE_EQ(combine_reward(c, none), -0.3);
}

// ---- san-rl-vector: one value Q_g(s, x) per goal, each learned from that goal's reward
// component, combined under the current priorities as ω Σ_g (p_g / Σp) Q_g(s, x). ----

constexpr std::size_t k_reach = 0, k_safe = 1;  // goal indices in navigation()

TEST(SanRlVector, IsALearnerOfItsOwnKind) {
  EXPECT_EQ(learner_kind_from_string("san-rl-vector"), LearnerKind::san_rl_vector);
  EXPECT_EQ(to_string(LearnerKind::san_rl_vector), "san-rl-vector");
  auto learner = make_learner(LearnerKind::san_rl_vector, navigation(), {}, 1);
  EXPECT_EQ(learner->kind(), LearnerKind::san_rl_vector);
  EXPECT_TRUE(learner->per_goal_values());
  EXPECT_EQ(learner->q_tables().size(), 2U) << "one table per goal";
  EXPECT_FALSE(make_learner(LearnerKind::san_rl, navigation(), {}, 1)->per_goal_values());
}

// {Enemy} for 3 ticks, then {} until the target at tick 6: the history is (({Enemy}, x1), ({}, Go)),
// i = 1 and 0. Each Q_g moves α toward γ^i r_g, r_g its own goal's component.
TEST(SanRlVector, EachGoalsValueLearnsFromItsOwnComponent) {
  Harness h(LearnerKind::san_rl_vector, {{0, false, true}, {3, false, false}, {6, true, false}}, 100);
  auto& learner = h.learner;
  ASSERT_EQ(h.run(1).decisions, 2U);
  const auto& n = h.network();
  const auto first = h.world.started().at(0) == 0 ? k_hide : k_go;  // world behaviour 0 is Hide
  const auto& reach = learner->q_tables()[k_reach];
  const auto& safe = learner->q_tables()[k_safe];
  EXPECT_NEAR(reach.value(state(n, "Enemy"), first), 0.1 * 0.9 * k_time, 1e-12);
  EXPECT_NEAR(safe.value(state(n, "Enemy"), first), 0.1 * 0.9 * k_health, 1e-12);
  EXPECT_NEAR(reach.value(state(n, ""), k_go), 0.1 * k_time, 1e-12);
  EXPECT_NEAR(safe.value(state(n, ""), k_go), 0.1 * k_health, 1e-12);
  EXPECT_EQ(reach.value(state(n, ""), k_hide), 0.0);

  // A second episode: each value a further step α toward its own target.
  h.run(2);
  EXPECT_NEAR(learner->q_tables()[k_reach].value(state(n, ""), k_go), -0.04 + 0.1 * (k_time + 0.04), 1e-12);
  EXPECT_NEAR(learner->q_tables()[k_safe].value(state(n, ""), k_go), -0.02 + 0.1 * (k_health + 0.02), 1e-12);

  // Test episodes do not learn.
  const auto before = learner->q_tables()[k_reach];
  h.run(3, EpisodeMode::test);
  EXPECT_EQ(learner->q_tables()[k_reach], before);
}

// The value activation under priorities (3, 1): Σ_g (p_g / Σp) Q_g = 0.75 Q_reach + 0.25 Q_safe,
// worked out by hand, is exactly what a SAN-RL learner with that single Q spreads.
TEST(SanRlVector, CombinesTheGoalsValuesUnderTheCurrentPriorities) {
  auto net = navigation();
  const auto& n = net->network();
  const auto enemy = state(n, "Enemy");
  SanRlVectorLearner vector(net, {0.9, 0.1, 0.0}, 7);
  vector.q_tables()[k_reach].at(enemy, k_go) = -0.1;
  vector.q_tables()[k_safe].at(enemy, k_go) = -0.9;
  vector.q_tables()[k_reach].at(enemy, k_hide) = -0.5;
  vector.q_tables()[k_safe].at(enemy, k_hide) = -0.1;
  SanRlLearner scalar(net, {0.9, 0.1, 0.0}, 7);
  scalar.q_table().at(enemy, k_go) = 0.75 * -0.1 + 0.25 * -0.9;    // -0.3
  scalar.q_table().at(enemy, k_hide) = 0.75 * -0.5 + 0.25 * -0.1;  // -0.4
  ASSERT_FALSE(vector.set_priorities({3.0, 1.0}));
  ASSERT_FALSE(scalar.set_priorities({3.0, 1.0}));
  vector.begin_episode(11, EpisodeMode::test);
  scalar.begin_episode(11, EpisodeMode::test);
  const auto dv = vector.decide(enemy);
  const auto ds = scalar.decide(enemy);
  ASSERT_TRUE(dv && ds);
  EXPECT_EQ(dv->module, ds->module);
  EXPECT_EQ(dv->cycles, ds->cycles);
  ASSERT_EQ(vector.activation().size(), 2U);
  for (std::size_t x = 0; x < 2; ++x) EXPECT_NEAR(vector.activation()[x], scalar.activation()[x], 1e-9) << x;
  EXPECT_EQ(vector.greedy_choice(enemy), scalar.greedy_choice(enemy));
}

// The point of per-goal values: the same learned tables rank the modules the way the reward
// of the current priorities does. Go costs safety (Q_safe −1), Hide a little time (Q_reach
// −0.2). At reach_target 1.2 the goal activations alone would run (Q = 0 picks Go), but the
// reward at 1.2 : 1 is −0.45 for Go against −0.11 for Hide, so it hides; at 8 : 1 it runs.
// The values outweigh a priority difference of 0.2 only with ω well above ζ Δp (= 14 here):
// ω 100 (with the default ω 20, ζ's share of the activation decides).
TEST(SanRlVector, APriorityChangeReweighsTheLearnedValues) {
  auto net = navigation(100);
  const auto& n = net->network();
  const auto enemy = state(n, "Enemy");
  SanRlLearner untrained(net, {}, 3);
  ASSERT_FALSE(untrained.set_priorities({1.2, 1.0}));
  ASSERT_EQ(untrained.greedy_choice(enemy), k_go);
  SanRlVectorLearner learner(net, {}, 3);
  learner.q_tables()[k_safe].at(enemy, k_go) = -1.0;
  learner.q_tables()[k_reach].at(enemy, k_hide) = -0.2;
  ASSERT_FALSE(learner.set_priorities({1.2, 1.0}));
  EXPECT_EQ(learner.greedy_choice(enemy), k_hide);
  ASSERT_FALSE(learner.set_priorities({8.0, 1.0}));
  EXPECT_EQ(learner.greedy_choice(enemy), k_go);
}

// Trained at equal priorities, the combined value is SAN-RL's own Q: the update is linear in
// the reward, and the reward is the mean of the components.
TEST(SanRlVector, AtEqualPrioritiesItLearnsWhatSanRlLearns) {
  const std::vector<ScriptedWorld::Step> script = {{0, false, true}, {3, false, false}, {6, true, false}};
  Harness vector(LearnerKind::san_rl_vector, script, 100, {0.9, 0.1, 0.3});
  Harness scalar(LearnerKind::san_rl, script, 100, {0.9, 0.1, 0.3});
  for (std::uint64_t e = 0; e < 40; ++e) {
    vector.run(mix_seed(5, e));
    scalar.run(mix_seed(5, e));
  }
  const auto& q = vector.learner->q_tables();
  ASSERT_GT(scalar.learner->q_table().states(), 0U);
  for (const auto& [s, row] : scalar.learner->q_table().rows())
    for (std::size_t x = 0; x < row.size(); ++x)
      EXPECT_NEAR(0.5 * (q[k_reach].value(s, x) + q[k_safe].value(s, x)), row[x], 1e-12);
}

}  // namespace

// ---- continuous conditions (docs/algorithm.md §6) ----

namespace {

// navigation() with a third condition, Level, read from the scripted world's "level" sensor
// through the ramp 0..1 (its truth is the reading), and the two decision parameters.
std::shared_ptr<const SpreadingNetwork> sensed_navigation(double truth_step, double decision_period) {
  auto doc = to_json(navigation()->network());
  doc["conditions"].push_back({{"name", "Level"}, {"sensor", "level"}, {"activator", {{"kind", "ramp"}, {"from", 0}, {"to", 1}}}});
  doc["params"]["truth_step"] = truth_step;
  doc["params"]["decision_period"] = decision_period;
  auto net = network_from_json(doc);
  EXPECT_TRUE(net.ok()) << (net.ok() ? "" : net.error().what());
  return std::make_shared<const SpreadingNetwork>(std::move(net).value());
}

// The ticks at which an episode decided: the scripted world starts a behaviour at each.
std::vector<std::size_t> decision_ticks(double truth_step, double decision_period) {
  auto net = sensed_navigation(truth_step, decision_period);
  // No enemy; the target at tick 100; no behaviour halts before it; the level rises by 0.01 a tick.
  ScriptedWorld world({{0, false, false}, {100, true, false}}, 1000, k_time, k_health);
  std::vector<std::size_t> ticks;
  struct Recorder : EpisodeObserver {
    const ScriptedWorld* world;
    std::vector<std::size_t>* ticks;
    void on_decision(const State&, const Decision&, std::span<const double>) override {
      ticks->push_back(static_cast<std::size_t>(world->time()));
    }
  } recorder;
  recorder.world = &world;
  recorder.ticks = &ticks;
  world.set_level([](std::size_t tick) { return static_cast<double>(tick) / 100; });
  const auto binding = WorldBinding::bind(net->network(), world).value();
  EXPECT_TRUE(binding.continuous());
  auto learner = make_learner(LearnerKind::san_rl, net, {0.9, 0.1, 0.0}, 42);
  const auto r = run_episode(*learner, world, binding, 7, EpisodeMode::train, &recorder);
  EXPECT_EQ(r.decisions, ticks.size());
  EXPECT_EQ(r.outcome, "reached");
  return ticks;
}

}  // namespace

// A decision at the start; then when Level's truth has moved by more than truth_step since the
// last decision (0 -> 0.26 at tick 26), when the discretised state changes (Level holds from
// 0.5, tick 50), and again 0.26 later (tick 76). With a period instead, every 10 ticks.
TEST(ContinuousEpisode, DecidesWhenATruthMovesTheStateChangesOrThePeriodPasses) {
  EXPECT_EQ(decision_ticks(0.25, 0), (std::vector<std::size_t>{0, 26, 50, 76}));
  EXPECT_EQ(decision_ticks(1.0, 10), (std::vector<std::size_t>{0, 10, 20, 30, 40, 50, 60, 70, 80, 90}));
  EXPECT_EQ(decision_ticks(1.0, 0), (std::vector<std::size_t>{0, 50})) << "only the state's change";
  // Whichever comes first: the period of 30 restarts at every decision.
  EXPECT_EQ(decision_ticks(0.25, 30), (std::vector<std::size_t>{0, 26, 50, 76}));
  EXPECT_EQ(decision_ticks(0.45, 20), (std::vector<std::size_t>{0, 20, 40, 50, 70, 90}));
}

// A world without the sensor a condition reads cannot run the network: the binding says which.
TEST(ContinuousEpisode, ABindingNeedsEverySensor) {
  auto doc = to_json(navigation()->network());
  doc["conditions"].push_back({{"name", "Low"}, {"sensor", "battery"}});
  auto net = network_from_json(doc).value();
  ScriptedWorld world({{0, false, false}}, 1, k_time, k_health);
  const auto binding = WorldBinding::bind(net, world);
  ASSERT_FALSE(binding.ok());
  EXPECT_EQ(binding.error().path, "conditions[2].sensor");
  EXPECT_EQ(binding.error().message, R"(the world provides no sensor "battery" (it provides level))");
  EXPECT_FALSE(WorldBinding::bind(navigation()->network(), world).value().continuous());
}

// A held choice runs only while the executability gate lets it (docs/algorithm.md §6): in the
// discretised state {A, B} the first decision, at truths 1 and 1, chooses X (both its
// preconditions hold); the second, at 0.6 and 0.6, is in the same state, but X's
// executability is 0.36, below θ_e 0.5, so the held X is dropped and Y, always executable, runs.
TEST(ContinuousEpisode, AHeldChoiceTheGateRefusesIsNotRun) {
  auto net = network_from_json(nlohmann::json::parse(R"({
    "name": "gate",
    "conditions": ["A", "B", "G"],
    "modules": [
      {"name": "X", "pre": ["A", "B"], "add": ["G"]},
      {"name": "Y", "pre": [], "add": ["G"]}
    ],
    "goals": [{"name": "g", "literal": "G"}]
  })"));
  ASSERT_TRUE(net.ok());
  const auto spreading = std::make_shared<const SpreadingNetwork>(std::move(net).value());
  const auto& n = spreading->network();
  for (const bool hold : {true, false}) {
    LearnerParams p{0.9, 0.1, 0.0};
    p.hold_choice = hold;
    auto learner = make_learner(LearnerKind::san_rl, spreading, p, 3);
    learner->begin_episode(1, EpisodeMode::train);
    const auto s = state(n, "A,B");
    learner->note_truths(std::vector<double>{1, 1, 0});
    const auto first = learner->decide(s);
    ASSERT_TRUE(first);
    ASSERT_EQ(first->module, 0U) << "X, both preconditions true";
    learner->note_truths(std::vector<double>{0.6, 0.6, 0});
    const auto second = learner->decide(s);
    ASSERT_TRUE(second) << "Y is executable";
    EXPECT_EQ(second->module, 1U) << (hold ? "the held X is refused by the gate" : "X is refused by the gate");
  }
}
