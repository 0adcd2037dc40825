#include "robot_bridge/robot_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <thread>

#include "agent/json_checker.hpp"
#include "robot_bridge/settings_checker.hpp"

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {

using json = nlohmann::json;
constexpr double k_degree = std::numbers::pi / 180;

double distance(const sim::Vec2& a, const sim::Vec2& b) { return std::hypot(a.x - b.x, a.y - b.y); }
using Checker = SettingsChecker;


}  // namespace

agent::Result<RobotWorldSettings> parse_robot_world(const json& doc, const std::string& path) {
  Checker c;
  RobotWorldSettings s;
  const auto at = [&](std::string_view key) { return agent::JsonChecker::child(path, key); };
  if (!c.object(doc, path,
                {"kind", "url", "map", "topics", "sensors", "control_rate", "throttle_rate", "queue_length",
                 "odom_timeout", "reset_service", "reset_seed", "reset_timeout", "reconnect_min", "reconnect_max"},
                {"kind", "url"}))
    return *c.error;
  if (!doc["kind"].is_string() || doc["kind"] != "robot") return agent::Error{at("kind"), "expected \"robot\""};
  if (!c.string(doc["url"], at("url"))) return *c.error;
  s.link.url = doc["url"].get<std::string>();
  if (auto e = parse_ws_url(s.link.url); !e) return agent::Error{at("url"), e.error().message};
  if (doc.contains("map")) {
    if (!c.string(doc["map"], at("map"))) return *c.error;
    s.map = doc["map"].get<std::string>();
  }
  if (doc.contains("topics")) {
    const auto& t = doc["topics"];
    const auto tp = at("topics");
    if (!c.object(t, tp, {"odom", "enemies", "health", "cmd_vel"}, {})) return *c.error;
    if (t.contains("odom") && !c.topic(t["odom"], c.child(tp, "odom"), s.link.odom)) return *c.error;
    if (t.contains("enemies") && !c.topic(t["enemies"], c.child(tp, "enemies"), s.link.enemies)) return *c.error;
    if (t.contains("health") && !c.topic(t["health"], c.child(tp, "health"), s.link.health)) return *c.error;
    if (t.contains("cmd_vel") && !c.topic(t["cmd_vel"], c.child(tp, "cmd_vel"), s.link.cmd_vel)) return *c.error;
    const TopicSetting* all[] = {&s.link.odom, &s.link.enemies, &s.link.health, &s.link.cmd_vel};
    for (std::size_t i = 0; i < 4; ++i)
      for (std::size_t j = i + 1; j < 4; ++j)
        if (all[i]->topic == all[j]->topic)
          return agent::Error{tp, "two roles share the topic \"" + all[i]->topic + "\""};
  }
  if (doc.contains("sensors")) {
    const auto sp = at("sensors");
    if (!c.array(doc["sensors"], sp)) return *c.error;
    const auto builtin = sim::navigation_sensor_names();
    for (std::size_t i = 0; i < doc["sensors"].size(); ++i) {
      const auto& j = doc["sensors"][i];
      const auto p = c.index(sp, i);
      SensorTopic sensor;
      if (!c.object(j, p, {"name", "topic", "type", "field", "max_age"}, {"name", "topic", "type"}) ||
          !c.string(j["name"], c.child(p, "name")))
        return *c.error;
      sensor.name = j["name"].get<std::string>();
      if (!agent::is_valid_name(sensor.name))
        return agent::Error{c.child(p, "name"), "invalid sensor name \"" + sensor.name + "\""};
      if (std::find(builtin.begin(), builtin.end(), sensor.name) != builtin.end())
        return agent::Error{c.child(p, "name"), "\"" + sensor.name + "\" is a sensor of the navigation task already"};
      for (const auto& other : s.link.sensors)
        if (other.name == sensor.name)
          return agent::Error{c.child(p, "name"), "sensor \"" + sensor.name + "\" is listed twice"};
      if (!c.ros_name(j["topic"], c.child(p, "topic"), sensor.topic.topic) ||
          !c.ros_type(j["type"], c.child(p, "type"), sensor.topic.type))
        return *c.error;
      if (j.contains("field")) {
        if (!c.string(j["field"], c.child(p, "field"))) return *c.error;
        sensor.field = j["field"].get<std::string>();
        if (!valid_field_path(sensor.field))
          return agent::Error{c.child(p, "field"), "expected a field path such as \"data\" or \"pose.pose.position.x\""};
      }
      if (j.contains("max_age") && !c.number_in(j["max_age"], c.child(p, "max_age"), 0.01, 600, sensor.max_age))
        return *c.error;
      if (sensor.topic.topic == s.link.cmd_vel.topic)
        return agent::Error{c.child(p, "topic"), "the command topic \"" + sensor.topic.topic + "\" is not a sensor"};
      // One type per topic, in either spelling ("std_msgs/Float32" is "std_msgs/msg/Float32").
      const auto same_type = [](std::string a, std::string b) {
        for (auto* t : {&a, &b})
          if (const auto m = t->find("/msg/"); m != std::string::npos) t->erase(m, 4);
        return a == b;
      };
      for (const TopicSetting* t : {&s.link.odom, &s.link.enemies, &s.link.health})
        if (t->topic == sensor.topic.topic && !same_type(t->type, sensor.topic.type))
          return agent::Error{c.child(p, "type"), "the topic \"" + t->topic + "\" is " + t->type + " already"};
      for (const auto& other : s.link.sensors)
        if (other.topic.topic == sensor.topic.topic && !same_type(other.topic.type, sensor.topic.type))
          return agent::Error{c.child(p, "type"), "the topic \"" + other.topic.topic + "\" is " + other.topic.type + " already"};
      s.link.sensors.push_back(std::move(sensor));
    }
  }
  if (doc.contains("control_rate") && !c.number_in(doc["control_rate"], at("control_rate"), 1, 200, s.control_rate))
    return *c.error;
  if (doc.contains("odom_timeout") && !c.number_in(doc["odom_timeout"], at("odom_timeout"), 0.01, 60, s.odom_timeout))
    return *c.error;
  if (!c.reset_and_link(doc, path, s.reset_service, s.reset_seed, s.reset_timeout, s.link)) return *c.error;
  return s;
}

