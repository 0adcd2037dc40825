#pragma once
// The network model (docs/algorithm.md §1) and its JSON file format, loaded and validated.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "agent/result.hpp"
#include "agent/state.hpp"

namespace sanrl::agent {

// x = (c_x, a_x, d_x): the literal lists are de-duplicated, and a_x / d_x are completed
// (adding l deletes !l, deleting l adds !l) when the network is loaded.
struct CompetenceModule {
  std::string name;
  std::vector<LiteralIndex> pre;  // c_x
  std::vector<LiteralIndex> add;  // a_x
  std::vector<LiteralIndex> del;  // d_x
};

// A continuous condition (docs/algorithm.md §6): a sensor's reading turned into a truth value
// in [0, 1], as RHBP's activators and Dorer's Extended Behaviour Networks do.
struct Activator {
  enum class Kind {
    boolean,    // 1 when the reading is not 0 (a Bool topic, a flag)
    threshold,  // 1 at or above `from`, else 0
    ramp,       // 0 at or below `from`, 1 at or above `to`, linear between
  };
  Kind kind = Kind::boolean;
  double from = 0, to = 0;
  bool inverse = false;  // 1 − that: "near" from a distance, "low" from a level

  [[nodiscard]] double truth(double reading) const;
};

// Where a condition's truth comes from when it is not the world's own boolean.
struct Sensing {
  std::string sensor;  // a name the world provides ("enemy_distance", "health")
  Activator activator;
};

struct Goal {
  std::string name;       // what users address priorities by
  LiteralIndex literal;   // the literal to make (or keep) true
  double priority = 1.0;  // w_j >= 0, the default priority
};

// Maes' parameters (her example values), plus SAN-RL's ω and the threshold decay.
struct SpreadingParams {
  double pi = 20;            // mean activation
  double theta = 45;         // initial threshold θ
  double phi = 20;           // activation per true literal
  double zeta = 70;          // activation per goal (Maes' γ)
  double delta = 50;         // activation taken per protected goal
  double omega = 20;         // weight of the learned value function
  double theta_decay = 0.9;  // θ ← decay·θ when nothing can be selected
  // A module is executable when the product of its preconditions' truths reaches this (Dorer's
  // executability threshold). With boolean conditions every product is 0 or 1, so any value
  // in (0, 1] gives Maes' rule.
  double executability = 0.5;
  // With continuous conditions a decision is also due when any truth has moved by more than
  // truth_step since the last one, or decision_period s after it (0: never so), whichever
  // comes first; besides a change of the discretised state and a halted behaviour.
  double truth_step = 0.25;
  double decision_period = 2.0;
};

class Network {
 public:
  std::string name;
  std::vector<std::string> conditions;
  // Per condition: how it is sensed; nullopt for a boolean condition the world names itself.
  // Empty when every condition is boolean.
  std::vector<std::optional<Sensing>> sensing;
  std::vector<CompetenceModule> modules;
  std::vector<Goal> goals;
  SpreadingParams params;

  [[nodiscard]] std::optional<std::size_t> find_condition(std::string_view name) const;
  [[nodiscard]] std::optional<std::size_t> find_module(std::string_view name) const;
  [[nodiscard]] std::optional<std::size_t> find_goal(std::string_view name) const;

  // "Enemy" or "!Enemy".
  [[nodiscard]] std::string literal_name(LiteralIndex l) const;
  [[nodiscard]] std::optional<LiteralIndex> parse_literal(std::string_view text) const;

  // executable(x, t) = 1 iff c_x ⊆ S(t).
  [[nodiscard]] bool executable(std::size_t module, const State& s) const;

  // A state written as the list of its true conditions, the same way everywhere.
  [[nodiscard]] std::vector<std::string> true_conditions(const State& s) const;

  [[nodiscard]] std::vector<double> default_priorities() const;

  // Whether condition c comes from a sensor through an activator.
  [[nodiscard]] const Sensing* sensed(std::size_t c) const {
    return c < sensing.size() && sensing[c] ? &*sensing[c] : nullptr;
  }
  [[nodiscard]] bool continuous() const;
};

// Parses and validates a network file. Every rejection names the offending path.
Result<Network> parse_network(std::string_view json_text);
Result<Network> network_from_json(const nlohmann::json& document);

// The network in its file format (completed lists written out, all params explicit).
nlohmann::json to_json(const Network& network);

// A name a user can type on the command line: non-empty, no separators, no leading '!', not
// only dots (a URL path segment).
bool is_valid_name(std::string_view name);

// Parses "Enemy,!AtTarget": the listed conditions are true, negated or unlisted ones
// false. Errors name the item.
Result<State> parse_state(const Network& network, std::string_view literals);

// Parses "EnemyNear=0.7,HealthLow,!AtTarget": a truth in [0, 1] per condition, a bare name 1, a
// negated one 0, unlisted ones 0. With only bare and negated names it is parse_state. given, if
// asked for, says which conditions the text named.
Result<std::vector<double>> parse_truths(const Network& network, std::string_view literals,
                                         std::vector<bool>* given = nullptr);

// Parses "enemy_distance=3.5,health=40": each sensor's reading, through the activator of every
// condition that reads it, sets that condition's truth in truths (one per condition). Errors
// name the item; a sensor no condition reads is one, and so is a condition that given (from
// parse_truths) says was named already.
std::optional<Error> apply_readings(const Network& network, std::string_view readings, std::vector<double>& truths,
                                    const std::vector<bool>* given = nullptr);

// Parses "reach_target=1.1,stay_safe=1.0" over the network's default priorities.
Result<std::vector<double>> parse_priorities(const Network& network, std::string_view text);

// The largest priority or spreading parameter accepted: far beyond any useful weight, and a
// bound that keeps sums of priorities and activations finite.
inline constexpr double k_max_weight = 1e6;

// Validates one priority value: finite, >= 0 and at most k_max_weight.
std::optional<std::string> priority_error(double value);

}  // namespace sanrl::agent
