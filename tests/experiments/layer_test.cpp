// The experiments layer's shared pieces: the one estimate type, paired differences, the
// scoped priorities, the learning-curve runner, and a study rendered from its typed result.
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/agent.hpp"
#include "experiments/estimate.hpp"
#include "experiments/learning_curve.hpp"
#include "experiments/priority_guard.hpp"
#include "experiments/render/format.hpp"
#include "experiments/render/render.hpp"
#include "experiments/reproduce.hpp"
#include "experiments/study.hpp"
#include "sim/symbolic_world.hpp"

namespace {

using namespace sanrl::experiments;
namespace agent = sanrl::agent;
namespace sim = sanrl::sim;

TEST(Estimate, MeanSdAndTheNormalInterval) {
  const std::vector<double> v = {1, 2, 3, 4};
  const auto e = estimate_of(v);
  EXPECT_DOUBLE_EQ(e.mean, 2.5);
  EXPECT_NEAR(e.sd, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_EQ(e.n, 4U);
  EXPECT_NEAR(e.high - e.mean, k_z95 * e.sd / 2.0, 1e-12);
  EXPECT_NEAR(e.mean - e.low, e.high - e.mean, 1e-12);
  // The two routes agree but for rounding; evaluate's uses z = 1.96.
  const auto t = two_pass_estimate(v);
  EXPECT_NEAR(t.mean, e.mean, 1e-12);
  EXPECT_NEAR(t.sd, e.sd, 1e-12);
  EXPECT_NEAR(t.high - t.mean, 1.96 * t.sd / 2.0, 1e-12);
  // One value: no spread, no interval.
  const auto one = estimate_of(std::vector<double>{7});
  EXPECT_EQ(one.low, 7.0);
  EXPECT_EQ(one.high, 7.0);
}

TEST(Estimate, WilsonStaysInsideZeroAndOne) {
  const auto none = wilson(0, 20), all = wilson(20, 20);
  EXPECT_EQ(none.mean, 0.0);
  EXPECT_GE(none.low, 0.0 - 1e-15);
  EXPECT_GT(none.high, 0.0);
  EXPECT_EQ(all.mean, 1.0);
  EXPECT_LT(all.low, 1.0);
  EXPECT_LE(all.high, 1.0 + 1e-15);
  EXPECT_EQ(wilson(3, 0).n, 0U);
}

TEST(Estimate, APairedDifferenceRemovesWhatTheRunsShare) {
  // Two learners meeting the same episodes: large shared noise, a constant gap of 0.1.
  std::vector<double> a, b;
  for (int r = 0; r < 10; ++r) {
    const double shared = std::sin(r) * 5;
    a.push_back(shared + 0.1);
    b.push_back(shared);
  }
  const auto d = paired_difference(a, b);
  EXPECT_NEAR(d.mean, 0.1, 1e-12);
  EXPECT_LT(d.sd, 1e-9);
  EXPECT_EQ(d.n, 10U);
  EXPECT_GT(estimate_of(a).sd, 1.0);  // unpaired, the gap would be lost in the spread
}

class JobsWorld : public ::testing::Test {
 protected:
  sim::SymbolicDomain domain = sim::builtin_symbolic_domain("jobs").value();
  std::shared_ptr<const agent::SpreadingNetwork> net = std::make_shared<const agent::SpreadingNetwork>(domain.network);
  sim::SymbolicWorld world{domain};
  agent::WorldBinding binding = agent::WorldBinding::bind(net->network(), world).value();
};

TEST_F(JobsWorld, ScopedPrioritiesPutTheOldOnesBackEvenOnAnException) {
  auto learner = agent::make_learner(agent::LearnerKind::san_rl, net, agent::default_params(agent::LearnerKind::san_rl), 1);
  const auto before = learner->priorities();
  std::vector<double> changed(before.size(), 3.0);
  {
    const ScopedPriorities at(*learner, changed);
    EXPECT_EQ(learner->priorities(), changed);
  }
  EXPECT_EQ(learner->priorities(), before);
  try {
    const ScopedPriorities at(*learner, changed);
    throw std::runtime_error("a failing episode");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(learner->priorities(), before);
  // Priorities the policy refuses are refused loudly, and nothing changes.
  EXPECT_THROW(ScopedPriorities(*learner, std::vector<double>(before.size(), -1.0)), std::logic_error);
  EXPECT_EQ(learner->priorities(), before);
}

TEST_F(JobsWorld, TheLearningCurveRunnerRecordsABlockPerBlockOfTraining) {
  const CurveSchedule schedule{20, 5, 2};
  std::vector<std::size_t> blocks_seen;
  CurveHooks hooks;
  hooks.on_block_end = [&](agent::Agent& a, std::size_t run, std::size_t block) {
    EXPECT_EQ(a.episodes(), (block + 1) * 5 * 3);  // each training episode and its 2 tests
    blocks_seen.push_back(run * 10 + block);
  };
  const auto params = agent::default_params(agent::LearnerKind::san_rl);
  const auto runs = train_runs(agent::LearnerKind::san_rl, net, params, 2, 42, world, binding, schedule, hooks);
  ASSERT_EQ(runs.size(), 2U);
  EXPECT_EQ(blocks_seen, (std::vector<std::size_t>{0, 1, 2, 3, 10, 11, 12, 13}));
  for (const auto& run : runs) {
    ASSERT_EQ(run.block_means.size(), 4U);
    for (double v : run.block_means) EXPECT_TRUE(v <= 0 && v >= -1) << v;
    EXPECT_GT(run.decisions, 0.0);
    EXPECT_EQ(run.wasted, 0.0);  // SAN-RL never picks a module that cannot run
  }
  // Seeded alike: the same stream gives the same curve.
  const auto again = train_runs(agent::LearnerKind::san_rl, net, params, 2, 42, world, binding, schedule);
  EXPECT_EQ(again[1].block_means, runs[1].block_means);
  const auto curve = curve_over_runs(runs);
  ASSERT_EQ(curve.size(), 4U);
  EXPECT_DOUBLE_EQ(curve[0].mean, 0.5 * (runs[0].block_means[0] + runs[1].block_means[0]));
  // A block test of the caller's replaces the per-episode tests' mean.
  CurveHooks fixed;
  fixed.block_test = [](agent::Agent&, agent::World&, std::size_t, std::size_t block) { return -0.1 * static_cast<double>(block); };
  const auto tested = train_runs(agent::LearnerKind::san_rl, net, params, 1, 42, world, binding, {20, 5, 0}, fixed);
  ASSERT_EQ(tested[0].block_means.size(), 4U);
  for (std::size_t b = 0; b < 4; ++b) EXPECT_DOUBLE_EQ(tested[0].block_means[b], -0.1 * static_cast<double>(b));
  EXPECT_EQ(episodes_to(std::vector<double>{-0.5, -0.2, -0.1}, -0.2, 5), 10U);
  EXPECT_EQ(episodes_to(std::vector<double>{-0.5}, -0.2, 5), std::nullopt);
}

TEST(Study, TheMarkdownAndTheJsonDrawTheSameTypedResult) {
  ReproduceOptions o;
  o.runs = 2;
  o.train_episodes = 20;
  o.study_episodes = 3;
  const auto study = jobs_study();
  const auto result = run_study(study, o);
  ASSERT_EQ(result.learners.size(), entrants().size());
  ASSERT_EQ(result.points.size(), study.points.size());
  const auto j = to_json(result);
  const auto md = markdown(result);
  for (const auto& l : result.learners) {
    EXPECT_EQ(j["summary"][l.name]["eum"].get<double>(), l.eum);
    EXPECT_EQ(j["learning"][l.name]["final_block"]["mean"].get<double>(), l.final_block.mean);
    EXPECT_NE(md.find("| " + l.name + " | " + fmt_ci(l.total_regret, 4)), std::string::npos) << l.name;
  }
  EXPECT_EQ(j["sweep"].size(), result.points.size() * result.learners.size());
  EXPECT_EQ(j["best_reference"], result.best_reference);
  // The whole reproduction of a domain without experiments of its own: the study alone.
  const auto out = reproduce({"jobs", {}, false, true, {}}, o);
  EXPECT_EQ(out.report["domain"], "jobs");
  EXPECT_EQ(out.report["study"], j);
  EXPECT_THROW(reproduce({"jobs", {}, true, true, {}}, o), std::invalid_argument);
  EXPECT_THROW(reproduce({"nowhere", {}, false, true, {}}, o), std::invalid_argument);
}

}  // namespace
