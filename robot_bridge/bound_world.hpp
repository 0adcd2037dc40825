#pragma once
// Any network on a robot: a world whose conditions are the robot's own signals and whose
// competence modules are the robot's own skills. Each condition is bound to a field of a topic
// with a predicate (equals, above, below) and a maximum age; each module to a ROS 2 action
// (rosbridge 2.x's action operations) with its goal as a JSON template; a goal's reward is the
// time to achieve it or a count over the horizon, as in a symbolic world (sim/symbolic_world.hpp).
// The world document {"kind": "robot", "url": ..., "domain": "office"} binds every condition and
// module by the names sanrl-simbot serves (robot_names.hpp), so the common case needs no
// bindings written out; bindings listed override those, by name.
//
// Time is the robot's: /clock (rosgraph_msgs/Clock) when `clock` names it (the default with a
// domain), else the wall clock. A signal older than its max_age pauses the episode with the robot
// safe: the running goal is cancelled, and decided again once every signal is fresh.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/result.hpp"
#include "agent/world.hpp"
#include "robot_bridge/robot_link.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::robot_bridge {

// When a reading (a number, or 1 and 0 for a boolean) makes the condition true.
struct Predicate {
  enum class Kind { equals, above, below };
  Kind kind = Kind::equals;
  double value = 1;  // true, for a std_msgs/Bool
  [[nodiscard]] bool holds(double reading) const;
};

struct ConditionBinding {
  std::string name;  // the network's condition
  TopicSetting topic;
  std::string field = "data";
  Predicate predicate;
  double max_age = 1.0;  // s
};

// A literal as the world reads it: a bound condition's truth, or a sensed condition's (its
// sensor through its activator, true at 0.5), maybe negated. From the network.
struct GoalTerm {
  std::string goal, literal;
  std::optional<std::size_t> condition;  // into BoundWorldSettings::conditions
  std::optional<std::size_t> sensor;     // into BoundWorldSettings::sensors
  agent::Activator activator;
  bool negated = false;
};

// A competence module as the robot runs it, as BehaviorTree.ROS2 wires its nodes: a ROS 2 action
// (RosActionNode), a ROS 1 actionlib action over its topics, a service call (RosServiceNode),
// or a topic publish that runs until a completion condition holds (or its timeout passes).
// Succeeded is the action's, actionlib's or service's success; the topic's completion literal.
enum class ModuleKind { action, actionlib, service, topic };
struct ModuleBinding {
  std::string name;  // the network's module
  ModuleKind kind = ModuleKind::action;
  std::string action;       // action: its name; actionlib: its namespace; service: its name
  std::string action_type;  // action, actionlib
  nlohmann::json goal = nlohmann::json::object();  // the goal, the request or the message, sent as is
  TopicSetting topic;                               // topic: where the message goes
  std::string until;        // topic: the literal ("AtDesk", "!Busy") whose holding completes it
  std::optional<GoalTerm> until_term;  // the same, read against the world; only with the network
  double timeout = 0;       // topic: s of the robot's time before it fails; 0: none
  bool repeat = false;      // topic: published again at every tick while it runs
  std::optional<nlohmann::json> stop;  // topic: published at each stop (a zero Twist, say)
};
const char* to_string(ModuleKind k);

struct BoundWorldSettings {
  LinkSettings link;      // no navigation topics; the bindings' topics as its sensors
  std::string domain;     // the built-in symbolic domain whose task and naming fill what is not listed
  std::vector<ConditionBinding> conditions;  // by the network's boolean conditions
  std::vector<ModuleBinding> modules;        // by the network's modules
  std::vector<SensorTopic> sensors;          // what the network's sensed conditions read
  std::vector<std::string> goals;            // the network's goals, by name
  std::vector<sim::GoalReward> rewards;      // by goal
  std::vector<GoalTerm> terms;               // by goal; only when parsed with the network
  double tick = 0.5;      // s of the robot's time between looks at the signals
  double horizon = 60;    // s of the robot's time
  sim::Until until = sim::Until::achieved;
  std::string clock;      // a rosgraph_msgs/Clock topic; empty: the wall clock
  double clock_max_age = 1.0;
  std::string cmd_vel;    // a geometry_msgs/Twist topic zeroed at every stop; empty for none
  std::string reset_service = "/sanrl/reset";  // called at each episode's start; empty for none
  bool reset_seed = true;
  double reset_timeout = 5;
};