json to_json(const RobotWorldSettings& s) {
  const auto topic = [](const TopicSetting& t) { return json{{"topic", t.topic}, {"type", t.type}}; };
  json out = {{"kind", "robot"},
          {"url", s.link.url},
          {"map", s.map},
          {"topics",
           {{"odom", topic(s.link.odom)},
            {"enemies", topic(s.link.enemies)},
            {"health", topic(s.link.health)},
            {"cmd_vel", topic(s.link.cmd_vel)}}},
          {"control_rate", s.control_rate},
          {"throttle_rate", s.link.throttle_rate},
          {"queue_length", s.link.queue_length},
          {"odom_timeout", s.odom_timeout},
          {"reset_service", s.reset_service},
          {"reset_seed", s.reset_seed},
          {"reset_timeout", s.reset_timeout},
          {"reconnect_min", s.link.reconnect_min},
          {"reconnect_max", s.link.reconnect_max}};
  // Only when there are any: a world without them reads as it always has.
  if (!s.link.sensors.empty()) {
    json sensors = json::array();
    for (const auto& x : s.link.sensors)
      sensors.push_back({{"name", x.name}, {"topic", x.topic.topic}, {"type", x.topic.type}, {"field", x.field},
                         {"max_age", x.max_age}});
    out["sensors"] = std::move(sensors);
  }
  return out;
}

RobotWorld::RobotWorld(RobotLink& link, RobotWorldSettings settings, sim::Map task, double min_time,
                       std::function<bool()> cancelled)
    : link_(link),
      settings_(std::move(settings)),
      task_(std::move(task)),
      min_time_(min_time),
      cancelled_(std::move(cancelled)),
      period_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / settings_.control_rate))),
      readings_(settings_.link.sensors.size(), 0.0) {}

RobotWorld::~RobotWorld() { halt_robot(); }

void RobotWorld::halt_robot() { (void)link_.command({}); }

