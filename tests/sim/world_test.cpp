// The navigation world's mechanics: time, shots and hits, death, slow-down, min_time,
// reward components and determinism (docs/navigation-world.md).
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/navigation_world.hpp"
#include "tests/sim/sim_helpers.hpp"

namespace {

using namespace sanrl::sim;
using namespace sanrl::sim::test;

constexpr double k_eps = 1e-9;

// The robot standing still at (0, 0), an enemy 3 m east; the target far enough that it
// never matters. An enemy that shoots every second for 1000 s and never hurts.
Map standing_target(double hit_k, double p_max) {
  Map m = with_enemy(open_map(), {3, 0});
  m.target = {50, 0};
  m.time_limit = 1000;
  m.enemies[0].fire_interval = 1;
  m.enemies[0].hit_k = hit_k;
  m.enemies[0].hit_p_max = p_max;
  m.robot.hit_damage = 0;
  m.robot.hit_slowdown = 1;
  return m;
}

// GoToTarget along y = 0 from x = 0: x(t) = 2.5 t until the first hit.
TEST(MinTime, IsGoToTargetOnTheMapWithoutEnemies) {
  // 0.125 m per tick; AtTarget from x = 20 − 0.5 = 19.5 m: 156 ticks of 0.05 s = 7.8 s,
  // the paper's 8 s less the 0.2 s the target radius saves.
  const NavigationWorld paper(*builtin_map("paper"));
  EXPECT_NEAR(paper.min_time(), 7.8, k_eps);
  // The enemies are removed for it: the same with none.
  Map empty = *builtin_map("paper");
  empty.enemies.clear();
  EXPECT_NEAR(NavigationWorld(empty).min_time(), paper.min_time(), k_eps);
}

TEST(MinTime, IncludesTheTurnWhenTheRobotStartsFacingAway) {
  // Facing west: a half turn at 180 °/s takes 1 s on a half circle of radius 2.5/π m,
  // which leaves the robot 2·2.5/π = 1.59 m off the line at x ≈ 0, heading east; then
  // √(19.5² + 1.59²) m at 2.5 m/s.
  Map m = open_map();
  m.heading = 180;
  const double off = 2 * 2.5 / std::numbers::pi;
  const double expected = 1.0 + std::hypot(19.5, off) / 2.5;
  EXPECT_NEAR(NavigationWorld(m).min_time(), expected, 0.1);
}

TEST(MinTime, AMapWhoseTargetCannotBeReachedInTimeIsRejected) {
  Map m = open_map();
  m.time_limit = 5;  // 7.8 s are needed
  EXPECT_FALSE(straight_line_time(m).has_value());
  EXPECT_THROW(NavigationWorld{m}, std::invalid_argument);
}

TEST(Time, AdvancesOneTickAtATimeInSimulatedTime) {
  NavigationWorld w(open_map());
  w.reset(1);
  w.start(k_go_to_target);
  for (int i = 0; i < 10; ++i) w.tick();
  EXPECT_EQ(w.ticks(), 10U);
  EXPECT_NEAR(w.time(), 0.5, k_eps);
  EXPECT_NEAR(w.pose().position.x, 1.25, k_eps);
}

// Shots: while within fire range, the first on entering, then every fire_interval.
TEST(Shots, ComeOnlyWithinFireRangeAndEveryFireInterval) {
  // Enemy at (10.05, 0), 6 m range: in range for 4.05 <= x <= 16.05, i.e. 1.62 s <= t <=
  // 6.42 s; the first tick inside is t = 1.65 (x = 4.125). Hits cost nothing here.
  Map m = with_enemy(open_map(), {10.05, 0});
  m.robot.hit_damage = 0;
  m.robot.hit_slowdown = 1;
  NavigationWorld w(m);
  w.reset(7);
  w.start(k_go_to_target);
  std::size_t seen = 0;
  while (!w.episode_over()) {
    w.tick();
    const double d = distance(w.pose().position, m.enemies[0].position);
    EXPECT_EQ(w.in_fire_range(0), d <= 6.0) << "t = " << w.time();
    if (w.shots().size() > seen) {
      EXPECT_LE(d, 6.0) << "a shot from outside the fire range at t = " << w.time();
      EXPECT_NEAR(w.shots().back().distance, d, k_eps);
      seen = w.shots().size();
    }
  }
  ASSERT_EQ(w.shots().size(), 3U);
  EXPECT_NEAR(w.shots()[0].time, 1.65, k_eps);
  EXPECT_NEAR(w.shots()[1].time, 3.65, k_eps);
  EXPECT_NEAR(w.shots()[2].time, 5.65, k_eps);  // the next would be 7.65, out of range
}

TEST(Shots, TheReloadRunsOnWhileTheRobotIsOutOfRange) {
  // Start 2.9 m from an enemy with a 3.5 m range (first shot on the first tick), Hide out
  // of the 3.6 m sensor range, then GoToTarget back past it: the re-entry comes before the
  // reload has run, so the second shot waits for it.
  Map m = with_enemy(open_map(), {2.9, 0.3});
  m.target = {12, 0};
  m.enemies[0].fire_range = 3.5;
  m.enemies[0].hit_k = 0;  // never hits: the path stays the same
  m.robot.sensor_range = 3.6;
  NavigationWorld w(m);
  w.reset(1);
  w.start(k_hide);
  run_until_halted(w);
  ASSERT_TRUE(w.halted());
  ASSERT_EQ(w.shots().size(), 1U);
  EXPECT_NEAR(w.shots()[0].time, 0.05, k_eps);
  ASSERT_FALSE(w.in_fire_range(0));
  w.start(k_go_to_target);
  double reentry = -1;
  while (!w.episode_over() && w.time() < 3) {
    w.tick();
    if (reentry < 0 && w.in_fire_range(0)) reentry = w.time();
  }
  ASSERT_GT(reentry, 0) << "the robot must come back into range for this test";
  ASSERT_LT(reentry, 2.05) << "and before the reload has run";
  ASSERT_GE(w.shots().size(), 2U);
  EXPECT_NEAR(w.shots()[1].time, 2.05, k_eps);  // the first tick with the reload done
}

// The hit probability min(p_max, k / d), measured over many seeded shots.
void expect_hit_rate(double hit_k, double p_max, double expected) {
  const Map m = standing_target(hit_k, p_max);
  NavigationWorld w(m);
  std::size_t shots = 0, hits = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    w.reset(seed);
    w.stop();
    while (!w.episode_over()) w.tick();
    for (const auto& s : w.shots()) {
      EXPECT_NEAR(s.p_hit, expected, 1e-12);
      ++shots;
      if (s.hit) ++hits;
    }
  }
  ASSERT_GE(shots, 19'000U);  // a shot a second for 1000 s, 20 episodes
  const double rate = static_cast<double>(hits) / static_cast<double>(shots);
  const double se = std::sqrt(expected * (1 - expected) / static_cast<double>(shots));
  EXPECT_NEAR(rate, expected, 4 * se) << hits << " hits of " << shots << " shots";
}

TEST(Hits, HappenWithProbabilityKOverDistance) { expect_hit_rate(0.9, 1.0, 0.3); }  // 0.9 / 3
TEST(Hits, AreCappedAtPMax) { expect_hit_rate(0.9, 0.2, 0.2); }

TEST(Hits, TheSecondKillsWithTheDefaultDamage) {
  // Every shot hits; the robot stands in range: hits at 0.05 s and 2.05 s.
  Map m = with_enemy(open_map(), {3, 0});
  m.enemies[0].hit_k = 100;
  m.enemies[0].hit_p_max = 1;
  NavigationWorld w(m);
  w.reset(3);
  w.stop();
  w.tick();
  EXPECT_EQ(w.hits(), 1U);
  EXPECT_NEAR(w.health(), 0.4, k_eps);
  EXPECT_FALSE(w.episode_over());
  while (!w.episode_over()) w.tick();
  EXPECT_EQ(w.outcome(), Outcome::dead);
  EXPECT_EQ(w.hits(), 2U);
  EXPECT_NEAR(w.time(), 2.05, k_eps);
  EXPECT_NEAR(w.health(), -0.2, k_eps);
  EXPECT_EQ(w.reward_component(k_health_component), -1.0);
  EXPECT_EQ(w.reward_component(k_time_component), -1.0);
}

TEST(Hits, HealthOfExactlyZeroIsStillAlive) {
  // Death is health < 0: with 0.5 a hit, the robot survives two and dies of the third.
  Map m = with_enemy(open_map(), {3, 0});
  m.enemies[0].hit_k = 100;
  m.enemies[0].hit_p_max = 1;
  m.robot.hit_damage = 0.5;
  NavigationWorld w(m);
  w.reset(3);
  w.stop();
  while (!w.episode_over()) w.tick();
  EXPECT_EQ(w.outcome(), Outcome::dead);
  EXPECT_EQ(w.hits(), 3U);
  EXPECT_NEAR(w.time(), 4.05, k_eps);
}

TEST(Hits, SlowTheRobotDown) {
  // One sure hit on the first tick (the enemy beside the start), then no more for 100 s.
  Map m = with_enemy(open_map(), {0, 1});
  m.enemies[0].hit_k = 100;
  m.enemies[0].hit_p_max = 1;
  m.enemies[0].fire_interval = 100;
  NavigationWorld w(m);
  w.reset(5);
  w.start(k_go_to_target);
  w.tick();
  ASSERT_EQ(w.hits(), 1U);
  EXPECT_NEAR(w.speed_factor(), 0.8, k_eps);
  const double x = w.pose().position.x;
  EXPECT_NEAR(x, 0.125, k_eps);  // the first tick ran at full speed
  w.tick();
  EXPECT_NEAR(w.pose().position.x - x, 0.8 * 0.125, k_eps);
}

TEST(Conditions, AreSensedEveryTick) {
  // Enemy at (10, 0), sensor 6.5 m: Enemy from x = 3.5 (tick 28) on; AtTarget at 19.5.
  NavigationWorld w(with_enemy(open_map(), {10, 0}));
  w.reset(0);
  w.start(k_go_to_target);
  EXPECT_FALSE(w.condition(k_enemy));
  for (int i = 0; i < 27; ++i) w.tick();
  EXPECT_FALSE(w.condition(k_enemy));
  w.tick();
  EXPECT_TRUE(w.condition(k_enemy));
  EXPECT_EQ(w.percept().enemies.size(), 1U);
  EXPECT_FALSE(w.condition(k_at_target));
}

// The sensors continuous conditions read (docs/algorithm.md §6), on the paper's map: the enemy
// 10 m ahead, the target 20 m, a 60 s limit; GoToTarget at 2.5 m/s is 0.125 m a tick.
TEST(Sensors, ReadTheDistancesHealthAndTimeLeft) {
  NavigationWorld w(*builtin_map("paper"));
  EXPECT_EQ(w.sensor_names(),
            (std::vector<std::string>{"enemy_distance", "in_fire_range", "health", "target_distance", "time_left"}));
  w.reset(0);
  EXPECT_NEAR(w.sensor(k_enemy_distance), 10, k_eps);
  EXPECT_EQ(w.sensor(k_in_fire_range), 0);
  EXPECT_EQ(w.sensor(k_health), 1);
  EXPECT_NEAR(w.sensor(k_target_distance), 20, k_eps);
  EXPECT_NEAR(w.sensor(k_time_left), 60, k_eps);
  w.start(k_go_to_target);
  for (int i = 0; i < 40; ++i) w.tick();  // x near 5 along y = 0: inside the 6 m fire range
  const double x = w.pose().position.x;
  EXPECT_GT(x, 4.5);
  EXPECT_NEAR(w.pose().position.y, 0, 1e-9);
  EXPECT_NEAR(w.sensor(k_enemy_distance), 10 - x, 1e-9);
  EXPECT_EQ(w.sensor(k_in_fire_range), 1);
  EXPECT_NEAR(w.sensor(k_target_distance), 20 - x, 1e-9);
  EXPECT_NEAR(w.sensor(k_time_left), 58, 1e-6);
  EXPECT_EQ(w.sensor(k_health), w.health());
  EXPECT_THROW((void)w.sensor(5), std::out_of_range);
  // No enemy on the map: a distance no ramp reaches.
  NavigationWorld empty(open_map());
  empty.reset(0);
  EXPECT_EQ(empty.sensor(k_enemy_distance), k_no_enemy_distance);
  EXPECT_EQ(empty.sensor(k_in_fire_range), 0);
}

TEST(Idle, ABehaviourStartedWhileNotExecutableStandsStillForIdleTimeThenHalts) {
  NavigationWorld w(open_map());  // no enemy: Hide is not executable
  w.reset(0);
  w.start(k_hide);
  EXPECT_FALSE(w.halted());
  for (int i = 0; i < 19; ++i) w.tick();
  EXPECT_FALSE(w.halted());
  w.tick();  // 20 ticks = 1 s
  EXPECT_TRUE(w.halted());
  EXPECT_FALSE(w.behaviour().has_value());
  EXPECT_NEAR(w.pose().position.x, 0.0, k_eps);
  EXPECT_NEAR(w.time(), 1.0, k_eps);
}

TEST(Stop, LeavesTheRobotStandingAndNotHalted) {
  NavigationWorld w(open_map());
  w.reset(0);
  w.stop();
  for (int i = 0; i < 5; ++i) w.tick();
  EXPECT_FALSE(w.halted());
  EXPECT_NEAR(w.pose().position.x, 0.0, k_eps);
}

// Reward components: time max(−1, 1 − t / min_time) if reached else −1; health
// max(−1, −(1 − health)), −1 when dead.
TEST(Reward, AnUnhurtStraightRunScoresZeroOnBoth) {
  Map m = *builtin_map("paper");
  m.enemies[0].hit_k = 0;
  NavigationWorld w(m);
  w.reset(0);
  w.start(k_go_to_target);
  while (!w.episode_over()) w.tick();
  EXPECT_EQ(w.outcome(), Outcome::reached);
  EXPECT_NEAR(w.time(), w.min_time(), k_eps);
  EXPECT_NEAR(w.reward_component(k_time_component), 0.0, k_eps);
  EXPECT_EQ(w.reward_component(k_health_component), 0.0);
}

TEST(Reward, OneHitCostsHealthAndTime) {
  Map m = with_enemy(open_map(), {0, 1});
  m.enemies[0].hit_k = 100;
  m.enemies[0].hit_p_max = 1;
  m.enemies[0].fire_interval = 100;
  NavigationWorld w(m);
  w.reset(0);
  w.start(k_go_to_target);
  while (!w.episode_over()) w.tick();
  ASSERT_EQ(w.outcome(), Outcome::reached);
  EXPECT_NEAR(w.reward_component(k_health_component), -0.6, k_eps);
  // Hit on the first tick, after its 0.125 m at full speed; the remaining 19.375 m at
  // 0.1 m a tick take 194 ticks: 195 ticks = 9.75 s against min_time 7.8 s.
  EXPECT_NEAR(w.time(), 9.75, k_eps);
  EXPECT_NEAR(w.reward_component(k_time_component), 1 - 9.75 / 7.8, k_eps);
}

TEST(Reward, TheTimeComponentBottomsOutAtMinusOne) {
  Map m = with_enemy(open_map(), {0, 1});
  m.enemies[0].hit_k = 100;
  m.enemies[0].hit_p_max = 1;
  m.enemies[0].fire_interval = 1000;
  m.robot.hit_slowdown = 0.1;  // 0.25 m/s: about 78 s for 19.5 m
  m.time_limit = 200;
  NavigationWorld w(m);
  w.reset(0);
  w.start(k_go_to_target);
  while (!w.episode_over()) w.tick();
  ASSERT_EQ(w.outcome(), Outcome::reached);
  EXPECT_GT(w.time(), 2 * w.min_time());
  EXPECT_EQ(w.reward_component(k_time_component), -1.0);
}

TEST(Reward, ATimeoutScoresMinusOneForTime) {
  Map m = open_map();
  m.time_limit = 10;
  NavigationWorld w(m);
  w.reset(0);
  w.stop();
  while (!w.episode_over()) w.tick();
  EXPECT_EQ(w.outcome(), Outcome::timeout);
  EXPECT_NEAR(w.time(), 10.0, k_eps);
  EXPECT_EQ(w.reward_component(k_time_component), -1.0);
  EXPECT_EQ(w.reward_component(k_health_component), 0.0);
}

TEST(Reward, IsCombinedWithThePrioritiesByRunEpisode) {
  Map m = with_enemy(open_map(), {0, 1});
  m.enemies[0].hit_k = 100;
  m.enemies[0].hit_p_max = 1;
  m.enemies[0].fire_interval = 100;
  PolicyHarness h(FixedPolicyKind::always_go, m);
  const auto equal = h.run(1);
  ASSERT_EQ(equal.components.size(), 2U);  // by goal: reach_target, stay_safe
  const double time = 1 - 9.75 / 7.8, health = -0.6;
  EXPECT_NEAR(equal.components[0], time, k_eps);
  EXPECT_NEAR(equal.components[1], health, k_eps);
  EXPECT_NEAR(equal.reward, 0.5 * time + 0.5 * health, k_eps);
  ASSERT_FALSE(h.policy.set_priorities({1.1, 1.0}).has_value());
  EXPECT_NEAR(h.run(1).reward, (1.1 * time + 1.0 * health) / 2.1, k_eps);
}

TEST(Determinism, TheSameSeedGivesTheSameEpisode) {
  PolicyHarness h(FixedPolicyKind::hide_when_enemy, *builtin_map("paper"));
  for (std::uint64_t seed : {1ULL, 2ULL, 99ULL}) {
    const auto a = h.run(seed);
    const auto shots = h.world.shots();
    const auto pose = h.world.pose();
    const auto b = h.run(seed);
    EXPECT_EQ(a.reward, b.reward);
    EXPECT_EQ(a.components, b.components);
    EXPECT_EQ(a.ticks, b.ticks);
    EXPECT_EQ(a.decisions, b.decisions);
    ASSERT_EQ(shots.size(), h.world.shots().size());
    for (std::size_t i = 0; i < shots.size(); ++i) {
      EXPECT_EQ(shots[i].time, h.world.shots()[i].time);
      EXPECT_EQ(shots[i].hit, h.world.shots()[i].hit);
    }
    EXPECT_EQ(pose.position.x, h.world.pose().position.x);
    EXPECT_EQ(pose.position.y, h.world.pose().position.y);
  }
}

TEST(Determinism, DifferentSeedsDrawDifferentHits) {
  // Always-go takes three shots on the paper map; over 50 seeds both outcomes of the first
  // must occur (p = 1/6: all alike has probability below 1e-3).
  PolicyHarness h(FixedPolicyKind::always_go, *builtin_map("paper"));
  std::size_t first_hit = 0;
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    h.run(seed);
    ASSERT_FALSE(h.world.shots().empty());
    if (h.world.shots()[0].hit) ++first_hit;
  }
  EXPECT_GT(first_hit, 0U);
  EXPECT_LT(first_hit, 50U);
}

TEST(ForcedHits, ReplaceTheDrawsAndPersistAcrossResets) {
  NavigationWorld w(*builtin_map("paper"));
  w.force_hit_outcomes(std::vector<bool>{false, true});
  for (std::uint64_t seed : {1ULL, 2ULL}) {
    w.reset(seed);
    w.start(k_go_to_target);
    while (!w.episode_over()) w.tick();
    ASSERT_EQ(w.shots().size(), 3U);
    EXPECT_FALSE(w.shots()[0].hit);
    EXPECT_TRUE(w.shots()[1].hit);
    EXPECT_FALSE(w.shots()[2].hit);  // past the script: a miss
    EXPECT_EQ(w.outcome(), Outcome::reached);
  }
}

}  // namespace
