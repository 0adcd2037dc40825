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
inline constexpr double k_behind = 1e-15;          // |sin| of a turn of π, to rounding

// turn_toward (controllers.cpp) on unit vectors: the turn from `heading` onto the unit vector
// `u`, or the largest step toward it. A direction straight behind turns left, as wrap_angle
// maps −π to π; "straight" to rounding, since π itself is not a double (a heading of 180°
// has a sine of 1.2e-16).
inline Rotation turn_toward_unit(const Vec2& heading, const Vec2& u, const TurnLimit& limit) {
  const Rotation onto{dot(heading, u), cross(heading, u)};
  if (onto.cos >= limit.max_step.cos) return onto;  // within one tick's reach
  const bool left = onto.sin >= 0 || (onto.cos < 0 && onto.sin > -k_behind);
  return {limit.max_step.cos, left ? limit.max_step.sin : -limit.max_step.sin};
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
// summed repulsion Σ (p − e)/d², the nearest one's squared distance and its fire range r, and
// β; a unit vector.
inline Vec2 hide_direction(const Vec2& heading, const Vec2& repulsion, double nearest2, double fire_range,
                           const Rotation& beta) {
  // Toward the enemies: against their repulsion; standing on one (or between two that
  // cancel), straight ahead.
  const double r2 = dot(repulsion, repulsion);
  const double inverse = r2 == 0 ? 0 : 1 / std::sqrt(r2);
  const Vec2 toward = r2 == 0 ? heading : Vec2{-repulsion.x * inverse, -repulsion.y * inverse};
  // The tangent to the fire circle makes asin(r/d) with that line (90° on or inside the
  // circle): its sine r/d, its cosine √(d² − r²)/d. β more turns it outward.
  const double nearest2_ = std::max(nearest2, 1e-24), fire2 = fire_range * fire_range;
  const double inverse_d = 1 / std::sqrt(nearest2_);
  const Rotation tangent = fire2 >= nearest2_ ? Rotation{0, 1}
                                              : Rotation{std::sqrt(nearest2_ - fire2) * inverse_d, fire_range * inverse_d};
  const Rotation offset = compose(tangent, beta);
  // The side nearer the heading: left when the enemies are to its right, or dead ahead (the tie).
  const bool go_left = cross(heading, toward) <= 0;
  return rotate(toward, go_left ? offset : Rotation{offset.cos, -offset.sin});
}

// One tick of the unicycle turning by `turn` (|θ| ≤ k_max_vector_turn) while driving
// `distance` along its arc. In the frame of the heading h the arc ends at
//   distance · (sin θ / θ,  (1 − cos θ) / θ),
// and both ratios are series in q = sin²(θ/2) = (1 − cos θ)/2, with no θ, square root or
// division: sin θ / θ = f(q), (1 − cos θ)/θ = sin θ · g(q). Eight terms each; the next,
// below 1e-18 for q ≤ sin²(0.1), is past a double's precision.
// Templates so that sim/policy_lanes.cpp evaluates the same expressions on pairs of lanes.
template <class T>
inline T arc_f(T q) {  // sin θ / θ
  const T q2 = q * q, q4 = q2 * q2;
  return (1 - 2.0 / 3 * q) + q2 * (-4.0 / 45 - 8.0 / 189 * q) +
         q4 * ((-368.0 / 14175 - 8416.0 / 467775 * q) + q2 * (-8562368.0 / 638512875 - 20097152.0 / 1915538625 * q));
}
template <class T>
inline T arc_g(T q) {  // (1 − cos θ) / (θ sin θ)
  const T q2 = q * q, q4 = q2 * q2;
  return (0.5 + 1.0 / 6 * q) + q2 * (11.0 / 90 + 191.0 / 1890 * q) +
         q4 * ((2497.0 / 28350 + 14797.0 / 187110 * q) + q2 * (92427157.0 / 1277025750 + 36740617.0 / 547296750 * q));
}

inline void arc_step(Vec2& position, Vec2& heading, const Rotation& turn, double distance) {
  const double q = 0.5 * (1 - turn.cos);
  const double along = distance * arc_f(q), across = distance * turn.sin * arc_g(q);
  position.x += along * heading.x - across * heading.y;
  position.y += along * heading.y + across * heading.x;
  heading = rotate(heading, turn);
  // Rounding would let |heading| drift from 1 over a long episode: one Newton step back.
  const double fix = 0.5 * (3 - dot(heading, heading));
  heading.x *= fix;
  heading.y *= fix;
}

// The exact unicycle on angles: the command held for dt, a straight line or an arc. What
// external commands (sanrl-simbot) and large turn limits use, and the reference of arc_step.
Pose integrate(const Pose& p, const VelocityCommand& c, double dt);

}  // namespace sanrl::sim
