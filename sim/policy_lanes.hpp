#pragma once
// A fixed policy's test episodes run several at a time (issue 15). One episode is a serial
// chain, tick after tick (a square root, a division, the arc polynomial, then the position
// the next tick senses from), so one episode at a time leaves the core waiting on latency.
// Here K lanes each hold an episode and are stepped in lockstep: the ticks of different lanes
// are independent, and the CPU overlaps their chains. A lane whose episode ends takes the
// next one. Each lane runs exactly NavigationWorld::tick and the decisions of
// agent::run_episode_on with a FixedPolicy (the same operations in the same order, the same
// Rng stream per episode), so every episode's result is bit for bit the one-episode path's
// (tests/sim/policy_lanes_test.cpp).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "agent/random.hpp"
#include "sim/navigation_world.hpp"

namespace sanrl::sim {

// What a test episode of a fixed policy leaves: enough for its reward components
// (NavigationWorld::final_reward_component) and the evaluation's figures.
struct LaneEpisode {
  Outcome outcome = Outcome::running;
  double time = 0, health = 1;
  std::size_t decisions = 0, hits = 0, ticks = 0;
  // Bit k: decision k was taken in the state {Enemy} (Enemy, not AtTarget; the first 64).
  std::uint64_t enemy_decisions = 0;
};

class PolicyLanes {
 public:
  static constexpr std::size_t k_default_lanes = 8;

  // The episodes of `world`'s map (its precomputed ranges and straight-line time). A policy
  // that starts behaviour_when[e] whenever it decides with Enemy == e, deciding at the start,
  // when the behaviour halts and when AtTarget or Enemy changes: a FixedPolicy bound to the
  // navigation network. Needs supports(world).
  PolicyLanes(const NavigationWorld& world, std::array<std::size_t, 2> behaviour_when,
              std::size_t lanes = k_default_lanes);

  // The step the lanes run: the unit-vector kinematics (small turns), no external command.
  static bool supports(const NavigationWorld& world) { return world.vector_turns_ && !world.external_; }

  // Episode i reset with world_seeds[i], its result in out[i].
  void run(std::span<const std::uint64_t> world_seeds, std::span<LaneEpisode> out);

 private:
  static constexpr std::uint8_t k_none = 2;  // no behaviour runs

  // One episode's hot state (two cache lines); its per-enemy state and Rng live apart.
  struct Lane {
    Vec2 position, heading;
    double step = 0;  // speed · speed_factor · tick: the arc length of a tick
    double speed_factor = 1, health = 1, time = 0, started = 0;
    std::size_t ticks = 0, hits = 0, decisions = 0, episode = 0, slot = 0;
    std::uint64_t enemy_decisions = 0;
    std::uint8_t behaviour = k_none;
    bool executable = true, halted = false, at_target = false, enemy = false;
    bool state_at_target = false, state_enemy = false;  // the state decided in
  };

  void reset(Lane& lane, std::size_t episode, std::uint64_t seed);
  void sense(Lane& lane);
  void decide(Lane& lane);
  void move(Lane& lane) const;
  // The rest of NavigationWorld::tick after the move; true when the episode is over.
  bool after_move(Lane& lane);

  // The map, as NavigationWorld holds it.
  Vec2 start_, target_;
  Vec2 start_heading_;
  double target_radius2_, sensor_range2_, tick_, time_limit_, idle_time_;
  double speed_, hit_damage_, hit_slowdown_;
  TurnLimit turn_limit_;
  Rotation beta_;
  struct EnemyData {
    Vec2 position;
    double fire_range, fire_range2, fire_interval, hit_k, hit_p_max;
  };
  std::vector<EnemyData> enemies_;
  std::array<std::size_t, 2> behaviour_when_;
  std::size_t lanes_;

  // Per lane slot: the enemies' squared distances at the pose and their next shot times
  // (slot · enemies + i), and the world's random stream.
  std::vector<double> distance2_, next_shot_;
  std::vector<agent::Rng> rng_;
};

}  // namespace sanrl::sim