void RobotWorld::reset(std::uint64_t episode_seed) {
  halt_robot();
  outcome_ = sim::Outcome::running;
  time_ = 0;
  behaviour_.reset();
  behaviour_executable_ = true;
  halted_ = false;
  paused_ = false;
  pauses_ = 0;
  health_ = 1;
  // Wait for the robot (a link still connecting, a robot restarting), then reset it and
  // take the first odometry that arrives after the reset.
  for (;;) {
    const auto reset = reset_robot(link_, settings_.reset_service,
                                   settings_.reset_seed ? std::optional(episode_seed) : std::nullopt,
                                   settings_.reset_timeout, cancelled_);
    if (!reset) return;
    const auto before = reset->odom_seq;
    const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(settings_.reset_timeout));
    RobotSnapshot s = link_.snapshot();
    while (s.odom_seq <= before && Clock::now() < deadline && !cancelled_())
      s = link_.wait_for_odom(before, std::min(deadline, Clock::now() + std::chrono::milliseconds(100)));
    if (cancelled_()) return;
    if (s.odom_seq <= before || !s.odom) {
      if (link_.status().state != LinkState::connected) continue;
      throw std::runtime_error("no odometry on " + settings_.link.odom.topic + " within " +
                               Checker::fmt(settings_.reset_timeout) + " s of the episode's start");
    }
    // Every declared sensor's first reading, so that the first decision has it.
    while (!sensors_fresh(s, Clock::now()) && Clock::now() < deadline && !cancelled_()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      s = link_.snapshot();
    }
    if (cancelled_()) return;
    if (!sensors_fresh(s, Clock::now())) {
      if (link_.status().state != LinkState::connected) continue;
      const auto& missing = settings_.link.sensors[stale_sensor(s, Clock::now())];
      throw std::runtime_error("no reading of the sensor " + missing.name + " (" + missing.topic.topic + " " +
                               missing.field + ") within " + Checker::fmt(settings_.reset_timeout) +
                               " s of the episode's start");
    }
    odom_seq_ = s.odom_seq;
    last_tick_ = Clock::now();
    sense(s);
    return;
  }
}

std::vector<std::string> RobotWorld::sensor_names_of(const RobotWorldSettings& settings) {
  auto names = sim::navigation_sensor_names();
  for (const auto& s : settings.link.sensors) names.push_back(s.name);
  return names;
}

std::size_t RobotWorld::stale_sensor(const RobotSnapshot& s, Clock::time_point now) const {
  const auto& sensors = settings_.link.sensors;
  for (std::size_t i = 0; i < sensors.size(); ++i)
    if (i >= s.sensors.size() || !s.sensors[i] ||
        now - s.sensors_received[i] > std::chrono::duration<double>(sensors[i].max_age))
      return i;
  return sensors.size();
}

void RobotWorld::sense(const RobotSnapshot& s) {
  for (std::size_t i = 0; i < readings_.size() && i < s.sensors.size(); ++i)
    if (s.sensors[i]) readings_[i] = *s.sensors[i];
  pose_ = s.odom->pose;
  if (s.health) health_ = *s.health;
  at_target_ = distance(pose_.position, task_.target) <= task_.target_radius;
  enemies_ = s.enemies;
  enemy_visible_ = std::any_of(enemies_.begin(), enemies_.end(), [&](const sim::Vec2& e) {
    return distance(e, pose_.position) <= task_.robot.sensor_range;
  });
}

std::optional<double> RobotWorld::fire_range_of(const sim::Vec2& detection) const {
  // The map knows the enemies' kind; a detection does not: the nearest of the map's.
  std::optional<double> range;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& known : task_.enemies)
    if (const double d = distance(known.position, detection); d < best) {
      best = d;
      range = known.fire_range;
    }
  return range;
}

double RobotWorld::sensor(std::size_t i) const {
  switch (i) {
    case sim::k_enemy_distance: {
      double nearest = sim::k_no_enemy_distance;
      for (const auto& e : enemies_) nearest = std::min(nearest, distance(e, pose_.position));
      return nearest;
    }
    case sim::k_in_fire_range:
      for (const auto& e : enemies_)
        if (const auto range = fire_range_of(e); range && distance(e, pose_.position) <= *range) return 1;
      return 0;
    case sim::k_health: return health_;
    case sim::k_target_distance: return distance(pose_.position, task_.target);
    case sim::k_time_left: return std::max(0.0, task_.time_limit - time_);
    default:
      // A declared sensor follows the navigation task's (read every tick: no names built here).
      if (i - sim::k_navigation_sensors < readings_.size()) return readings_[i - sim::k_navigation_sensors];
      throw std::out_of_range("RobotWorld: no sensor " + std::to_string(i));
  }
}

bool RobotWorld::executable(std::size_t behaviour) const {
  return behaviour == sim::k_go_to_target ? !at_target_ : enemy_visible_;
}

