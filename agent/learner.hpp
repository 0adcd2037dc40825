#pragma once
// The two learners of the paper over one network: SAN-RL (§3; docs/algorithm.md §4) and the
// Q-learning baseline (§4.6 there); SAN-RL with one value per goal (a per-goal value
// decomposition); and SAN-RL with reward-consistent reconfiguration, whose
// values estimate each goal's reward soundly and lead the choice where they are known.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <tuple>
#include <vector>

#include "agent/linear_values.hpp"
#include "agent/policy.hpp"
#include "agent/q_table.hpp"
#include "agent/random.hpp"
#include "agent/result.hpp"
#include "agent/spreading.hpp"

namespace sanrl::agent {

enum class LearnerKind { san_rl, q_learning, san_rl_vector, san_rl_consistent };
std::string_view to_string(LearnerKind kind);
std::optional<LearnerKind> learner_kind_from_string(std::string_view name);

// What a learner's values are: the paper's table Q(s, x) over the discretised state, or a
// linear function of the conditions' truths (agent/linear_values.hpp).
enum class ValueKind { table, linear };
std::string_view to_string(ValueKind kind);
std::optional<ValueKind> value_kind_from_string(std::string_view name);

// The paper's settings (§4.2), overridable per agent, and the sound estimates, off in the
// paper's learners and on in san-rl-consistent (docs/algorithm.md §4.7).
struct LearnerParams {
  double gamma = 0.9;    // discount (1: the values estimate the episode's reward itself)
  double alpha = 0.1;    // learning rate
  double epsilon = 0.1;  // exploration
  // One update per distinct (state, module) pair of an episode, at its first occurrence,
  // rather than one per occurrence (a pair repeated 16 times takes 16 steps of α).
  bool first_visit = false;
  // > 0: a visit-aware step max(1/n, alpha_min) at a pair's n-th update instead of alpha, so
  // that the first update takes the return whole (an untried module is not optimistic).
  double alpha_min = 0;
  // The value term centred over the executable modules that have been tried (the untried
  // ones count as their mean): an entry that can never be updated does not outrank a learned one.
  bool centre = false;
  // When modules are executable but none reaches θ within the cycle bound, choose the one with
  // the highest activation (the paper's SAN-RL then chooses nothing).
  bool fallback = false;
  // Q-learning: the bootstrap maximum over the executable modules only (the paper's footnote).
  bool executable_max = false;
  // san-rl-consistent: a pair tried this many times has a value that may overrule the network,
  // when it is better by more than margin (in reward); hold_goals spreads the goal term at the
  // network's own priorities rather than the current ones.
  double trust = 0;
  double margin = 0;
  bool hold_goals = false;
  // A decision's return is what the reward became after it (the final components minus what
  // they had accrued when it was taken, World::reward_accrued) rather than the whole
  // episode's: a module is credited with its own consequences, not with the decisions before.
  // Q-learning: each step's reward is what accrued over it (time costs reward as it passes),
  // the terminal reward the rest, so an episode's rewards still sum to its reward.
  bool reward_to_go = false;
  // The first choice in a state holds at every later decision in that state in the episode
  // (an exploration included): the episode follows one choice per state, so a pair's return
  // is the value of choosing that module in that state, not of choosing it once among others.
  // Under state aliasing ({Enemy} re-decided 34 times an episode), one deviation in a policy
  // that does otherwise is worth almost nothing, and the values could not tell Hide from Go.
  bool hold_choice = false;
  // san-rl-consistent: the values overrule the network only when their gap is this many
  // standard errors (from each pair's observed spread of returns); 0: whenever it is larger.
  double confidence = 0;
  // An exploration takes the executable module tried least in the state (ties at random)
  // rather than any: every module in play gets known, not only the network's favourite.
  bool balanced_exploration = false;
  // san-rl and san-rl-vector: the values as a table (the paper's) or linear over the truths'
  // features, one weight vector per module (and goal), learnt from the same returns.
  ValueKind values = ValueKind::table;
};
// The parameters by their documented names (the API's params, the CLI): a number or a flag.
struct LearnerParamField {
  const char* name;
  double LearnerParams::*number = nullptr;  // else a flag
  bool LearnerParams::*flag = nullptr;
  unsigned learners = ~0U;  // the learners it applies to, a bit per LearnerKind
  // Neither a number nor a flag: one of named choices (values), read and set by name; set
  // says false for a name that is none of them, which `choices` lists ("\"table\" or ...").
  std::string_view (*choice)(const LearnerParams&) = nullptr;
  bool (*set_choice)(LearnerParams&, std::string_view) = nullptr;
  const char* choices = nullptr;

