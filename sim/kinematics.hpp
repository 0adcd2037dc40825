#pragma once
// The unicycle on unit vectors, for the simulator's inner loop: the heading is kept as
// (cos h, sin h), a turn as (cos θ, sin θ), so a tick needs products and square roots and no
// trigonometry (which was a third of a tick). The angle forms (`integrate`, the controllers
// of sim/controllers.hpp) stay the definition; tests/sim/kinematics_test.cpp holds these to them.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/controllers.hpp"
#include "sim/map.hpp"

namespace sanrl::sim {

// A turn by θ as (cos θ, sin θ).
struct Rotation {
  double cos = 1, sin = 0;
};

inline Rotation rotation(double radians) { return {std::cos(radians), std::sin(radians)}; }

inline Vec2 rotate(const Vec2& v, const Rotation& r) { return {v.x * r.cos - v.y * r.sin, v.x * r.sin + v.y * r.cos}; }
inline double dot(const Vec2& a, const Vec2& b) { return a.x * b.x + a.y * b.y; }
// > 0 when b is counter-clockwise (left) of a.
inline double cross(const Vec2& a, const Vec2& b) { return a.x * b.y - a.y * b.x; }

// The largest turn one tick allows, |θ| ≤ max_turn_rate · tick, precomputed per map. The
// unit-vector step below is exact only for turns up to k_max_vector_turn.
struct TurnLimit {
  Rotation max_step;
  static TurnLimit of(double max_turn_rate, double tick) {
    return {rotation(std::min(max_turn_rate * tick, std::numbers::pi))};
  }
};
inline constexpr double k_max_vector_turn = 0.2;  // rad per tick (229 °/s at the default tick)

// turn_toward (controllers.cpp) on unit vectors: the turn from `heading` onto the unit vector
// `u`, or the largest step toward it. A direction straight behind turns left, as wrap_angle
// maps −π to π.
inline Rotation turn_toward_unit(const Vec2& heading, const Vec2& u, const TurnLimit& limit) {
  const Rotation onto{dot(heading, u), cross(heading, u)};
  if (onto.cos >= limit.max_step.cos) return onto;  // within one tick's reach
  return {limit.max_step.cos, onto.sin >= 0 ? limit.max_step.sin : -limit.max_step.sin};
}

// The same toward a direction of any length (0 reads as east, as atan2(0, 0) = 0).
inline Rotation turn_toward(const Vec2& heading, const Vec2& direction, const TurnLimit& limit) {
  const double length2 = dot(direction, direction);
  if (length2 == 0) return turn_toward_unit(heading, Vec2{1, 0}, limit);
  const double inverse = 1 / std::sqrt(length2);
  return turn_toward_unit(heading, {direction.x * inverse, direction.y * inverse}, limit);
}

// Two turns one after the other.
inline Rotation compose(const Rotation& a, const Rotation& b) {
  return {a.cos * b.cos - a.sin * b.sin, a.sin * b.cos + a.cos * b.sin};
}

// hide (controllers.cpp) on unit vectors: the direction Hide steers, from the seen enemies'
// summed repulsion Σ (p − e)/d², the nearest one's distance and its fire range, and β; a
// unit vector.
inline Vec2 hide_direction(const Vec2& heading, const Vec2& repulsion, double nearest, double fire_range,
                           const Rotation& beta) {
  // Toward the enemies: against their repulsion; standing on one (or between two that
  // cancel), straight ahead.
  const double r2 = dot(repulsion, repulsion);
  const double inverse = r2 == 0 ? 0 : 1 / std::sqrt(r2);
  const Vec2 toward = r2 == 0 ? heading : Vec2{-repulsion.x * inverse, -repulsion.y * inverse};
  // The tangent to the fire circle makes asin(x) with that line, x = fire_range / d (90° on
  // or inside the circle); β more turns it outward.
  const double x = std::min(1.0, fire_range / std::max(nearest, 1e-12));
  const Rotation offset = compose({std::sqrt(1 - x * x), x}, beta);
  // The side nearer the heading: left when the enemies are to its right, or dead ahead (the tie).
  const bool go_left = cross(heading, toward) <= 0;
  return rotate(toward, go_left ? offset : Rotation{offset.cos, -offset.sin});
}

// One tick of the unicycle turning by `turn` (|θ| ≤ k_max_vector_turn) while driving
// `distance` along its arc. The arc's chord points along the heading turned θ/2 and is
// distance · sin(θ/2) / (θ/2) long; that ratio is a series in s = sin(θ/2), since
// (θ/2) / s = asin(s) / s = 1 + s²/6 + 3s⁴/40 + 5s⁶/112 + 35s⁸/1152 + 63s¹⁰/2816 + …,
// whose next term, 231s¹²/13312, is below 2e-14 for |θ| ≤ k_max_vector_turn.
inline void arc_step(Vec2& position, Vec2& heading, const Rotation& turn, double distance) {
  const double half_cos = std::sqrt(0.5 * (1 + turn.cos));  // cos(θ/2) > 0 for |θ| < π
  const double half_sin = turn.sin / (2 * half_cos);
  const double s2 = half_sin * half_sin;
  const double asin_ratio =
      1 + s2 * (1.0 / 6 + s2 * (3.0 / 40 + s2 * (5.0 / 112 + s2 * (35.0 / 1152 + s2 * (63.0 / 2816)))));
  const double chord = distance / asin_ratio;
  const Vec2 mid = rotate(heading, {half_cos, half_sin});
  position.x += chord * mid.x;
  position.y += chord * mid.y;
  heading = rotate(heading, turn);
  // Rounding would let |heading| drift from 1 over a long episode: one Newton step back.
  const double norm2 = dot(heading, heading);
  const double fix = 0.5 * (3 - norm2);
  heading.x *= fix;
  heading.y *= fix;
}

// The exact unicycle on angles: the command held for dt, a straight line or an arc. What
// external commands (sanrl-simbot) and large turn limits use, and the reference of arc_step.
Pose integrate(const Pose& p, const VelocityCommand& c, double dt);

}  // namespace sanrl::sim
