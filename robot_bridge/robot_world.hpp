#pragma once
// The navigation task on a physical robot, as an agent::World: the conditions come from
// the robot's latest messages, the behaviours are the simulator's controllers turning
// them into Twist commands, and the episode ends at the target, on death or at the time
// limit, with the same reward components as the simulator. Time is the robot's: a tick
// waits for odometry (at most one control period), and stale odometry pauses the episode
// with the robot stopped.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/result.hpp"
#include "agent/world.hpp"
#include "robot_bridge/robot_link.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"

namespace sanrl::robot_bridge {

// An agent's world document {"kind":"robot", ...}, every field checked and defaulted.
struct RobotWorldSettings {
  LinkSettings link;
  std::string map = "paper";  // the task in the odometry frame: start, target, robot, time limit
  double control_rate = 20;   // Hz: commands at most this often, one per odometry message
  double odom_timeout = 0.5;  // s: older odometry stops the robot and pauses the episode
  std::string reset_service = "/sanrl/reset";  // called at each episode's start; "" for none
  bool reset_seed = true;     // reset args {"seed": N} (the episode's seed), or {} when false
  double reset_timeout = 5;   // s to wait for the reset and the first odometry after it
};

// Errors name the field (`world.topics.odom.type: expected a string`) under path.
agent::Result<RobotWorldSettings> parse_robot_world(const nlohmann::json& doc, const std::string& path);
nlohmann::json to_json(const RobotWorldSettings& s);

class RobotWorld final : public agent::World {
 public:
  // task: the map's start is only where the reset service puts the robot; its target,
  // robot parameters and limits are the task's. cancelled is polled while waiting.
  RobotWorld(RobotLink& link, RobotWorldSettings settings, sim::Map task, double min_time,
             std::function<bool()> cancelled);
  // Stops the robot.
  ~RobotWorld() override;

  std::vector<std::string> condition_names() const override { return {"AtTarget", "Enemy"}; }
  std::vector<std::string> behaviour_names() const override { return {"GoToTarget", "Hide"}; }
  std::vector<std::string> reward_literals() const override { return {"AtTarget", "!Enemy"}; }
  // The simulator's sensors, by name and index (sim::navigation_sensor_names), from what the
  // robot reports: the nearest *detected* enemy (a robot knows no other; 1e6 with none in
  // sight), inside the fire range of the map's enemy nearest that detection, the health of
  // /sanrl/health, the odometry's distance to the task's target, the task's time left.
  // Then each sensor the world document declares (`sensors`: a topic's field), by its name.
  std::vector<std::string> sensor_names() const override { return sensor_names_of(settings_); }
  static std::vector<std::string> sensor_names_of(const RobotWorldSettings& settings);
  double sensor(std::size_t i) const override;
  // Calls the reset service (args {"seed": episode_seed}) and waits for fresh odometry;
  // throws std::runtime_error if the robot does not answer.
  void reset(std::uint64_t episode_seed) override;
  bool condition(std::size_t i) const override { return i == sim::k_at_target ? at_target_ : enemy_visible_; }
  void start(std::size_t behaviour) override;
  void stop() override;
  void tick() override;
  bool halted() const override { return halted_; }
  bool episode_over() const override { return outcome_ != sim::Outcome::running; }
  double reward_component(std::size_t i) const override;
  double reward_accrued(std::size_t i) const override;

  const sim::Map& task() const { return task_; }
  const sim::Pose& pose() const { return pose_; }
  double health() const { return health_; }
  double time() const override { return time_; }  // s of the episode, pauses excluded
  sim::Outcome outcome() const { return outcome_; }
  std::string outcome_name() const override { return std::string(sim::to_string(outcome_)); }
  std::optional<std::size_t> behaviour() const { return behaviour_; }
  const std::vector<sim::Vec2>& enemies() const { return enemies_; }  // as last detected
  bool paused() const { return paused_; }
  std::size_t pauses() const { return pauses_; }  // this episode

 private:
  void sense(const RobotSnapshot& s);
  bool executable(std::size_t behaviour) const;
  std::optional<double> fire_range_of(const sim::Vec2& detection) const;
  // The first declared sensor without a reading younger than its max_age; their count if none.
  std::size_t stale_sensor(const RobotSnapshot& s, Clock::time_point now) const;
  bool sensors_fresh(const RobotSnapshot& s, Clock::time_point now) const {
    return stale_sensor(s, now) == settings_.link.sensors.size();
  }
  sim::VelocityCommand command() const;
  void halt_robot();

  RobotLink& link_;
  RobotWorldSettings settings_;
  sim::Map task_;
  double min_time_;
  std::function<bool()> cancelled_;
  Clock::duration period_;

  Clock::time_point last_tick_{};
  std::uint64_t odom_seq_ = 0;
  sim::Pose pose_;
  double health_ = 1, time_ = 0;
  sim::Outcome outcome_ = sim::Outcome::running;
  std::optional<std::size_t> behaviour_;
  bool behaviour_executable_ = true;
  double behaviour_started_ = 0;
  bool halted_ = false, paused_ = false;
  std::size_t pauses_ = 0;
  bool at_target_ = false, enemy_visible_ = false;
  std::vector<sim::Vec2> enemies_;
  std::vector<double> readings_;  // by declared sensor, as last sensed
};

}  // namespace sanrl::robot_bridge