  [[nodiscard]] bool applies_to(LearnerKind kind) const { return (learners >> static_cast<unsigned>(kind)) & 1U; }
};
std::span<const LearnerParamField> learner_param_fields();
// Every field in range ([0, 1]; trust [0, 1e6], confidence [0, 10]); names the field otherwise.
std::optional<Error> validate(const LearnerParams& params);
// The settings an agent of this learner gets when it names none: the paper's for its two
// learners and san-rl-vector, the sound ones for san-rl-consistent.
LearnerParams default_params(LearnerKind kind);

// A (state, module) pair a learner's values changed.
struct Touched {
  State state;
  std::size_t module = 0;
  friend bool operator==(const Touched&, const Touched&) = default;
};

// A policy that learns: its values, their visit counts, and the update at the end of a
// training episode (or, for Q-learning, along it).
class Learner : public Policy {
 public:
  // value_tables: 1, or one per goal for a learner with per-goal values.
  Learner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
          std::size_t value_tables = 1);

  [[nodiscard]] virtual LearnerKind kind() const = 0;
  [[nodiscard]] const LearnerParams& params() const { return params_; }

  // The learned values: one table Q(s, x), or for a learner with per-goal values one table
  // Q_g(s, x) per goal, by goal index. q_table() is the first.
  [[nodiscard]] bool per_goal_values() const {
    return kind() == LearnerKind::san_rl_vector || kind() == LearnerKind::san_rl_consistent;
  }
  [[nodiscard]] std::span<const QTable> q_tables() const { return q_; }
  [[nodiscard]] std::span<QTable> q_tables() { return q_; }
  [[nodiscard]] const QTable& q_table() const { return q_.front(); }
  QTable& q_table() { return q_.front(); }
  // With values: linear, the values are these instead, one per table (the tables stay empty;
  // visits() still counts each (discretised state, module) pair's updates).
  [[nodiscard]] bool linear() const { return params_.values == ValueKind::linear; }
  [[nodiscard]] std::span<const LinearValues> linear_values() const { return linear_; }
  [[nodiscard]] std::span<LinearValues> linear_values() { return linear_; }
  // Each module's value at these truths (a condition's truth per condition) under the current
  // priorities: the linear values' or, for a table, the row of their discretised state.
  [[nodiscard]] std::vector<double> values_at(std::span<const double> truths) const;
  // How many updates each pair has had (for the visit-aware step and the trust in a value).
  [[nodiscard]] const QTable& visits() const { return visits_; }
  QTable& visits() { return visits_; }
  // The pairs the last episode's updates changed (in every table and in visits()); the daemon
  // stores these rows only.
  [[nodiscard]] const std::vector<Touched>& touched() const { return touched_; }
  // A new episode: its randomness reseeded, history cleared, activations at rest.
  void begin_episode(std::uint64_t episode_seed, EpisodeMode mode) override;
  void note_accrued(std::span<const double> accrued) override { accrued_.assign(accrued.begin(), accrued.end()); }
  // A training episode updates the values.
  void end_episode(double reward, std::span<const double> components) override = 0;

 protected:
  LearnerParams params_;
  // A pair's next step size: the visit-aware one when alpha_min > 0 (counting this update),
  // else alpha; records the pair as touched.
  double step(const State& s, std::size_t x);

  // The features of the truths, or of s's conditions as 0 and 1 when truths is not one per
  // condition (a boolean network's decision), into phi.
  void features_of(const State& s, std::span<const double> truths, Eigen::VectorXd& phi) const;
  // Σ_t weight_t Q_t(τ, ·) over the linear values, into scratch (sized to the modules).
  std::span<const double> linear_row(const State& s, std::span<const double> truths, std::span<const double> weights,
                                     std::vector<double>& scratch) const;

  std::vector<QTable> q_;
  std::vector<LinearValues> linear_;  // values: linear
  QTable visits_;
  std::vector<double> accrued_;  // as last told
  std::vector<Touched> touched_;
  Rng rng_;
  EpisodeMode mode_ = EpisodeMode::train;
};

