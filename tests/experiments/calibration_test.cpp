// The calibration of the paper's map (docs/navigation-world.md): A = always-go and B = hide-when-enemy
// (Figure 5) must be close, B ahead at priorities 1.0 : 1.0 by less than 0.02, and A ahead
// at reach_target 1.1 : stay_safe 1.0.
//
// Three views of the same claim:
// - exactly: expected_outcome runs every hit/miss sequence once, weighted by its
//   probability, so E[R(B)] − E[R(A)] has no sampling noise (milliseconds);
// - sampled, as the learners meet it: 20,000 seeded episodes per policy, whose paired
//   estimate must agree with the exact value (a few seconds in Debug);
// - sampled at the design's 100,000 episodes per policy with 95 % paired CIs, the criteria
//   themselves. That takes about 5 s optimized but about 18 s in a Debug build, so it runs
//   in optimized builds only: ctest --preset release -R Calibration. At 20,000 the paired
//   CI (±0.0035) is too wide to clear the 1.1 : 1.0 bound (the difference is −0.004), so a
//   smaller sampled test of the criteria would pass or fail by luck.
#include <cmath>

#include <gtest/gtest.h>

#include "experiments/evaluate.hpp"

namespace {

using namespace sanrl::experiments;
using sanrl::sim::builtin_map;

const std::vector<double> k_equal = {1.0, 1.0};
const std::vector<double> k_target_first = {1.1, 1.0};  // reach_target, stay_safe
constexpr std::uint64_t k_seed = 2002;

double exact_difference(const Map& map, const std::vector<double>& priorities) {
  return expected_outcome(map, FixedPolicyKind::hide_when_enemy, priorities).reward -
         expected_outcome(map, FixedPolicyKind::always_go, priorities).reward;
}

TEST(Calibration, ExactlyHidingWinsByLessThanTwoHundredthsAtEqualPriorities) {
  const Map paper = *builtin_map("paper");
  const double d = exact_difference(paper, k_equal);
  RecordProperty("difference", std::to_string(d));
  EXPECT_GT(d, 0.0);
  EXPECT_LT(d, 0.02);
  // B never dies; A dies when hit twice.
  EXPECT_EQ(expected_outcome(paper, FixedPolicyKind::hide_when_enemy, k_equal).death_rate, 0.0);
  EXPECT_GT(expected_outcome(paper, FixedPolicyKind::always_go, k_equal).death_rate, 0.05);
}

TEST(Calibration, ExactlyRunningStraightWinsWhenTheTargetWeighsOneTenthMore) {
  const double d = exact_difference(*builtin_map("paper"), k_target_first);
  RecordProperty("difference", std::to_string(d));
  EXPECT_LT(d, 0.0);
}

// The sampled estimate and the exact value agree: within 3.29 standard errors (99.9 %),
// for each policy and for the paired difference, at both priority settings.
TEST(Calibration, TheSampledPairedEstimateAgreesWithTheExactValue) {
  const Map paper = *builtin_map("paper");
  constexpr std::size_t n = 20'000;
  const double root_n = std::sqrt(static_cast<double>(n));
  const auto sampled = compare_policies(paper, {k_equal, k_target_first}, n, k_seed);
  for (const auto& c : sampled) {
    const auto a = expected_outcome(paper, FixedPolicyKind::always_go, c.a.priorities);
    const auto b = expected_outcome(paper, FixedPolicyKind::hide_when_enemy, c.b.priorities);
    EXPECT_NEAR(c.a.reward.mean, a.reward, 3.29 * c.a.reward.sd / root_n);
    EXPECT_NEAR(c.b.reward.mean, b.reward, 3.29 * c.b.reward.sd / root_n);
    EXPECT_NEAR(c.difference.mean, b.reward - a.reward, 3.29 * c.difference.sd / root_n)
        << "priorities " << c.a.priorities[0] << " : " << c.a.priorities[1];
    EXPECT_NEAR(c.a.death_rate, a.death_rate, 3.29 * std::sqrt(a.death_rate * (1 - a.death_rate)) / root_n);
    // The exact sd of one episode's reward is what the sample shows.
    EXPECT_NEAR(c.a.reward.sd, a.reward_sd, 0.01);
  }
}

TEST(Calibration, TheCriteriaHoldWithPairedConfidenceOver100000EpisodesPerPolicy) {
#ifndef NDEBUG
  GTEST_SKIP() << "100,000 episodes per policy take ~18 s unoptimized: ctest --preset release -R Calibration";
#else
  const auto c = compare_policies(*builtin_map("paper"), {k_equal, k_target_first}, 100'000, k_seed);
  // 1.0 : 1.0: R(B) − R(A) > 0 and < 0.02, with 95 % confidence.
  EXPECT_GT(c[0].difference.low, 0.0) << "R(B) - R(A) = " << c[0].difference.mean;
  EXPECT_LT(c[0].difference.high, 0.02) << "R(B) - R(A) = " << c[0].difference.mean;
  // 1.1 : 1.0: R(A) − R(B) > 0, with 95 % confidence.
  EXPECT_LT(c[1].difference.high, 0.0) << "R(B) - R(A) = " << c[1].difference.mean;
#endif
}

}  // namespace
