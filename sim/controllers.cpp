#include "sim/controllers.hpp"

#include "sim/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace sanrl::sim {
namespace {

// An angle brought into (−π, π].
double wrap(double a) {
  constexpr double pi = std::numbers::pi, two_pi = 2 * std::numbers::pi;
  if (std::abs(a) > 4 * pi) a = std::remainder(a, two_pi);  // the rare far-off angle
  while (a > pi) a -= two_pi;                                 // the common case: a turn or two away
  while (a <= -pi) a += two_pi;
  return a;
}

// Turns toward `heading` as far as one tick allows.
double turn_toward(double heading, const Pose& pose, const ControllerParams& c) {
  const double error = wrap(heading - pose.heading);
  return std::clamp(error / c.tick, -c.max_turn_rate, c.max_turn_rate);
}

}  // namespace

VelocityCommand go_to_target(const Percept& p, const ControllerParams& c) {
  const double dx = p.target.x - p.pose.position.x, dy = p.target.y - p.pose.position.y;
  return {c.speed, turn_toward(std::atan2(dy, dx), p.pose, c)};
}

VelocityCommand hide(const Percept& p, const ControllerParams& c) {
  if (p.enemies.empty()) return {};
  // The enemies as one: the direction opposite their summed repulsion Σ (p − e)/d², at the
  // distance of the nearest. With one enemy that is simply the enemy.
  double rx = 0, ry = 0;
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& e : p.enemies) {
    const double dx = p.pose.position.x - e.x, dy = p.pose.position.y - e.y;
    const double d2 = dx * dx + dy * dy;
    nearest = std::min(nearest, std::sqrt(d2));
    if (d2 > 0) {
      rx += dx / d2;
      ry += dy / d2;
    }
  }
  // Standing on an enemy (or between two that cancel): treat it as straight ahead.
  const double toward_enemy = rx == 0 && ry == 0 ? p.pose.heading : std::atan2(-ry, -rx);
  // The tangent from the robot to the fire circle makes asin(r/d) with the line to the
  // enemy (90° on or inside the circle); β more turns it outward.
  const double tangent = std::asin(std::min(1.0, c.fire_range / std::max(nearest, 1e-12)));
  const double offset = tangent + c.hide_beta;
  const double left = toward_enemy + offset, right = toward_enemy - offset;
  // The side nearer the current heading; a tie (heading straight at the enemy) goes left.
  const bool go_left = std::abs(wrap(left - p.pose.heading)) <= std::abs(wrap(right - p.pose.heading));
  return {c.speed, turn_toward(go_left ? left : right, p.pose, c)};
}

double wrap_angle(double radians) { return wrap(radians); }

Pose integrate(const Pose& p, const VelocityCommand& c, double dt) {
  const double turn = c.angular * dt;
  Pose next = p;
  if (std::abs(turn) < 1e-12) {
    next.position.x += c.linear * dt * std::cos(p.heading);
    next.position.y += c.linear * dt * std::sin(p.heading);
  } else {
    const double radius = c.linear / c.angular;
    next.position.x += radius * (std::sin(p.heading + turn) - std::sin(p.heading));
    next.position.y -= radius * (std::cos(p.heading + turn) - std::cos(p.heading));
  }
  next.heading = wrap(p.heading + turn);
  return next;
}

}  // namespace sanrl::sim
