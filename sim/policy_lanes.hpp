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
#include <utility>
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
  // Lanes stepped together: enough independent chains to fill the core, few enough that the
  // episodes running out at the end of a block leave little idle.
  static constexpr std::size_t k_lanes = 8;  // even: they are stepped in pairs

  // The episodes of `world`'s map (its precomputed ranges and straight-line time). A policy
  // that starts behaviour_when[e] whenever it decides with Enemy == e, deciding at the start,
  // when the behaviour halts and when AtTarget or Enemy changes: a FixedPolicy bound to the
  // navigation network. Needs supports(world).
  PolicyLanes(const NavigationWorld& world, std::array<std::size_t, 2> behaviour_when);

  // The step the lanes run: the unit-vector kinematics (small turns), no external command.
  static bool supports(const NavigationWorld& world) { return world.vector_turns_ && !world.external_; }

  // Episode i reset with world_seeds[i], its result in out[i].
  void run(std::span<const std::uint64_t> world_seeds, std::span<LaneEpisode> out);

 private:
  static constexpr std::uint8_t k_none = 2;  // no behaviour runs
  using Doubles = std::array<double, k_lanes>;

  // What a lane's episode holds besides its pose and ranges, touched only on the slow path.
  struct Lane {
    double speed_factor = 1, health = 1, started = 0;
    std::size_t hits = 0, decisions = 0, episode = 0;
    std::uint64_t enemy_decisions = 0;
    std::uint8_t behaviour = k_none;
    bool executable = true, halted = false;
    bool state_at_target = false, state_enemy = false;  // the state decided in
    bool active = false;                                // has an episode
  };

  void reset(std::size_t l, std::size_t episode, std::uint64_t seed);
  void sense_scalar(std::size_t l);
  void decide(std::size_t l);
  // Every lane's move, two at a time.
  void moves();
  // Hide's direction for lanes l and l + 1, on the pairs of doubles of policy_lanes.cpp.
  template <class Pair>
  std::pair<Pair, Pair> hide_direction_pair(std::size_t l, Pair x, Pair y, Pair hx, Pair hy) const;
  // NavigationWorld::sense for every lane; bit l set where lane l needs settle (below).
  unsigned sense_all();
  // The rest of NavigationWorld::tick for lane l, on a tick where something happens (a shot
  // due, the end, a halt, a change of the sensed state); true when its episode is over.
  bool settle(std::size_t l);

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

  // The lanes' hot state, one array per quantity (structure of arrays): the pose, the arc
  // length of a tick (speed · speed_factor · tick), the ticks run, 1 where GoToTarget moves.
  Doubles x_{}, y_{}, hx_{}, hy_{}, step_{}, ticks_{}, go_{};
  // Sensed: AtTarget, Enemy (1 or 0). The state decided in, and 1 where Hide moves.
  Doubles at_{}, visible_{}, state_at_{}, state_enemy_{}, hide_{};
  // Per enemy i, per lane: the squared distance at the pose and the time of its next shot.
  std::vector<Doubles> distance2_, next_shot_;
  std::array<Lane, k_lanes> lanes_;
  std::array<agent::Rng, k_lanes> rng_;
};

}  // namespace sanrl::sim