class SanRlLearner : public Learner {
 public:
  SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);

  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::san_rl; }
  void begin_episode(std::uint64_t episode_seed, EpisodeMode mode) override;
  std::optional<Decision> decide(const State& s) override;
  // Q(s,x) ← Q(s,x) + α(γ^i r − Q(s,x)), i = 0 for the last pair of the history.
  void end_episode(double reward, std::span<const double> components) override;
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const State& s) const override;
  // As the selecting cycle left them, the chosen module's before its reset.
  [[nodiscard]] std::span<const double> activation() const override { return decision_activation_; }
  [[nodiscard]] const std::vector<std::pair<State, std::size_t>>& history() const { return history_; }
  // The greedy choice from rest at these truths (a continuous network's; their discretised
  // state is the table's), under the current priorities.
  [[nodiscard]] std::optional<std::size_t> greedy_choice_at(std::span<const double> truths) const;

 protected:
  // For a learner with more value tables than one.
  SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
               std::size_t value_tables);
  // The value Q(s,·) that enters the activation as ω Q(s, x) (§3.2), under the priorities;
  // truths: the decision's, for linear values (empty: s's).
  [[nodiscard]] virtual std::span<const double> value_row(const State& s, std::span<const double> truths,
                                                          std::span<const double> priorities,
                                                          std::vector<double>& scratch) const;
  // What enters the activation: the value row, centred when params say so.
  [[nodiscard]] std::span<const double> value_input(const State& s, std::span<const double> values,
                                                    std::vector<double>& scratch) const;
  // The goal priorities the network spreads with, given the current ones (san-rl-consistent
  // holds the network's own).
  [[nodiscard]] virtual std::vector<double> goal_priorities(std::vector<double> current) const { return current; }
  // The choice after the network's: san-rl-consistent lets known values overrule it.
  virtual void review(const State& /*s*/, std::span<const double> /*values*/,
                      const std::vector<std::uint32_t>& /*executable*/, Decision& /*d*/) const {}
  // The decision from a selector situated in s (shared by decide and greedy_choice).
  // held: the module this state's earlier decision chose (hold_choice); the network spreads as
  // ever, and that module runs. truths: the conditions' truths, whose discretised state is s,
  // to spread with instead of s (a continuous network's decision; greedy_choice spreads from s).
  std::optional<Decision> choose(ActionSelector& selector, const State& s, double epsilon, Rng& rng,
                                 std::vector<double>& values_scratch, std::vector<double>& input_scratch,
                                 std::optional<std::size_t> held = std::nullopt,
                                 std::span<const double> truths = {}) const;
  // The update at the end of a training episode.
  virtual void learn(double reward, std::span<const double> components);
  // After each pair's update, with its step and its targets (one per table).
  virtual void on_update(const State& /*s*/, std::size_t /*x*/, double /*step*/, std::span<const double> /*targets*/) {}
  // The on-policy update from the history, towards γ^i r_t for each table t (one reward per
  // table), at every occurrence or at the first of each pair; with reward_to_go, r_t less what
  // it had accrued at the decision (accrued(k) gives that, per table).
  void update_from_history(std::span<const double> rewards,
                           const std::function<double(std::size_t k, std::size_t t)>& accrued);

  std::vector<std::vector<double>> history_accrued_;  // beside each pair of the history (reward_to_go)
  std::vector<std::vector<double>> history_truths_;   // beside each pair of the history (linear values)

 private:
  ActionSelector selector_;
  std::vector<std::pair<State, std::size_t>> history_;
  std::vector<double> decision_activation_;
  std::vector<double> value_scratch_, input_scratch_;
  std::vector<std::pair<State, std::size_t>> held_;  // this episode's choice per state (hold_choice)
  std::vector<double> held_priorities_;              // the priorities they were chosen under
  std::vector<double> targets_;                       // update_from_history's, per table
};

