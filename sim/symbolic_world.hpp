#pragma once
// A generic symbolic world, described in JSON beside a network: the network's own
// conditions and modules, each module taking a duration and succeeding with a probability,
// its effects by default its add and delete lists; exogenous events that make a literal true
// at a rate (trash appears, a package arrives); per goal a reward component; a horizon. So
// any network can be tried before there is a robot. The office robot of the paper's
// introduction is the built-in domain `office` (examples/worlds/office.json, described in
// sim/builtin.cpp).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/result.hpp"
#include "agent/world.hpp"

namespace sanrl::sim {

struct SymbolicModule {
  double duration = 1.0;  // s it runs before its effects happen
  double success = 1.0;   // the probability that they do; a failure only costs the time
  std::vector<agent::LiteralIndex> effects;  // made true on success: by default the completed add list
  std::vector<std::pair<std::size_t, double>> changes;  // (quantity, amount) added on success
};

// A number the world keeps beside its conditions (a battery, a stock, a temperature): its
// value at the start of an episode, the bounds it is held within, and a drift per second;
// modules change it on success. It is a sensor of the world, so a continuous condition of the
// network reads it through an activator (docs/algorithm.md §6), and its discretised truth is
// what the world's own preconditions, events and goals see.
struct Quantity {
  std::string name;
  double initial = 0;
  std::optional<double> min, max;  // none: unbounded on that side
  double rate = 0;                 // per second, every tick
};

// Makes `literal` true at `rate` per second while it does not hold (a Poisson arrival,
// drawn tick by tick).
struct ExogenousEvent {
  std::string name;
  agent::LiteralIndex literal = 0;
  double rate = 0;
};

// A goal's reward component, in [-1, 0]:
// - time: −t / horizon for the first time t its literal holds, −1 if it never does;
// - count: achievements / target − 1 (capped at 0), an achievement being each time the
//   literal becomes true within the horizon.
enum class RewardKind { time, count };
struct GoalReward {
  RewardKind kind = RewardKind::time;
  double target = 1;  // count only
};

// The episode ends at the horizon, or (until = achieved) as soon as no goal's component can
// gain more: every time goal achieved, every count goal at its target.
enum class Until { achieved, horizon };

struct SymbolicDomain {
  agent::Network network;  // the conditions, modules (their preconditions) and goals it is written for
  std::string name;
  double tick = 0.5;        // s of simulated time per control tick
  double horizon = 60;      // s
  double idle_time = 1.0;   // s a module that is not executable idles before it halts
  agent::State initial;     // the conditions at the start of an episode
  std::vector<Quantity> quantities;
  std::vector<SymbolicModule> modules;  // by network module
  std::vector<ExogenousEvent> events;
  std::vector<GoalReward> rewards;      // by network goal
  Until until = Until::achieved;
};

// Validated against the network: errors name the field (`modules[2].success: must be in
// [0, 1]`). Modules the document does not list take 1 s and always succeed; goals it gives
// no reward take the time to achieve them. A sensed condition's truth is its sensor's: no
// literal of it may be set (initial, effects, events), and default effects leave it out.
agent::Result<SymbolicDomain> parse_symbolic_domain(std::string_view json_text, const agent::Network& network);
agent::Result<SymbolicDomain> symbolic_domain_from_json(const nlohmann::json& document, const agent::Network& network);
// Every field written out (`"kind": "symbolic"` first); `quantities` and a module's `changes`
// only when there are any, so a world without numbers reads as it always has.
nlohmann::json to_json(const SymbolicDomain& domain);

// The built-in symbolic domains by name ("office"), as the JSON text a user would write, and
// the network each is written for.
std::string_view builtin_symbolic_json(std::string_view name);  // empty if unknown
std::string_view builtin_symbolic_network(std::string_view name);
std::vector<std::string> builtin_symbolic_names();
// The built-in domain over its built-in network (std::logic_error if either were invalid).
std::optional<SymbolicDomain> builtin_symbolic_domain(std::string_view name);

// How a module's run ended: its effects happened, they failed (its success rate), its
// preconditions were taken away while it ran, or it was not executable and idled.
enum class ModuleEnd { none, succeeded, failed, interrupted, idled };
const char* to_string(ModuleEnd e);

// One tick: the running module ends (after its duration, its effects and changes with
// probability `success`; a module whose preconditions stopped holding halts at once without
// effect; one that was not executable halts after idle_time), then every quantity drifts by
// rate · tick within its bounds and the sensed conditions take their discretised truths, then
// every event whose literal does not hold fires with probability 1 − exp(−rate · tick), then
// the goals are scored, then the episode ends at the horizon or when everything is achieved. Starting the module that is already
// running continues it (a decision forced by an event does not restart a walk).
class SymbolicWorld final : public agent::World {
 public:
  explicit SymbolicWorld(SymbolicDomain domain);

