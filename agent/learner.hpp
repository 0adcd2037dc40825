#pragma once
// The two learners of the paper over one network: SAN-RL (§3, ALGORITHM.md §4) and the
// Q-learning baseline (ALGORITHM.md §5); and SAN-RL with one value per goal
// (ALGORITHM.md §7, per-goal value decomposition).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "agent/q_table.hpp"
#include "agent/random.hpp"
#include "agent/result.hpp"
#include "agent/spreading.hpp"

namespace sanrl::agent {

enum class LearnerKind { san_rl, q_learning, san_rl_vector };
std::string_view to_string(LearnerKind kind);
std::optional<LearnerKind> learner_kind_from_string(std::string_view name);

// The paper's settings (§4.2), overridable per agent.
struct LearnerParams {
  double gamma = 0.9;    // discount
  double alpha = 0.1;    // learning rate
  double epsilon = 0.1;  // exploration
};
// Every field in [0, 1]; names the field otherwise.
std::optional<Error> validate(const LearnerParams& params);

enum class EpisodeMode { train, test };  // test: greedy (ε = 0) and no update

struct Decision {
  std::size_t module = 0;
  bool explored = false;
  bool executable = true;  // false only for Q-learning, which may pick any module
  std::size_t cycles = 0;  // spreading cycles it took (0 for Q-learning)
  std::optional<double> threshold;  // θ when the module was selected (SAN-RL only)
};

class Learner {
 public:
  // value_tables: 1, or one per goal for a learner with per-goal values.
  Learner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
          std::size_t value_tables = 1);
  virtual ~Learner() = default;
  Learner(const Learner&) = delete;
  Learner& operator=(const Learner&) = delete;

  [[nodiscard]] virtual LearnerKind kind() const = 0;
  [[nodiscard]] const Network& network() const { return net_->network(); }
  [[nodiscard]] const std::shared_ptr<const SpreadingNetwork>& spreading_network() const { return net_; }
  [[nodiscard]] const LearnerParams& params() const { return params_; }

  // The current goal priorities, by goal index; the next decision uses them. Safe to call
  // from another thread while an episode runs (the daemon changes priorities mid-run).
  [[nodiscard]] std::vector<double> priorities() const;
  std::optional<Error> set_priorities(std::vector<double> priorities);

  // The learned values: one table Q(s, x), or for a learner with per-goal values one table
  // Q_g(s, x) per goal, by goal index. q_table() is the first.
  [[nodiscard]] bool per_goal_values() const { return kind() == LearnerKind::san_rl_vector; }
  [[nodiscard]] std::span<const QTable> q_tables() const { return q_; }
  [[nodiscard]] std::span<QTable> q_tables() { return q_; }
  [[nodiscard]] const QTable& q_table() const { return q_.front(); }
  QTable& q_table() { return q_.front(); }

  // A new episode: its randomness reseeded, history cleared, activations at rest.
  virtual void begin_episode(std::uint64_t episode_seed, EpisodeMode mode);
  // A decision in state s; nullopt when nothing can be chosen.
  virtual std::optional<Decision> decide(const State& s) = 0;
  // The episode's reward, combined under the current priorities, and its components by goal
  // index; a training episode updates Q.
  virtual void end_episode(double reward, std::span<const double> components) = 0;

  // The module chosen greedily (ε = 0, from rest) in s under the current priorities.
  [[nodiscard]] virtual std::optional<std::size_t> greedy_choice(const State& s) const = 0;

  // Every module's activation at the last decision (Q(s,·) for Q-learning).
  [[nodiscard]] virtual std::span<const double> activation() const = 0;

 protected:
  std::shared_ptr<const SpreadingNetwork> net_;
  LearnerParams params_;
  mutable std::mutex priorities_mutex_;
  std::vector<double> priorities_;  // guarded by priorities_mutex_
  std::vector<QTable> q_;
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

 protected:
  // For a learner with more value tables than one.
  SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
               std::size_t value_tables);
  // The value Q(s,·) that enters the activation as ω Q(s, x) (§3.2), under the priorities.
  [[nodiscard]] virtual std::span<const double> value_row(const State& s, std::span<const double> priorities,
                                                          std::vector<double>& scratch) const;
  // The update at the end of a training episode.
  virtual void learn(double reward, std::span<const double> components);
  // The on-policy update of one table from the history, towards γ^i r.
  void update_from_history(QTable& table, double reward);

 private:
  ActionSelector selector_;
  std::vector<std::pair<State, std::size_t>> history_;
  std::vector<double> decision_activation_;
  std::vector<double> value_scratch_;
};

// SAN-RL with one value per goal: the same network, selection and on-policy update, but each
// Q_g(s, x) learns from goal g's reward component alone, and the value activation is
// ω Σ_g (p_g / Σp) Q_g(s, x) under the current priorities. Trained at one set of
// priorities, its values then weigh the goals as any other priorities do.
class SanRlVectorLearner final : public SanRlLearner {
 public:
  SanRlVectorLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);

  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::san_rl_vector; }

 protected:
  // Q_g(s,x) ← Q_g(s,x) + α(γ^i r_g − Q_g(s,x)) for every goal g.
  void learn(double reward, std::span<const double> components) override;
  // Σ_g (p_g / Σp) Q_g(s, ·) (equal weights when Σp = 0).
  [[nodiscard]] std::span<const double> value_row(const State& s, std::span<const double> priorities,
                                                  std::vector<double>& scratch) const override;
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

 private:
  std::size_t argmax(std::span<const double> row, Rng& rng) const;

  std::optional<std::pair<State, std::size_t>> previous_;
  std::vector<double> last_row_;
};

std::unique_ptr<Learner> make_learner(LearnerKind kind, std::shared_ptr<const SpreadingNetwork> network,
                                      LearnerParams params, std::uint64_t seed);

}  // namespace sanrl::agent
