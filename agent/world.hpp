#pragma once
// What a world offers an agent, so the learners run against any world: the simulator, a
// robot behind a bridge, or a scripted world in a test.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "agent/network.hpp"
#include "agent/result.hpp"

namespace sanrl::agent {

class World {
 public:
  virtual ~World() = default;

  // Names the network binds to: its conditions, its modules' behaviours, and the goal
  // literal each reward component measures ("AtTarget", "!Enemy").
  [[nodiscard]] virtual std::vector<std::string> condition_names() const = 0;
  [[nodiscard]] virtual std::vector<std::string> behaviour_names() const = 0;
  [[nodiscard]] virtual std::vector<std::string> reward_literals() const = 0;

  // A new episode, its randomness drawn from the seed.
  virtual void reset(std::uint64_t episode_seed) = 0;
  // Conditions, sensed at the current tick.
  [[nodiscard]] virtual bool condition(std::size_t i) const = 0;
  // Starts a behaviour; one that is not executable idles (1 s in the navigation world) and halts.
  virtual void start(std::size_t behaviour) = 0;
  // No behaviour runs (no module was executable).
  virtual void stop() = 0;
  // One control tick.
  virtual void tick() = 0;
  [[nodiscard]] virtual bool halted() const = 0;
  [[nodiscard]] virtual bool episode_over() const = 0;
  // Component i of the reward, in [-1, 0], valid once the episode is over.
  [[nodiscard]] virtual double reward_component(std::size_t i) const = 0;
  // What component i would be if the episode ended as well as it still can, right now (its
  // goal met at once, nothing more lost): the part no later decision can change. A learner of
  // reward-to-go credits a decision with the final value minus this, what came after it.
  // 0 for a world that does not say (a decision is then credited with the whole reward).
  [[nodiscard]] virtual double reward_accrued(std::size_t /*i*/) const { return 0; }
  // How the episode ended, in the world's own words ("reached", "dead", "timeout";
  // "achieved", "horizon"), "running" before the end; and the episode's time so far, s.
  [[nodiscard]] virtual std::string outcome_name() const = 0;
  [[nodiscard]] virtual double time() const = 0;
};

// How a network's conditions, modules and goals map onto a world's names.
struct WorldBinding {
  std::vector<std::size_t> condition;  // network condition -> world condition
  std::vector<std::size_t> behaviour;  // module -> world behaviour
  std::vector<std::size_t> component;  // goal -> world reward component

  static Result<WorldBinding> bind(const Network& network, const World& world);

  [[nodiscard]] State sense(const World& world) const;
};

// The episode's scalar reward: Σ_g (p_g / Σp) · component_g (equal weights when Σp = 0).
double combine_reward(std::span<const double> components, std::span<const double> priorities);
// The weights p_g / Σp of that sum, into weights (one per priority).
void reward_weights(std::span<const double> priorities, std::span<double> weights);

}  // namespace sanrl::agent
