#pragma once
// The checks a robot world's document needs beside JsonChecker's: numbers in a range, ROS names
// and message types, a topic setting. Errors name the field, as everywhere.
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "agent/json_checker.hpp"
#include "robot_bridge/robot_link.hpp"

namespace sanrl::robot_bridge {

class SettingsChecker : public agent::JsonChecker {
  using json = nlohmann::json;

 public:
  bool number_in(const json& j, const std::string& path, double lo, double hi, double& out) {
    if (!number(j, path, out)) return false;
    if (out < lo || out > hi) return fail(path, "must be between " + fmt(lo) + " and " + fmt(hi));
    return true;
  }
  bool integer_in(const json& j, const std::string& path, int lo, int hi, int& out) {
    if (!j.is_number_integer()) return fail(path, "expected an integer, got " + describe(j));
    const auto v = j.get<std::int64_t>();
    if (j.is_number_unsigned() ? j.get<std::uint64_t>() > static_cast<std::uint64_t>(hi) : v < lo || v > hi)
      return fail(path, "must be an integer between " + std::to_string(lo) + " and " + std::to_string(hi));
    out = static_cast<int>(v);
    return true;
  }
  // A ROS name: "/odom", "/robot1/cmd_vel" (letters, digits, _ and /).
  bool ros_name(const json& j, const std::string& path, std::string& out) {
    if (!string(j, path)) return false;
    out = j.get<std::string>();
    const bool ok = !out.empty() && out.size() <= 256 && std::all_of(out.begin(), out.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '/' || ch == '~';
    });
    return ok || fail(path, "expected a ROS name such as \"/odom\" (letters, digits, _ and /)");
  }
  // "pkg/Type" or "pkg/msg/Type".
  bool ros_type(const json& j, const std::string& path, std::string& out) {
    if (!string(j, path)) return false;
    out = j.get<std::string>();
    const auto slash = out.find('/');
    const bool ok = slash != std::string::npos && slash > 0 && out.back() != '/' && out.size() <= 256 &&
                    std::all_of(out.begin(), out.end(), [](char ch) {
                      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '/';
                    });
    return ok || fail(path, "expected a message type such as \"nav_msgs/Odometry\" or \"nav_msgs/msg/Odometry\"");
  }
  bool topic(const json& j, const std::string& path, TopicSetting& t) {
    if (!object(j, path, {"topic", "type"}, {})) return false;
    if (j.contains("topic") && !ros_name(j["topic"], child(path, "topic"), t.topic)) return false;
    if (j.contains("type") && !ros_type(j["type"], child(path, "type"), t.type)) return false;
    return true;
  }
  // What every robot world reads alike: the reset service (reset_service, "" for none; reset_seed;
  // reset_timeout) and the link's options (throttle_rate, queue_length, reconnect_min/max).
  bool reset_and_link(const json& doc, const std::string& path, std::string& reset_service, bool& reset_seed,
                      double& reset_timeout, LinkSettings& link) {
    const auto at = [&](std::string_view key) { return child(path, key); };
    if (doc.contains("reset_service")) {
      if (!string(doc["reset_service"], at("reset_service"))) return false;
      if (doc["reset_service"] == "") reset_service.clear();
      else if (!ros_name(doc["reset_service"], at("reset_service"), reset_service)) return false;
    }
    if (doc.contains("reset_seed")) {
      if (!doc["reset_seed"].is_boolean()) return fail(at("reset_seed"), "expected true or false");
      reset_seed = doc["reset_seed"].get<bool>();
    }
    if (doc.contains("reset_timeout") && !number_in(doc["reset_timeout"], at("reset_timeout"), 0.1, 600, reset_timeout))
      return false;
    if (doc.contains("throttle_rate") &&
        !integer_in(doc["throttle_rate"], at("throttle_rate"), 0, 60'000, link.throttle_rate))
      return false;
    if (doc.contains("queue_length") && !integer_in(doc["queue_length"], at("queue_length"), 0, 1000, link.queue_length))
      return false;
    if (doc.contains("reconnect_min") &&
        !number_in(doc["reconnect_min"], at("reconnect_min"), 0.05, 60, link.reconnect_min))
      return false;
    if (doc.contains("reconnect_max") &&
        !number_in(doc["reconnect_max"], at("reconnect_max"), 0.05, 600, link.reconnect_max))
      return false;
    if (link.reconnect_max < link.reconnect_min) return fail(at("reconnect_max"), "must be >= reconnect_min");
    return true;
  }
  static std::string fmt(double v) {
    std::string s = std::to_string(v);
    s.erase(s.find_last_not_of('0') + 1);
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
  }
};

}  // namespace sanrl::robot_bridge
