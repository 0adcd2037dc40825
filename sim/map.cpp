#include "sim/map.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>

#include <nlohmann/json.hpp>

#include "agent/json_document.hpp"
#include "agent/network.hpp"
#include "common/read_file.hpp"
#include "common/usage_error.hpp"
#include "sim/document_checker.hpp"
#include "sim/navigation_world.hpp"

namespace sanrl::sim {
namespace {

using agent::Error;
using nlohmann::json;

std::string child(const std::string& path, std::string_view key) { return agent::JsonChecker::child(path, key); }

// The shared checker, plus what only maps have: points.
class Checker : public DocumentChecker {
 public:
  bool point(const json& j, const std::string& path, Vec2& out) {
    return object(j, path, {"x", "y"}, {"x", "y"}) && number(j, path, "x", out.x, Range::any) &&
           number(j, path, "y", out.y, Range::any);
  }
};

bool read_enemy(Checker& check, const json& j, const std::string& path, Enemy& e) {
  return check.object(j, path, {"position", "fire_range", "fire_interval", "hit_k", "hit_p_max"}, {"position"}) &&
         check.point(j["position"], child(path, "position"), e.position) &&
         check.number(j, path, "fire_range", e.fire_range, Range::positive) &&
         check.number(j, path, "fire_interval", e.fire_interval, Range::positive) &&
         check.number(j, path, "hit_k", e.hit_k, Range::non_negative) &&
         check.number(j, path, "hit_p_max", e.hit_p_max, Range::probability);
}

bool read_robot(Checker& check, const json& j, RobotParams& r) {
  const std::string path = "robot";
  return check.object(j, path,
                      {"speed", "max_turn_rate", "sensor_range", "hit_damage", "hit_slowdown", "hide_beta"}, {}) &&
         check.number(j, path, "speed", r.speed, Range::positive) &&
         check.number(j, path, "max_turn_rate", r.max_turn_rate, Range::positive) &&
         check.number(j, path, "sensor_range", r.sensor_range, Range::non_negative) &&
         check.number(j, path, "hit_damage", r.hit_damage, Range::non_negative) &&
         check.number(j, path, "hit_slowdown", r.hit_slowdown, Range::slowdown) &&
         check.number(j, path, "hide_beta", r.hide_beta, Range::beta);
}

json point_json(const Vec2& p) { return {{"x", p.x}, {"y", p.y}}; }

}  // namespace

agent::Result<Map> parse_map(std::string_view json_text) {
  auto document = agent::parse_json_document(json_text);
  if (!document) return document.error();
  return map_from_json(document.value());
}

agent::Result<Map> map_from_json(const json& doc) {
  Checker check;
  Map map;
  auto failed = [&]() -> agent::Result<Map> { return *check.error; };

  if (!check.object(doc, "",
                    {"name", "start", "heading", "target", "target_radius", "enemies", "robot", "tick", "time_limit",
                     "idle_time"},
                    {"name", "start", "target"}))
    return failed();

  const auto& name = doc["name"];
  if (!name.is_string()) return Error{"name", "expected a string, got " + agent::JsonChecker::describe(name)};
  if (!agent::is_valid_name(name.get_ref<const std::string&>()))
    return Error{"name", "invalid map name " + name.dump() + " (use letters, digits, '_', '-' or '.', not only dots)"};
  map.name = name.get<std::string>();

  if (!check.point(doc["start"], "start", map.start) || !check.number(doc, "", "heading", map.heading, Range::any) ||
      !check.point(doc["target"], "target", map.target) ||
      !check.number(doc, "", "target_radius", map.target_radius, Range::positive))
    return failed();

  if (doc.contains("enemies")) {
    const auto& enemies = doc["enemies"];
    if (!enemies.is_array()) return Error{"enemies", "expected an array, got " + agent::JsonChecker::describe(enemies)};
    for (std::size_t i = 0; i < enemies.size(); ++i) {
      Enemy e;
      if (!read_enemy(check, enemies[i], "enemies[" + std::to_string(i) + "]", e)) return failed();
      map.enemies.push_back(e);
    }
  }
  if (doc.contains("robot") && !read_robot(check, doc["robot"], map.robot)) return failed();
  if (!check.number(doc, "", "tick", map.tick, Range::positive) ||
      !check.number(doc, "", "time_limit", map.time_limit, Range::positive) ||
      !check.number(doc, "", "idle_time", map.idle_time, Range::non_negative))
    return failed();

  // What only the fields together can say.
  if (map.tick > map.time_limit) return Error{"tick", "must not exceed time_limit"};
  // Checked before min_time is measured: a tiny tick would make that (and every episode) run
  // for minutes. The symbolic worlds have the same bound.
  if (map.time_limit / map.tick > 1e7)
    return Error{"tick", "more than 10,000,000 ticks in time_limit: raise tick or lower time_limit"};
  if (std::hypot(map.target.x - map.start.x, map.target.y - map.start.y) <= map.target_radius)
    return Error{"start", "already within target_radius of the target"};
  if (!straight_line_time(map))
    return Error{"time_limit", "GoToTarget does not reach the target within time_limit even without enemies"};
  return map;
}

json to_json(const Map& map) {
  json enemies = json::array();
  for (const auto& e : map.enemies)
    enemies.push_back({{"position", point_json(e.position)},
                       {"fire_range", e.fire_range},
                       {"fire_interval", e.fire_interval},
                       {"hit_k", e.hit_k},
                       {"hit_p_max", e.hit_p_max}});
  const auto& r = map.robot;
  return {{"name", map.name},
          {"start", point_json(map.start)},
          {"heading", map.heading},
          {"target", point_json(map.target)},
          {"target_radius", map.target_radius},
          {"enemies", enemies},
          {"robot",
           {{"speed", r.speed},
            {"max_turn_rate", r.max_turn_rate},
            {"sensor_range", r.sensor_range},
            {"hit_damage", r.hit_damage},
            {"hit_slowdown", r.hit_slowdown},
            {"hide_beta", r.hide_beta}}},
          {"tick", map.tick},
          {"time_limit", map.time_limit},
          {"idle_time", map.idle_time}};
}

Map load_map(const std::string& path) {
  auto builtin = builtin_map(path);
  if (builtin && !std::filesystem::exists(path)) return *builtin;
  if (!std::filesystem::exists(path) && path.find('/') == std::string::npos &&
      path.find(".json") == std::string::npos) {
    std::string names;
    for (const auto& n : builtin_map_names()) names += (names.empty() ? "" : ", ") + n;
    throw UsageError("--map: no built-in map \"" + path + "\" (built in: " + names + ") and no such file");
  }
  auto map = parse_map(read_option_file("--map", path));
  if (!map) throw UsageError(path + ": " + map.error().what());
  return std::move(map).value();
}

}  // namespace sanrl::sim
