#pragma once
// The behaviours as controllers: a percept in, a velocity command out, so the simulator
// and a real robot (through the bridge) run the same code.
#include <vector>

#include "sim/map.hpp"

namespace sanrl::sim {

struct Pose {
  Vec2 position;
  double heading = 0;  // rad, counter-clockwise from +x
};

struct Percept {
  Pose pose;
  Vec2 target;
  std::vector<Vec2> enemies;  // enemies within sensor range
};

struct VelocityCommand {
  double linear = 0;   // m/s
  double angular = 0;  // rad/s
};

struct ControllerParams {
  double speed = 2.5;          // m/s (the robot's current top speed)
  double max_turn_rate = 3.14159265358979323846;  // rad/s
  double hide_beta = 0.41887902047863906;         // rad (24°, the map default)
  double tick = 0.05;          // s: turn no further than the heading error in one tick
  double fire_range = 6.0;     // m: the enemy circle Hide steers tangent to (the nearest enemy's)
};

// Turn toward the target, drive forward.
VelocityCommand go_to_target(const Percept& p, const ControllerParams& c);
// Turn toward the tangent of the enemy circle nearer the current heading, turned β outward
// (away from the summed repulsion with several enemies), drive forward.
// No enemy in the percept: stand still.
VelocityCommand hide(const Percept& p, const ControllerParams& c);

// An angle in radians brought into (−π, π].
double wrap_angle(double radians);

}  // namespace sanrl::sim
