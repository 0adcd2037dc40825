// values: linear (docs/algorithm.md §6.6): the features, the normalised update, and a learner
// whose values follow the truths on the continuous navigation network.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>
#include <stdexcept>

#include "agent/episode.hpp"
#include "agent/learner.hpp"
#include "agent/linear_values.hpp"
#include "agent/network.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"

namespace {

using sanrl::agent::LinearValues;

std::shared_ptr<const sanrl::agent::SpreadingNetwork> network(const char* name) {
  return std::make_shared<const sanrl::agent::SpreadingNetwork>(
      sanrl::agent::parse_network(sanrl::sim::builtin_network_json(name)).value());
}

TEST(LinearValues, FeaturesAreABiasTheTruthsAndTheirPairwiseProducts) {
  const auto net = network("navigation-continuous");
  const auto& conditions = net->network().conditions;
  const auto names = LinearValues::feature_names(net->network());
  const std::size_t n = conditions.size();
  ASSERT_EQ(names.size(), LinearValues::feature_count(n));
  EXPECT_EQ(names.size(), 1 + n + n * (n - 1) / 2);
  EXPECT_EQ(names[0], "@bias");
  EXPECT_EQ(names[1], conditions[0]);
  EXPECT_EQ(names[1 + n], conditions[0] + "*" + conditions[1]);
  EXPECT_EQ(LinearValues::feature_count(0), 1U);
  EXPECT_EQ(LinearValues::feature_count(1), 2U);

  LinearValues v(2, 3);
  Eigen::VectorXd phi;
  const std::vector<double> truths{0.5, 0.25, 1.0};
  v.features_of(truths, phi);
  ASSERT_EQ(phi.size(), 7);
  const double expected[] = {1, 0.5, 0.25, 1.0, 0.125, 0.5, 0.25};  // bias, τ, τ0τ1, τ0τ2, τ1τ2
  for (int k = 0; k < 7; ++k) EXPECT_DOUBLE_EQ(phi[k], expected[k]) << k;
}

// The update moves the value at φ the fraction a of the way to the target, whatever φ is, as
// a table entry moves; the other module's weights stay.
TEST(LinearValues, TheNormalisedStepMovesTheValueAsATableEntryMoves) {
  LinearValues v(2, 3);
  Eigen::VectorXd phi;
  v.features_of(std::vector<double>{0.9, 0.3, 0.0}, phi);
  double table = 0;
  for (const double target : {-1.0, 0.5, 2.0, -0.25}) {
    const double before = v.value(phi, 1);
    v.update(1, phi, target, 0.1);
    table += 0.1 * (target - table);
    EXPECT_NEAR(v.value(phi, 1), before + 0.1 * (target - before), 1e-12);
    EXPECT_NEAR(v.value(phi, 1), table, 1e-12);
  }
  EXPECT_EQ(v.weights().row(0).norm(), 0.0);
  v.update(0, phi, 3.0, 1.0);
  EXPECT_NEAR(v.value(phi, 0), 3.0, 1e-12) << "a step of 1 takes the target whole";
}

// Trained on the continuous network in the paper's map, the linear values of Hide and
// GoToTarget depend on the truths (the enemy's nearness), not on the discretised state alone;
// a copy decides as the learner does; the learners without a linear form refuse it.
TEST(LinearValues, ALinearLearnerValuesTheTruthsOnTheContinuousNetwork) {
  const auto net = network("navigation-continuous");
  auto params = sanrl::agent::default_params(sanrl::agent::LearnerKind::san_rl);
  params.values = sanrl::agent::ValueKind::linear;
  auto learner = sanrl::agent::make_learner(sanrl::agent::LearnerKind::san_rl, net, params, 11);
  ASSERT_TRUE(learner->linear());
  sanrl::sim::NavigationWorld world(*sanrl::sim::builtin_map("paper"));
  const auto binding = sanrl::agent::WorldBinding::bind(net->network(), world).value();
  ASSERT_TRUE(binding.continuous());
  for (std::uint64_t e = 0; e < 40; ++e)
    (void)sanrl::agent::run_episode(*learner, world, binding, 100 + e, sanrl::agent::EpisodeMode::train);
  EXPECT_GT(learner->linear_values()[0].weights().norm(), 0) << "the weights moved";
  EXPECT_EQ(learner->q_table().states(), 0U) << "the table stays empty";
  EXPECT_GT(learner->visits().states(), 0U) << "the visits are still counted";

  const auto& conditions = net->network().conditions;
  std::set<double> values;
  for (const double t : {0.55, 0.7, 0.85, 1.0}) {  // one discretised state, four truths
    std::vector<double> truths(conditions.size(), 0.0);
    for (std::size_t c = 0; c < conditions.size(); ++c)
      if (conditions[c] == "EnemyNear" || conditions[c] == "Enemy") truths[c] = t;
    values.insert(learner->values_at(truths)[0]);
  }
  EXPECT_EQ(values.size(), 4U) << "one value per truth, where a table has one per state";

  const auto copy = sanrl::agent::clone_values(*learner);
  EXPECT_TRUE(copy->linear_values()[0] == learner->linear_values()[0]);
  const auto& san = dynamic_cast<const sanrl::agent::SanRlLearner&>(*learner);
  const auto& copied = dynamic_cast<const sanrl::agent::SanRlLearner&>(*copy);
  std::vector<double> truths(conditions.size(), 0.6);
  EXPECT_EQ(san.greedy_choice_at(truths), copied.greedy_choice_at(truths));

  for (const auto kind : {sanrl::agent::LearnerKind::q_learning, sanrl::agent::LearnerKind::san_rl_consistent}) {
    auto p = sanrl::agent::default_params(kind);
    p.values = sanrl::agent::ValueKind::linear;
    EXPECT_THROW((void)sanrl::agent::make_learner(kind, net, p, 1), std::invalid_argument);
  }
}

// Over one boolean condition the features are a bias and the bit: enough to give each of the
// two states its own value, so the weights learn what a table would.
TEST(LinearValues, OverOneBitTheyLearnWhatTheTableLearns) {
  LinearValues v(1, 1);
  Eigen::VectorXd off, on;
  v.features_of(std::vector<double>{0.0}, off);
  v.features_of(std::vector<double>{1.0}, on);
  // Alternating updates at the two states with their own targets converge to each target.
  for (int i = 0; i < 400; ++i) {
    v.update(0, off, -1.0, 0.1);
    v.update(0, on, 2.0, 0.1);
  }
  EXPECT_NEAR(v.value(off, 0), -1.0, 1e-4);
  EXPECT_NEAR(v.value(on, 0), 2.0, 1e-4);
}

}  // namespace
