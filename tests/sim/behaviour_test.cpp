// The behaviours: the controllers as pure functions, and GoToTarget and Hide run in the world.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/controllers.hpp"
#include "tests/sim/sim_helpers.hpp"

namespace {

using namespace sanrl::sim;
using namespace sanrl::sim::test;

constexpr double k_deg = std::numbers::pi / 180;

Percept at(Vec2 position, double heading_deg, Vec2 target, std::vector<Vec2> enemies = {}) {
  return {{position, heading_deg * k_deg}, target, std::move(enemies)};
}

// Turns the whole heading error in one tick (no turn-rate limit): the command shows the
// heading the controller wants.
ControllerParams unlimited_turn() {
  ControllerParams c;
  c.max_turn_rate = 1e9;
  c.hide_beta = 24 * k_deg;
  return c;
}
double wanted_heading(const Percept& p, const VelocityCommand& v, const ControllerParams& c) {
  return wrap_angle(p.pose.heading + v.angular * c.tick);
}

TEST(GoToTarget, TurnsTheHeadingErrorInOneTickWhenTheTurnRateAllows) {
  ControllerParams c;  // π rad/s, 0.05 s: up to 9° a tick
  const auto p = at({0, 0}, 0, {10, std::tan(5 * k_deg) * 10});  // 5° to the left
  const auto v = go_to_target(p, c);
  EXPECT_NEAR(v.angular, 5 * k_deg / c.tick, 1e-9);
  EXPECT_EQ(v.linear, c.speed);
}

TEST(GoToTarget, TurnsAtMostTheMaximumRate) {
  ControllerParams c;
  EXPECT_NEAR(go_to_target(at({0, 0}, 0, {0, 10}), c).angular, c.max_turn_rate, 1e-12);     // 90° left
  EXPECT_NEAR(go_to_target(at({0, 0}, 0, {0, -10}), c).angular, -c.max_turn_rate, 1e-12);  // 90° right
  // Across ±180°: from 170° to −170° is the short way round, 20° further left.
  const auto across = at({0, 0}, 170, {-10, -std::tan(10 * k_deg) * 10});
  EXPECT_NEAR(go_to_target(across, unlimited_turn()).angular * 0.05, 20 * k_deg, 1e-9);
}

TEST(GoToTarget, ReachesTheTargetOnAnEmptyMapFromAnyHeading) {
  for (double heading : {0.0, 90.0, 135.0, 180.0, -100.0}) {
    Map m = open_map();
    m.target = {10, 5};
    m.heading = heading;
    NavigationWorld w(m);
    w.reset(0);
    w.start(k_go_to_target);
    run_until_halted(w);
    EXPECT_EQ(w.outcome(), Outcome::reached) << "heading " << heading;
    EXPECT_LE(distance(w.pose().position, m.target), m.target_radius);
    // At most a half turn (1 s) more than the straight distance.
    EXPECT_LT(w.time(), (std::hypot(10, 5) - 0.5) / 2.5 + 1.0 + 0.1) << "heading " << heading;
  }
}

TEST(Hide, StandsStillWithNoEnemyInThePercept) {
  const auto v = hide(at({0, 0}, 0, {20, 0}), ControllerParams{});
  EXPECT_EQ(v.linear, 0.0);
  EXPECT_EQ(v.angular, 0.0);
}

TEST(Hide, HeadsAlongTheTangentToTheFireCircleTurnedBetaOutward) {
  // Enemy 6.5 m east, fire circle 6 m: the tangent is asin(6 / 6.5) = 67.4° off the line
  // to the enemy, 91.4° with β = 24°; heading 10° is nearer the left one.
  const auto c = unlimited_turn();
  const auto p = at({0, 0}, 10, {20, 0}, {{6.5, 0}});
  const auto v = hide(p, c);
  EXPECT_NEAR(wanted_heading(p, v, c), std::asin(6 / 6.5) + c.hide_beta, 1e-9);
  EXPECT_EQ(v.linear, c.speed);
}

TEST(Hide, InsideTheFireCircleTurnsSquareToTheEnemyPlusBeta) {
  const auto c = unlimited_turn();
  const auto p = at({0, 0}, -10, {20, 0}, {{3, 0}});  // heading right of the enemy
  EXPECT_NEAR(wanted_heading(p, hide(p, c), c), -(std::numbers::pi / 2 + c.hide_beta), 1e-9);
}

TEST(Hide, TakesTheTangentOnTheSideNearerTheCurrentHeading) {
  const auto c = unlimited_turn();
  const double offset = std::asin(6 / 6.5) + c.hide_beta;
  // The enemy to the north-east (45°): heading 60° goes round its left, 30° its right.
  const Vec2 enemy{6.5 * std::cos(45 * k_deg), 6.5 * std::sin(45 * k_deg)};
  const auto left = at({0, 0}, 60, {20, 0}, {enemy});
  const auto right = at({0, 0}, 30, {20, 0}, {enemy});
  EXPECT_NEAR(wanted_heading(left, hide(left, c), c), 45 * k_deg + offset, 1e-9);
  EXPECT_NEAR(wanted_heading(right, hide(right, c), c), 45 * k_deg - offset, 1e-9);
  // Straight at the enemy (as on the paper's map): a tie, which goes left.
  const auto ahead = at({0, 0}, 0, {20, 0}, {{6.5, 0}});
  EXPECT_NEAR(wanted_heading(ahead, hide(ahead, c), c), offset, 1e-9);
}

TEST(Hide, TreatsSeveralEnemiesAsTheirSummedRepulsion) {
  // Enemies at (3, 4) and (3, −4), both 5 m away: their repulsions sum to due west, so
  // the one enemy is due east, 5 m off, inside the 6 m circle: ±(90° + β).
  const auto c = unlimited_turn();
  const auto p = at({0, 0}, 10, {20, 0}, {{3, 4}, {3, -4}});
  EXPECT_NEAR(wanted_heading(p, hide(p, c), c), std::numbers::pi / 2 + c.hide_beta, 1e-9);
  // A nearer enemy weighs more (1/d): (2, 1) at 2.24 m and (6, −8) at 10 m make one enemy
  // 14.6° left of east, at the nearest's distance (inside its circle); heading 0° is nearer
  // its right tangent.
  const auto q = at({0, 0}, 0, {20, 0}, {{2, 1}, {6, -8}});
  const double rx = -2 / 5.0 - 6 / 100.0, ry = -1 / 5.0 + 8 / 100.0;  // Σ (p − e) / d²
  const double toward = std::atan2(-ry, -rx);
  EXPECT_NEAR(toward, 14.6 * k_deg, 0.1 * k_deg);
  EXPECT_NEAR(wanted_heading(q, hide(q, c), c), toward - (std::numbers::pi / 2 + c.hide_beta), 1e-9);
}

TEST(Hide, TurnsAwayAndLeavesTheSensorRangeThenHalts) {
  // The enemy 5 m straight ahead, inside its 6 m fire range and the 6.5 m sensor range.
  Map m = with_enemy(open_map(), {5, 0});
  m.enemies[0].hit_k = 0;
  NavigationWorld w(m);
  w.reset(0);
  ASSERT_TRUE(w.condition(k_enemy));
  w.start(k_hide);
  const std::size_t ticks = run_until_halted(w, 200);
  ASSERT_TRUE(w.halted()) << "still hiding after 10 s";
  EXPECT_LT(ticks, 100U);  // within 5 s
  EXPECT_FALSE(w.condition(k_enemy));
  EXPECT_GT(distance(w.pose().position, m.enemies[0].position), m.robot.sensor_range);
  // Turned away: the heading now points more than 90° from the enemy.
  const double to_enemy = std::atan2(0 - w.pose().position.y, 5 - w.pose().position.x);
  EXPECT_GT(std::abs(wrap_angle(w.pose().heading - to_enemy)), std::numbers::pi / 2);
}

TEST(Hide, InTheWorldGoesRoundTheSideOfTheCurrentHeading) {
  for (double heading : {20.0, -20.0}) {
    Map m = with_enemy(open_map(), {5, 0});
    m.heading = heading;
    m.enemies[0].hit_k = 0;
    NavigationWorld w(m);
    w.reset(0);
    w.start(k_hide);
    run_until_halted(w, 200);
    ASSERT_TRUE(w.halted());
    if (heading > 0) EXPECT_GT(w.pose().position.y, 1.0);
    else EXPECT_LT(w.pose().position.y, -1.0);
  }
}

TEST(Hide, OnThePaperMapKeepsOutsideTheFireRangeOnceClear) {
  // B's path: after the turn at the sensor edge it chatters along 6.5 m, never in range.
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  h.world.force_hit_outcomes(std::vector<bool>{});  // all shots miss: one path
  struct Track : sanrl::agent::EpisodeObserver {
    double closest_after_turn = 1e9;
    void on_tick(const sanrl::agent::World& w) override {
      const auto& nw = static_cast<const NavigationWorld&>(w);
      if (nw.time() > 3.0)
        closest_after_turn = std::min(closest_after_turn, distance(nw.pose().position, nw.map().enemies[0].position));
    }
  } track;
  h.run(0, &track);
  EXPECT_EQ(h.world.outcome(), Outcome::reached);
  EXPECT_EQ(h.world.shots().size(), 1U);  // the one shot of the turn at the edge
  EXPECT_GT(track.closest_after_turn, 6.0);
}

}  // namespace