// Whether a robot world document binds a network (domain, conditions or modules), rather than
// running the navigation task.
bool is_bound_robot_world(const nlohmann::json& doc);
// Checked against the network: every field named in errors (`world.modules[2].action_type:
// expected a string`), and a condition or module the bindings do not cover named too. Without
// a network (a stored document, written out whole), only the document is checked.
agent::Result<BoundWorldSettings> parse_bound_robot_world(const nlohmann::json& doc, const std::string& path,
                                                          const agent::Network* network);
// Every binding written out, so the stored document reads back without the network.
nlohmann::json to_json(const BoundWorldSettings& s);

class BoundRobotWorld final : public agent::World {
 public:
  BoundRobotWorld(RobotLink& link, BoundWorldSettings settings, std::function<bool()> cancelled);
  // Cancels the running goal.
  ~BoundRobotWorld() override;

  std::vector<std::string> condition_names() const override;
  std::vector<std::string> behaviour_names() const override;
  std::vector<std::string> reward_literals() const override;
  std::vector<std::string> sensor_names() const override;
  double sensor(std::size_t i) const override { return readings_.at(i); }
  void reset(std::uint64_t episode_seed) override;
  bool condition(std::size_t i) const override { return truths_.at(i); }
  void start(std::size_t behaviour) override;
  void stop() override;
  void tick() override;
  bool halted() const override { return halted_; }
  bool episode_over() const override { return over_; }
  double reward_component(std::size_t g) const override;
  double reward_accrued(std::size_t g) const override;
  double time() const override { return time_; }
  std::string outcome_name() const override;

  // What the stream shows.
  const BoundWorldSettings& settings() const { return settings_; }
  std::optional<std::size_t> behaviour() const { return running_; }
  // The running (or last) goal: its module and progress.
  std::optional<std::size_t> goal_module() const { return goal_module_; }
  std::optional<GoalProgress> goal() const;
  bool paused() const { return paused_; }
  std::size_t pauses() const { return pauses_; }
  // s since each binding's last reading (conditions, then sensors, then the clock), as last
  // looked at; -1 for none yet.
  std::vector<double> ages() const { return ages_; }

 private:
  void cancel_goal();
  bool holds(const GoalTerm& t) const;
  void finish_topic(GoalStatus status, GoalState state = GoalState::finished);
  void publish_module(const ModuleBinding& m);
  // The first binding without a fresh reading (an index into ages_), or none.
  std::optional<std::size_t> stale(const RobotSnapshot& s, Clock::time_point now);
  void sense(const RobotSnapshot& s);
  std::optional<double> clock_of(const RobotSnapshot& s) const;
  void score();
  bool holds(std::size_t g) const;
  bool complete(std::size_t g) const;

  RobotLink& link_;
  BoundWorldSettings settings_;
  std::function<bool()> cancelled_;

  std::vector<bool> truths_;       // by bound condition
  std::vector<double> readings_;   // by sensor
  std::vector<double> ages_;
  double time_ = 0;
  std::optional<double> last_clock_;
  Clock::time_point last_tick_{};
  std::optional<std::size_t> running_, goal_module_;
  std::string goal_id_;
  std::optional<GoalProgress> topic_goal_;  // a topic module's, which the world runs itself
  double started_at_ = 0;                   // episode time the running module started
  std::uint64_t topic_connects_ = 0;        // the link's connections when the topic module started
  bool halted_ = false, over_ = false, paused_ = false, cancelled_by_pause_ = false;
  std::size_t pauses_ = 0;
  std::vector<bool> held_;
  std::vector<std::optional<double>> first_achieved_;
  std::vector<std::size_t> achievements_;
};

}  // namespace sanrl::robot_bridge
