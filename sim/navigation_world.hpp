#pragma once
// The navigation world of the paper (§4.1; docs/navigation-world.md) as an agent::World: a unicycle robot,
// a target, stationary enemies that shoot, in simulated time.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "agent/random.hpp"
#include "agent/world.hpp"
#include "sim/controllers.hpp"
#include "sim/kinematics.hpp"
#include "sim/map.hpp"

namespace sanrl::sim {

enum class Outcome { running, reached, dead, timeout };
const char* to_string(Outcome o);

// Behaviour indices of the world (behaviour_names order).
inline constexpr std::size_t k_go_to_target = 0;
inline constexpr std::size_t k_hide = 1;
// Condition indices (condition_names order) and reward components (reward_literals order).
inline constexpr std::size_t k_at_target = 0;
inline constexpr std::size_t k_enemy = 1;
// Sensor indices (sensor_names order), for continuous conditions (docs/algorithm.md §6).
inline constexpr std::size_t k_enemy_distance = 0;   // m to the nearest enemy, seen or not (1e6 with none)
inline constexpr std::size_t k_in_fire_range = 1;    // 1 inside some enemy's fire range, else 0
inline constexpr std::size_t k_health = 2;           // health, 1 at the start, below 0 dead
inline constexpr std::size_t k_target_distance = 3;  // m to the target
inline constexpr std::size_t k_time_left = 4;        // s to the time limit
inline constexpr double k_no_enemy_distance = 1e6;
inline constexpr std::size_t k_navigation_sensors = 5;  // the count of the names below
// The names, by index; a robot's navigation task (robot_bridge::RobotWorld) has the same.
inline std::vector<std::string> navigation_sensor_names() {
  return {"enemy_distance", "in_fire_range", "health", "target_distance", "time_left"};
}
inline constexpr std::size_t k_time_component = 0;    // goal literal AtTarget
inline constexpr std::size_t k_health_component = 1;  // goal literal !Enemy

// The time GoToTarget takes from the start to the target on the map with its enemies
// removed, tick by tick; nullopt when it does not get there within the time limit.
std::optional<double> straight_line_time(const Map& map);

struct Shot {
  double time;          // s
  std::size_t enemy;    // index in the map
  bool hit;
  double distance = 0;  // m, robot to enemy at the shot
  double p_hit = 0;     // min(p_max, k / distance)
};

// One tick: the running behaviour's command (none while idling or stopped: the robot stands)
// is integrated for `tick` s; the conditions are sensed at the new pose; every enemy with the
// robot in its fire range and its reload done shoots; then the episode ends on death
// (health < 0), else at the target, else at the time limit; then the behaviour halts if it
// has idled for idle_time, or if GoToTarget is at the target, or Hide sees no enemy.
class NavigationWorld final : public agent::World {
 public:
  // The map must be valid (parse_map); one whose target GoToTarget cannot reach in time is
  // rejected with std::invalid_argument.
  explicit NavigationWorld(Map map);

  // agent::World
  std::vector<std::string> condition_names() const override { return {"AtTarget", "Enemy"}; }
  std::vector<std::string> behaviour_names() const override { return {"GoToTarget", "Hide"}; }
  std::vector<std::string> reward_literals() const override { return {"AtTarget", "!Enemy"}; }
  std::vector<std::string> sensor_names() const override { return navigation_sensor_names(); }
  double sensor(std::size_t i) const override;
  void reset(std::uint64_t episode_seed) override;
  bool condition(std::size_t i) const override { return i == k_at_target ? at_target_ : enemy_visible_; }
  void start(std::size_t behaviour) override;
  void stop() override;
  void tick() override;
  bool halted() const override { return halted_; }
  bool episode_over() const override { return outcome_ != Outcome::running; }
  double reward_component(std::size_t i) const override;
  double reward_accrued(std::size_t i) const override;
  // reward_component of an episode that ended so, after `time` s with `health` left.
  static double final_reward_component(std::size_t i, Outcome outcome, double time, double health, double min_time);
  // agent::run_ticks_on over this world: its ticks, sensing and checks as direct calls.
  bool run_ticks(const agent::WorldBinding& binding, agent::State& s, std::size_t& ticks,
                 std::size_t max_ticks) override;

