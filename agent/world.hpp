#pragma once
// What a world offers an agent, so the learners run against any world: the simulator, a
// robot behind a bridge, or a scripted world in a test.
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "agent/network.hpp"
#include "agent/result.hpp"

namespace sanrl::agent {

struct WorldBinding;

class World {
 public:
  virtual ~World() = default;

  // Names the network binds to: its conditions, its modules' behaviours, and the goal
  // literal each reward component measures ("AtTarget", "!Enemy").
  [[nodiscard]] virtual std::vector<std::string> condition_names() const = 0;
  [[nodiscard]] virtual std::vector<std::string> behaviour_names() const = 0;
  [[nodiscard]] virtual std::vector<std::string> reward_literals() const = 0;

  // Sensors: readings a continuous condition turns into its truth through its activator
  // (docs/algorithm.md §6). A world without any provides none.
  [[nodiscard]] virtual std::vector<std::string> sensor_names() const { return {}; }

  // A new episode, its randomness drawn from the seed.
  virtual void reset(std::uint64_t episode_seed) = 0;
  // Conditions, sensed at the current tick.
  [[nodiscard]] virtual bool condition(std::size_t i) const = 0;
  // Sensor i's reading at the current tick.
  [[nodiscard]] virtual double sensor(std::size_t /*i*/) const { return 0; }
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

  // The ticks between two decisions of an episode: ticks until the episode is over (true) or
  // a decision is due (false): the behaviour halted or the state sensed through the binding
  // differs from s, which then holds the new one. Counts them in ticks, and throws past
  // max_ticks. This default is run_ticks_on over the virtual calls; a final world overrides
  // it with run_ticks_on over itself, so that every per-tick call is direct.
  virtual bool run_ticks(const WorldBinding& binding, State& s, std::size_t& ticks, std::size_t max_ticks);
};

// The names a world binds by: what WorldBinding::bind reads of it, so that a world described
// before it exists (a robot not yet connected) binds as it will.
struct WorldNames {
  std::vector<std::string> conditions, behaviours, reward_literals, sensors;
  static WorldNames of(const World& world);
};

// How a network's conditions, modules and goals map onto a world's names.
struct WorldBinding {
  static constexpr std::size_t k_sensed = static_cast<std::size_t>(-1);

  std::vector<std::size_t> condition;  // network condition -> world condition (k_sensed: read from a sensor)
  std::vector<std::size_t> behaviour;  // module -> world behaviour
  std::vector<std::size_t> component;  // goal -> world reward component
  // A network with continuous conditions (docs/algorithm.md §6), per condition: the world
  // sensor it reads and its activator (k_sensed for a boolean one). Empty for a boolean network.
  std::vector<std::size_t> sensor;
  std::vector<Activator> activator;

  static Result<WorldBinding> bind(const Network& network, const World& world);
  static Result<WorldBinding> bind(const Network& network, const WorldNames& world);

  [[nodiscard]] bool continuous() const { return !sensor.empty(); }
  // A boolean network's state.
  [[nodiscard]] State sense(const World& world) const;
};

// A continuous network's truths, one per condition: a boolean condition's 0 or 1, a sensed
// one's reading through its activator.
template <class W>
void sense_truths(const WorldBinding& binding, const W& world, std::vector<double>& truths) {
  truths.resize(binding.condition.size());
  for (std::size_t c = 0; c < binding.condition.size(); ++c)
    truths[c] = binding.sensor[c] != WorldBinding::k_sensed
                    ? binding.activator[c].truth(world.sensor(binding.sensor[c]))
                    : (world.condition(binding.condition[c]) ? 1.0 : 0.0);
}

// The discretised state of truths: a condition holds when its truth is at least 1/2. The value
// tables are over it, and a change of it is a decision, as a change of state is.
void discretise(std::span<const double> truths, State& s);
// The other way: a state's conditions as truths, 1 for each that holds and 0 for the rest.
std::vector<double> truths_of(const State& s);

// WorldBinding::sense over the concrete world, into a state of the binding's size: every
// condition is written, so the episode loop senses each tick into the same State. Boolean
// networks only (sense_truths for a continuous one).
template <class W>
void sense_into(const WorldBinding& binding, const W& world, State& s) {
  for (std::size_t c = 0; c < binding.condition.size(); ++c) s.set(c, world.condition(binding.condition[c]));
}

// Whether the world's conditions now differ from s, read bit by bit: no State is built for
// it (a State just written and compared whole stalls the load of its words).
template <class W>
bool sensed_differs(const WorldBinding& binding, const W& world, const State& s) {
  for (std::size_t c = 0; c < binding.condition.size(); ++c)
    if (world.condition(binding.condition[c]) != s.condition(c)) return true;
  return false;
}

// World::run_ticks over the concrete world.
template <class W>
bool run_ticks_on(W& world, const WorldBinding& binding, State& s, std::size_t& ticks, std::size_t max_ticks) {
  for (;;) {
    world.tick();
    if (++ticks > max_ticks) throw std::runtime_error("episode exceeded its tick limit");
    if (world.episode_over()) return true;
    if (world.halted() || sensed_differs(binding, world, s)) {
      sense_into(binding, world, s);
      return false;
    }
  }
}

// The episode's scalar reward: Σ_g (p_g / Σp) · component_g (equal weights when Σp = 0).
double combine_reward(std::span<const double> components, std::span<const double> priorities);
// The weights p_g / Σp of that sum, into weights (one per priority).
void reward_weights(std::span<const double> priorities, std::span<double> weights);

}  // namespace sanrl::agent