  // agent::World
  std::vector<std::string> condition_names() const override { return domain_.network.conditions; }
  std::vector<std::string> behaviour_names() const override;
  std::vector<std::string> reward_literals() const override;
  // The quantities, by name.
  std::vector<std::string> sensor_names() const override;
  double sensor(std::size_t i) const override { return values_.at(i); }
  void reset(std::uint64_t episode_seed) override;
  bool condition(std::size_t i) const override { return state_.condition(i); }
  void start(std::size_t behaviour) override;
  void stop() override;
  void tick() override;
  bool halted() const override { return halted_; }
  bool episode_over() const override { return over_; }
  double reward_component(std::size_t i) const override;
  double reward_accrued(std::size_t i) const override;

  // What the world shows (stream frames, reports, tests).
  const SymbolicDomain& domain() const { return domain_; }
  const agent::State& state() const { return state_; }
  double time() const override;  // s of simulated time
  std::optional<std::size_t> behaviour() const { return running_; }  // running, if any
  // "achieved" (everything achieved before the horizon), "horizon", or "running".
  std::string_view outcome() const;
  std::string outcome_name() const override { return std::string(outcome()); }
  // By goal: when its literal first held (nullopt if not yet), and how often it became true.
  const std::vector<std::optional<double>>& first_achieved() const { return first_achieved_; }
  const std::vector<std::size_t>& achievements() const { return achievements_; }
  // By event: how often it fired this episode.
  const std::vector<std::size_t>& event_counts() const { return event_counts_; }
  // Modules that ran to their end this episode and whose effects failed.
  std::size_t failures() const { return failures_; }
  // How the module that halted at the last tick ended (none if none did).
  ModuleEnd last_end() const { return last_end_; }
  // s the running module has run (0 if none).
  double running_for() const;

 private:
  std::size_t ticks_for(double seconds) const;
  void change(std::size_t q, double amount);  // within its bounds
  void sense_quantities();  // the sensed conditions that read a quantity, discretised
  void score();
  // Goal g's component can gain no more: achieved (time), or its target reached (count).
  bool complete(std::size_t g) const;

  SymbolicDomain domain_;
  std::vector<double> event_p_;  // per event, the probability it fires in one tick
  std::size_t horizon_ticks_ = 0;
  agent::Rng rng_;
  agent::State state_;
  std::vector<double> values_;  // by quantity
  std::vector<std::pair<std::size_t, std::size_t>> sensed_;  // (condition, quantity) it reads
  std::size_t ticks_ = 0;
  std::optional<std::size_t> running_;
  bool running_executable_ = true;
  std::size_t started_ = 0;  // tick the running module started at
  bool halted_ = false, over_ = false;
  std::vector<bool> held_;  // by goal, at the last tick
  std::vector<std::optional<double>> first_achieved_;
  std::vector<std::size_t> achievements_, event_counts_;
  std::size_t failures_ = 0;
  ModuleEnd last_end_ = ModuleEnd::none;
};

}  // namespace sanrl::sim