  // What the world shows (stream frames, figures, tests).
  const Map& map() const { return map_; }
  const Pose& pose() const;
  double health() const { return health_; }
  double speed_factor() const { return speed_factor_; }
  double time() const override { return time_; }        // s of simulated time
  Outcome outcome() const { return outcome_; }
  std::string outcome_name() const override { return std::string(to_string(outcome_)); }
  std::optional<std::size_t> behaviour() const { return behaviour_; }  // running, if any
  const std::vector<Shot>& shots() const { return shots_; }           // this episode's
  Percept percept() const;                                              // what the robot senses now
  // The straight-line time to the target without enemies: GoToTarget run on the map with
  // its enemies removed (the paper's own method), computed once at construction.
  double min_time() const { return min_time_; }
  // Enemy i's fire range holds the robot now.
  bool in_fire_range(std::size_t enemy) const { return in_range_[enemy] != 0; }
  // Hits taken this episode.
  std::size_t hits() const { return hits_; }
  // Ticks run this episode.
  std::size_t ticks() const { return ticks_; }

  // Driven from outside (sanrl-simbot's /cmd_vel): until cleared (nullopt), every tick
  // integrates this command, clamped to the robot's current top speed and turn rate, in
  // place of the running behaviour's.
  void drive(std::optional<VelocityCommand> command) { external_ = command; }

  // Analysis and tests: until cleared (nullopt), shot k of every episode (counted from its
  // reset) hits iff outcomes[k], shots past the end miss, and nothing is drawn. The exact
  // expectation over the shot tree (expected_outcome, experiments/evaluate.hpp) is built on it.
  void force_hit_outcomes(std::optional<std::vector<bool>> outcomes) { forced_hits_ = std::move(outcomes); }

 private:
  friend std::optional<double> straight_line_time(const Map& map);
  friend class PolicyLanes;  // runs this world's step on several episodes at once
  NavigationWorld(Map map, double min_time);

  void sense();  // the conditions and enemy distances at the current pose
  bool executable(std::size_t behaviour) const;
  void move();   // the kinematics of one tick
  VelocityCommand command();
  void shoot();

  Map map_;
  double min_time_ = 0;
  // Fixed by the map, computed once: the squares of the ranges that are only compared, the
  // turn limit and β as rotations, and whether turns are small enough for arc_step.
  double target_radius2_ = 0, sensor_range2_ = 0;
  std::vector<double> fire_range2_;  // per enemy
  TurnLimit turn_limit_;
  Rotation beta_, start_heading_;
  bool vector_turns_ = true;

  agent::Rng rng_;
  // The heading is kept as a unit vector; pose_.heading, its angle, is computed from it when
  // somebody asks (pose(), percept()), not every tick.
  mutable Pose pose_;
  mutable bool heading_stale_ = false;
  Vec2 heading_{1, 0};
  double health_ = 1, speed_factor_ = 1, time_ = 0;
  Outcome outcome_ = Outcome::running;
  std::optional<std::size_t> behaviour_;
  bool behaviour_executable_ = true;
  double behaviour_started_ = 0;
  bool halted_ = false;
  std::size_t ticks_ = 0, hits_ = 0;
  bool at_target_ = false, enemy_visible_ = false;  // the conditions, sensed every tick
  std::vector<double> enemy_distance2_;              // per enemy, squared, at the current pose
  Percept percept_;                                  // scratch for the controllers
  std::vector<std::uint8_t> in_range_;  // per enemy: robot inside its fire range
  std::vector<double> next_shot_;       // per enemy: time of its next shot while in range
  std::vector<Shot> shots_;
  std::optional<std::vector<bool>> forced_hits_;
  std::optional<VelocityCommand> external_;
};

}  // namespace sanrl::sim