// SAN-RL with one value per goal: the same network, selection and on-policy update, but each
// Q_g(s, x) learns from goal g's reward component alone, and the value activation is
// ω Σ_g (p_g / Σp) Q_g(s, x) under the current priorities. Trained at one set of
// priorities, its values then weigh the goals as any other priorities do.
class SanRlVectorLearner : public SanRlLearner {
 public:
  SanRlVectorLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);

  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::san_rl_vector; }

 protected:
  // Q_g(s,x) ← Q_g(s,x) + α(γ^i r_g − Q_g(s,x)) for every goal g.
  void learn(double reward, std::span<const double> components) override;
  // Σ_g (p_g / Σp) Q_g(s, ·) (equal weights when Σp = 0).
  [[nodiscard]] std::span<const double> value_row(const State& s, std::span<const double> truths,
                                                  std::span<const double> priorities,
                                                  std::vector<double>& scratch) const override;
};

// Reward-consistent reconfiguration. Per-goal values, estimated soundly (γ = 1, first visit,
// visit-aware steps: each Q_g(s, x) is the mean reward component of the episodes that took x
// in s); the current priorities weigh the values, Σ_g (p_g / Σp) Q_g(s, x): the value of x
// in s under the reward those priorities define. The network spreads at the current
// priorities too, or, with hold_goals (off by default), at the network file's, the ones it
// was trained at, so that the priorities then reach the choice through the values only.
// Where every module in play is known (tried `trust` times), the best-valued one is chosen
// over the network's choice;
// before learning, and in states not yet tried, the network decides, goal-directed as ever.
// So a priority nudged by 0.1 moves the choice only where the reward says it should.
class SanRlConsistentLearner final : public SanRlVectorLearner {
 public:
  SanRlConsistentLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);
  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::san_rl_consistent; }

 protected:
  [[nodiscard]] std::vector<double> goal_priorities(std::vector<double> current) const override {
    return params_.hold_goals ? network().default_priorities() : current;
  }
  void review(const State& s, std::span<const double> values, const std::vector<std::uint32_t>& executable,
              Decision& d) const override;
  void on_update(const State& s, std::size_t x, double step, std::span<const double> targets) override;

 public:
  // The second moments E[G_g G_h] of each pair's per-goal returns, g ≤ h, row-major over the
  // upper triangle (G(G+1)/2 tables): with the means they give the spread of a return under
  // any priorities, Var(Σ w_g G_g) = Σ w_g w_h (E[G_g G_h] − Q_g Q_h).
  [[nodiscard]] std::span<const QTable> moments() const { return moments_; }
  [[nodiscard]] std::span<QTable> moments() { return moments_; }
  // The standard error of x's value in s under the reward weights w.
  [[nodiscard]] double standard_error(const State& s, std::size_t x, std::span<const double> w) const;

 private:
  std::vector<QTable> moments_;
};

class QLearner final : public Learner {
 public:
  QLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);

  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::q_learning; }
  void begin_episode(std::uint64_t episode_seed, EpisodeMode mode) override;
  // ε-greedy over all modules, executable or not; updates the previous pair one step.
  std::optional<Decision> decide(const State& s) override;
  // The terminal transition: its target is the episode reward alone.
  void end_episode(double reward, std::span<const double> components) override;
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const State& s) const override;
  [[nodiscard]] std::span<const double> activation() const override { return last_row_; }
  void discard_episode() override;

 private:
  std::size_t argmax(std::span<const double> row, Rng& rng) const;
  void update(const State& s, std::size_t x, double target);

  std::optional<std::pair<State, std::size_t>> previous_;
  double previous_accrued_ = 0;  // the combined reward accrued at the previous decision (reward_to_go)
  std::vector<double> last_row_;
  // The values and visits this episode changed, as they were before it (for a cancel).
  struct Undo {
    State state;
    std::size_t module;
    double q, visits;
    bool q_row, visits_row;  // whether the rows were there
  };
  std::vector<Undo> undo_;
};

std::unique_ptr<Learner> make_learner(LearnerKind kind, std::shared_ptr<const SpreadingNetwork> network,
                                      LearnerParams params, std::uint64_t seed);

// A learner of the same kind, parameters and network with a copy of l's values (every value
// table, the visit counts, san-rl-consistent's moments) and its current priorities: what a
// test episode reads. Deciding mutates a learner (activations, history, held choices, its
// random stream), so each of the workers that share a test run decides with its own copy;
// a test episode changes no value, so every copy decides as l itself would.
std::unique_ptr<Learner> clone_values(const Learner& l);

}  // namespace sanrl::agent
