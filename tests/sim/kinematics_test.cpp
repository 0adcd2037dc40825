// The world's fast step (sim/kinematics.hpp) against the definitions it replaces in the inner
// loop: arc_step against the exact arc of `integrate`, the unit-vector controllers against
// go_to_target and hide, and a whole NavigationWorld trajectory against the angle forms
// stepped by hand. And the random sources: the lazily seeded Mersenne Twister the world draws
// its hits from, and agent::FastRng.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "agent/random.hpp"
#include "sim/controllers.hpp"
#include "sim/kinematics.hpp"
#include "sim_helpers.hpp"

namespace {

using namespace sanrl::sim;
using sanrl::agent::FastRng;
using sanrl::agent::Rng;

constexpr double k_pi = std::numbers::pi;
constexpr double k_tick = 0.05;

Vec2 unit(double angle) { return {std::cos(angle), std::sin(angle)}; }

// The exact arc in long double, in a form without cancellation: in the heading's frame it
// ends at d · (sin θ / θ, 2 sin²(θ/2) / θ). integrate's own form (radius v/ω times a
// difference of sines) loses digits for tiny turns, so it is the reference only to ~1e-10 there.
Pose exact_arc(const Pose& p, const VelocityCommand& c, double dt) {
  using R = long double;
  const R turn = R{c.angular} * dt, h = p.heading, d = R{c.linear} * dt;
  const R along = turn == 0 ? d : d * std::sin(turn) / turn;
  const R across = turn == 0 ? 0 : d * 2 * std::sin(turn / 2) * std::sin(turn / 2) / turn;
  Pose next = p;
  next.position.x = static_cast<double>(p.position.x + along * std::cos(h) - across * std::sin(h));
  next.position.y = static_cast<double>(p.position.y + along * std::sin(h) + across * std::cos(h));
  next.heading = wrap_angle(static_cast<double>(h + turn));
  return next;
}

double angle_of(const Rotation& r) { return std::atan2(r.sin, r.cos); }

TEST(ArcStep, MatchesTheExactArcForEveryTurnWithinTheLimit) {
  Rng rng(15);
  std::vector<double> turns = {0.0, 1e-13, -1e-13, 1e-7, -1e-7, k_max_vector_turn, -k_max_vector_turn};
  for (int i = 0; i < 2000; ++i) turns.push_back((2 * rng.uniform() - 1) * k_max_vector_turn);
  for (double turn : turns) {
    const double heading = (2 * rng.uniform() - 1) * k_pi, speed = 0.1 + 3 * rng.uniform();
    const Pose start{{10 * rng.uniform(), -10 * rng.uniform()}, heading};
    const Pose exact = exact_arc(start, {speed, turn / k_tick}, k_tick);
    // And integrate itself agrees where its own rounding allows.
    const Pose coarse = integrate(start, {speed, turn / k_tick}, k_tick);
    EXPECT_NEAR(coarse.position.x, exact.position.x, 1e-13 + 1e-15 * speed / std::max(std::abs(turn), 1e-300));
    Vec2 position = start.position, h = unit(heading);
    arc_step(position, h, rotation(turn), speed * k_tick);
    EXPECT_NEAR(position.x, exact.position.x, 1e-13) << "turn " << turn;
    EXPECT_NEAR(position.y, exact.position.y, 1e-13) << "turn " << turn;
    EXPECT_NEAR(std::remainder(std::atan2(h.y, h.x) - exact.heading, 2 * k_pi), 0.0, 1e-13) << "turn " << turn;
    EXPECT_NEAR(std::hypot(h.x, h.y), 1.0, 1e-15);
  }
}

TEST(ArcStep, KeepsTheHeadingAUnitVectorOverAMillionTicks) {
  Vec2 position{0, 0}, h = unit(0.3);
  const Rotation turn = rotation(0.1234);
  for (int i = 0; i < 1'000'000; ++i) arc_step(position, h, turn, 0.125);
  EXPECT_NEAR(std::hypot(h.x, h.y), 1.0, 1e-15);
  // A circle of radius 0.125 / 0.1234 through the origin: the robot stays on it.
  const double radius = 0.125 / 0.1234;
  const Vec2 centre = {-radius * std::sin(0.3), radius * std::cos(0.3)};
  EXPECT_NEAR(test::distance(position, centre), radius, 1e-9);
}

ControllerParams params() {
  ControllerParams c;
  c.tick = k_tick;
  return c;
}

TEST(VectorControllers, GoToTargetTurnsAsTheAngleForm) {
  Rng rng(6);
  const auto c = params();
  const TurnLimit limit = TurnLimit::of(c.max_turn_rate, c.tick);
  for (int i = 0; i < 5000; ++i) {
    const Percept p{{{20 * rng.uniform() - 10, 20 * rng.uniform() - 10}, (2 * rng.uniform() - 1) * k_pi},
                    {20 * rng.uniform() - 10, 20 * rng.uniform() - 10},
                    {}};
    const double expected = go_to_target(p, c).angular * c.tick;
    const Rotation turn = turn_toward(unit(p.pose.heading), {p.target.x - p.pose.position.x, p.target.y - p.pose.position.y}, limit);
    EXPECT_NEAR(angle_of(turn), expected, 1e-12);
  }
}

TEST(VectorControllers, HideTurnsAsTheAngleFormWithOneEnemyOrSeveral) {
  Rng rng(7);
  const auto c = params();
  const TurnLimit limit = TurnLimit::of(c.max_turn_rate, c.tick);
  const Rotation beta = rotation(c.hide_beta);
  for (int i = 0; i < 5000; ++i) {
    Percept p{{{0, 0}, (2 * rng.uniform() - 1) * k_pi}, {20, 0}, {}};
    const auto enemies = 1 + rng.below(3);
    for (std::uint64_t e = 0; e < enemies; ++e) p.enemies.push_back({16 * rng.uniform() - 8, 16 * rng.uniform() - 8});
    Vec2 repulsion;
    double nearest2 = 1e300;
    for (const auto& e : p.enemies) {
      const double dx = p.pose.position.x - e.x, dy = p.pose.position.y - e.y, d2 = dx * dx + dy * dy;
      repulsion.x += dx / d2;
      repulsion.y += dy / d2;
      nearest2 = std::min(nearest2, d2);
    }
    const Vec2 h = unit(p.pose.heading);
    const Vec2 toward = {-repulsion.x, -repulsion.y};
    // Near a tie of the two sides the angle form's rounding may pick either: not compared.
    if (std::abs(cross(h, toward)) < 1e-9 * std::hypot(toward.x, toward.y)) continue;
    const double expected = hide(p, c).angular * c.tick;
    const Rotation turn = turn_toward_unit(h, hide_direction(h, repulsion, nearest2, c.fire_range, beta), limit);
    EXPECT_NEAR(angle_of(turn), expected, 1e-9);
  }
}

TEST(VectorControllers, HeadingStraightAtTheEnemyHidePassesItOnTheLeft) {
  const auto c = params();
  const Rotation beta = rotation(c.hide_beta);
  // Robot at the origin facing east, enemy 6.5 m ahead: the tie of the paper's map.
  const Vec2 u = hide_direction({1, 0}, {-1 / 6.5, 0}, 6.5 * 6.5, c.fire_range, beta);
  EXPECT_GT(u.y, 0);
  EXPECT_GT(hide({{{0, 0}, 0}, {20, 0}, {{6.5, 0}}}, c).angular, 0);
}

// The world's trajectory against the angle forms stepped by hand: the exact arc of each
// controller's command.
void expect_same_trajectory(const Map& map, std::size_t behaviour, std::size_t ticks) {
  NavigationWorld world(map);
  world.reset(1);
  world.start(behaviour);
  Pose exact = world.pose();
  ControllerParams c;
  c.max_turn_rate = map.robot.max_turn_rate * k_pi / 180;
  c.hide_beta = map.robot.hide_beta * k_pi / 180;
  c.tick = map.tick;
  for (std::size_t t = 0; t < ticks && !world.episode_over() && !world.halted(); ++t) {
    Percept p = world.percept();
    p.pose = exact;
    c.fire_range = map.enemies.empty() ? 6.0 : map.enemies.front().fire_range;
    exact = exact_arc(exact, behaviour == k_go_to_target ? go_to_target(p, c) : hide(p, c), map.tick);
    world.tick();
    ASSERT_NEAR(world.pose().position.x, exact.position.x, 1e-9) << "tick " << t;
    ASSERT_NEAR(world.pose().position.y, exact.position.y, 1e-9) << "tick " << t;
    ASSERT_NEAR(std::remainder(world.pose().heading - exact.heading, 2 * k_pi), 0.0, 1e-9) << "tick " << t;
  }
}

TEST(WorldStep, GoToTargetFollowsTheExactArcsFromAnyStartHeading) {
  for (double heading : {0.0, 37.0, 90.0, 179.0, 180.0, -135.0}) {
    Map m = test::open_map();
    m.heading = heading;
    expect_same_trajectory(m, k_go_to_target, 400);
  }
}

TEST(WorldStep, HideFollowsTheExactArcsAroundAnEnemy) {
  for (double y : {0.0, 0.7, -2.0}) {
    Map m = test::with_enemy(test::open_map(), {5, y});
    m.enemies.front().hit_p_max = 0;  // no hits: nothing but the steering
    m.enemies.front().hit_k = 0;
    m.start = {0.5, 0};
    expect_same_trajectory(m, k_hide, 400);
  }
}

// A range holds a robot at a distance d iff d <= range, with d = √(dx² + dy²) as the world
// computes it: also a robot exactly on the circle, where range² rounded may miss it.
TEST(WorldStep, ARangeHoldsExactlyTheDistancesNotAboveIt) {
  Rng rng(7);
  int on_the_circle = 0;
  for (int i = 0; i < 3000; ++i) {
    Map m = test::open_map();
    const double range = 1 + 9 * rng.uniform(), angle = 2 * k_pi * rng.uniform();
    m.robot.sensor_range = range;
    Vec2 at{m.start.x + range * std::cos(angle), m.start.y + range * std::sin(angle)};
    if (i % 2 == 1) at.x = std::nextafter(at.x, i % 4 == 1 ? 1e9 : -1e9);  // an ulp off the circle
    m = test::with_enemy(std::move(m), at);
    const double dx = at.x - m.start.x, dy = at.y - m.start.y, d = std::sqrt(dx * dx + dy * dy);
    on_the_circle += d == range ? 1 : 0;
    NavigationWorld world(m);
    ASSERT_EQ(world.condition(k_enemy), d <= range) << "range " << range << " distance " << d;
  }
  EXPECT_GT(on_the_circle, 100);  // the case that matters was drawn
}

TEST(WorldStep, ThePoseShowsTheHeadingInMinusPiToPi) {
  Map m = test::open_map();
  m.heading = 170;
  m.target = {-20, -0.01};  // behind, a little to the right: GoToTarget turns through 180°
  NavigationWorld world(m);
  world.start(k_go_to_target);
  for (int t = 0; t < 40; ++t) {
    world.tick();
    EXPECT_GT(world.pose().heading, -k_pi);
    EXPECT_LE(world.pose().heading, k_pi);
  }
}

TEST(Random, TheLazyMersenneTwisterIsStdMt19937_64BitForBit) {
  for (std::uint64_t seed : std::vector<std::uint64_t>{0, 1, 5489, 2002, ~std::uint64_t{0}, sanrl::agent::mix_seed(7, 3)}) {
    std::mt19937_64 standard(seed);
    sanrl::agent::Mt19937_64 lazy(seed);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(lazy(), standard()) << "seed " << seed << " draw " << i;  // 3 blocks
    // Reseeded mid-block, as the world is every episode.
    standard.seed(seed + 1);
    lazy.seed(seed + 1);
    for (int i = 0; i < 400; ++i) ASSERT_EQ(lazy(), standard()) << "reseeded " << seed + 1 << " draw " << i;
  }
}

TEST(Random, IsXoshiro256StarStarOnTheReferenceVectors) {
  // The authors' reference output from the state {1, 2, 3, 4}.
  FastRng rng = FastRng::with_state(1, 2, 3, 4);
  const std::vector<std::uint64_t> expected = {11520, 0, 1509978240, 1215971899390074240};
  for (auto e : expected) EXPECT_EQ(rng.next(), e);
}

TEST(Random, IsSeededFromSplitMix64) {
  // SplitMix64's first output from 0.
  EXPECT_EQ(sanrl::agent::mix_seed(0, 0), 0xE220A8397B1DCDAFULL);
  FastRng seeded(2002);
  FastRng by_hand = FastRng::with_state(sanrl::agent::mix_seed(2002, 0), sanrl::agent::mix_seed(2002, 1),
                                sanrl::agent::mix_seed(2002, 2), sanrl::agent::mix_seed(2002, 3));
  const std::vector<std::uint64_t> expected = {7814802333969651690ULL, 4209315131281834360ULL, 12172821642687440220ULL};
  for (auto e : expected) {
    EXPECT_EQ(seeded.next(), e);
    EXPECT_EQ(by_hand.next(), e);
  }
}

TEST(Random, UniformIsInTheUnitIntervalWithTheRightMean) {
  FastRng rng(3);
  double sum = 0;
  constexpr int n = 100'000;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / n, 0.5, 4 * std::sqrt(1.0 / 12 / n));
}

}  // namespace
