#pragma once
// One episode of an agent in a world: decisions at the start, whenever the discrete state
// changes, and when the running behaviour halts; the behaviour runs tick by tick between.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "agent/learner.hpp"
#include "agent/world.hpp"

namespace sanrl::agent {

struct EpisodeResult {
  double reward = 0;               // combined under the priorities the episode ran with
  std::vector<double> components;  // by goal index
  std::string outcome;             // World::outcome_name() at the end ("" when cancelled)
  double duration = 0;             // World::time() at the end, s
  std::size_t decisions = 0;
  std::size_t wasted_decisions = 0;  // decisions for a module that was not executable
  std::size_t explored_decisions = 0;
  // Decisions where a module was executable and none was chosen (the paper's SAN-RL when no
  // activation reaches θ within the cycle bound); the sound learners take the most active.
  std::size_t undecided = 0;
  std::size_t fallbacks = 0;  // decisions taken so, by the most active executable module
  std::size_t overruled = 0;  // decisions where known values overruled the network
  std::size_t ticks = 0;
  bool cancelled = false;  // stopped by the observer: no reward, no update (Learner::discard_episode)
};

// Watches an episode (the daemon's stream, a trajectory recorder); default: nothing.
class EpisodeObserver {
 public:
  virtual ~EpisodeObserver() = default;
  virtual void on_decision(const State& /*s*/, const Decision& /*d*/, std::span<const double> /*activation*/) {}
  virtual void on_tick(const World& /*world*/) {}
  // Checked after every tick: true abandons the episode (a cancelled run, a shutdown).
  [[nodiscard]] virtual bool cancelled() const { return false; }
};

struct EpisodeLimits {
  std::size_t max_ticks = 10'000'000;  // a guard against a world that never ends
};

// The world and the learner each get their own stream from episode_seed, so an episode is
// a function of the seed and the Q-table it starts from.
EpisodeResult run_episode(Policy& policy, World& world, const WorldBinding& binding, std::uint64_t episode_seed,
                          EpisodeMode mode, EpisodeObserver* observer = nullptr, EpisodeLimits limits = {});

}  // namespace sanrl::agent