sim::VelocityCommand RobotWorld::command() const {
  if (!behaviour_ || !behaviour_executable_ || paused_ || episode_over()) return {};
  sim::ControllerParams c;
  c.speed = task_.robot.speed;  // the robot's own limits apply on board
  c.max_turn_rate = task_.robot.max_turn_rate * k_degree;
  c.hide_beta = task_.robot.hide_beta * k_degree;
  c.tick = std::chrono::duration<double>(period_).count();
  sim::Percept p{pose_, task_.target, {}};
  double nearest = std::numeric_limits<double>::infinity();
  for (const auto& e : enemies_) {
    const double d = distance(e, pose_.position);
    if (d > task_.robot.sensor_range) continue;
    p.enemies.push_back(e);
    if (d < nearest) {
      nearest = d;
      if (const auto range = fire_range_of(e)) c.fire_range = *range;
    }
  }
  return *behaviour_ == sim::k_go_to_target ? sim::go_to_target(p, c) : sim::hide(p, c);
}

void RobotWorld::start(std::size_t behaviour) {
  if (behaviour > sim::k_hide) throw std::out_of_range("RobotWorld: no behaviour " + std::to_string(behaviour));
  behaviour_ = behaviour;
  behaviour_executable_ = executable(behaviour);
  behaviour_started_ = time_;
  halted_ = false;
  if (cancelled_()) return halt_robot();
  // The new behaviour's first command now, from the odometry just sensed.
  (void)link_.command(command(), link_.snapshot().odom_received);
}

void RobotWorld::stop() {
  behaviour_.reset();
  halted_ = false;
  halt_robot();
}

void RobotWorld::tick() {
  if (episode_over()) return;
  // One control period: act on the first odometry message that arrives at least 0.8
  // periods after the last tick, or at 1.25 periods with the newest there is.
  const auto earliest = last_tick_ + period_ * 4 / 5;
  const auto latest = last_tick_ + period_ * 5 / 4;
  std::uint64_t waiting_for = odom_seq_;
  RobotSnapshot s;
  Clock::time_point now;
  for (;;) {
    s = link_.wait_for_odom(waiting_for, latest);
    now = Clock::now();
    if (s.odom_seq > waiting_for) {
      if (now >= earliest) break;
      waiting_for = s.odom_seq;  // too soon after the last command: wait for the next one
      continue;
    }
    if (now >= latest || cancelled_()) break;
  }
  const double dt = std::chrono::duration<double>(now - last_tick_).count();
  last_tick_ = now;
  if (cancelled_()) return halt_robot();

  const bool fresh = s.odom && now - s.odom_received <= std::chrono::duration<double>(settings_.odom_timeout) &&
                     sensors_fresh(s, now);
  if (!fresh) {
    // No recent pose or reading: the robot stops and the episode's clock stops with it.
    if (!paused_) ++pauses_;
    paused_ = true;
    halt_robot();
    return;
  }
  const bool resumed = paused_;
  paused_ = false;
  if (!resumed) time_ += dt;
  odom_seq_ = s.odom_seq;
  sense(s);

  if (health_ < 0) outcome_ = sim::Outcome::dead;
  else if (at_target_) outcome_ = sim::Outcome::reached;
  else if (time_ >= task_.time_limit) outcome_ = sim::Outcome::timeout;
  if (episode_over()) {
    behaviour_.reset();
    return halt_robot();
  }

  if (behaviour_ && !halted_) {
    const bool done = !behaviour_executable_ ? time_ - behaviour_started_ >= task_.idle_time : !executable(*behaviour_);
    if (done) {
      halted_ = true;
      behaviour_.reset();
      return;  // the next decision's start() sends the next command
    }
  }
  (void)link_.command(command(), s.odom_received);
}

double RobotWorld::reward_component(std::size_t i) const {
  if (i == sim::k_time_component) {
    if (outcome_ != sim::Outcome::reached) return -1;
    return std::clamp(1 - time_ / min_time_, -1.0, 0.0);
  }
  if (outcome_ == sim::Outcome::dead) return -1;
  return std::clamp(health_ - 1, -1.0, 0.0);
}

double RobotWorld::reward_accrued(std::size_t i) const {
  if (episode_over()) return reward_component(i);
  // As the simulator's: reached this instant, with the health it has now.
  if (i == sim::k_time_component) return std::clamp(1 - time_ / min_time_, -1.0, 0.0);
  return std::clamp(health_ - 1, -1.0, 0.0);
}

}  // namespace sanrl::robot_bridge
