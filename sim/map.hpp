#pragma once
// The navigation world's maps (docs/navigation-world.md): every number of the world is a field of the map
// JSON, so users can write their own; `paper`, `fig6`, `ambush` and `lookout` are built in.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "agent/result.hpp"

namespace sanrl::sim {

struct Vec2 {
  double x = 0, y = 0;
};

struct Enemy {
  Vec2 position;
  double fire_range = 6.0;       // m: shoots while the robot is within it
  double fire_interval = 2.0;    // s between shots (the first the moment the robot enters range)
  double hit_k = 1.0;            // m: hit probability min(p_max, k / d) (calibrated: sim/builtin.cpp)
  double hit_p_max = 0.2;
};

struct RobotParams {
  double speed = 2.5;            // m/s at speed factor 1
  double max_turn_rate = 180.0;  // deg/s
  double sensor_range = 6.5;     // m: enemies seen within it (condition Enemy)
  double hit_damage = 0.6;       // health lost per hit; health below 0 is death
  double hit_slowdown = 0.8;     // speed factor multiplied per hit
  // deg: Hide's tangent to the fire circle turned outward by β. Hide orbits an enemy at
  // fire_range / cos β, so it leaves the sensor range only if that exceeds sensor_range
  // (β > 22.6° with the defaults; calibrated: sim/builtin.cpp).
  double hide_beta = 24.0;
};

struct Map {
  std::string name;
  Vec2 start;
  double heading = 0;            // deg, 0 = east, counter-clockwise
  Vec2 target;
  double target_radius = 0.5;    // m: AtTarget
  std::vector<Enemy> enemies;
  RobotParams robot;
  double tick = 0.05;            // s of simulated time per control tick
  double time_limit = 60.0;      // s: a timeout counts as not reaching the target
  double idle_time = 1.0;        // s a non-executable behaviour idles before it halts
};

// Validated: errors name the field (`enemies[1].fire_range: must be > 0`).
agent::Result<Map> parse_map(std::string_view json_text);
agent::Result<Map> map_from_json(const nlohmann::json& document);
nlohmann::json to_json(const Map& map);

// Built-in maps by name: "paper" (the calibrated map of §4.1), "fig6" (the transfer map, several
// enemies), "ambush" (a harsher enemy) and "lookout" (where the distance to the enemy matters).
std::optional<Map> builtin_map(std::string_view name);
std::vector<std::string> builtin_map_names();

// What a program's --map names: a map file, or the name of a built-in map. The one function
// here that reads a file; UsageError (common/usage_error.hpp) names --map or the file.
Map load_map(const std::string& path);

// The paper's network (goals reach_target on AtTarget and stay_safe on !Enemy), as JSON text.
std::string_view builtin_network_json(std::string_view name);  // empty if unknown
std::vector<std::string> builtin_network_names();

}  // namespace sanrl::sim
