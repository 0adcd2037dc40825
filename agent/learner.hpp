#pragma once
// The two learners of the paper over one network: SAN-RL (§3, ALGORITHM.md §4) and the
// Q-learning baseline (ALGORITHM.md §5).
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

enum class LearnerKind { san_rl, q_learning };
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
  Learner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);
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

  [[nodiscard]] const QTable& q_table() const { return q_; }
  QTable& q_table() { return q_; }

  // A new episode: its randomness reseeded, history cleared, activations at rest.
  virtual void begin_episode(std::uint64_t episode_seed, EpisodeMode mode);
  // A decision in state s; nullopt when nothing can be chosen.
  virtual std::optional<Decision> decide(const State& s) = 0;
  // The episode's reward; a training episode updates Q.
  virtual void end_episode(double reward) = 0;

  // The module chosen greedily (ε = 0, from rest) in s under the current priorities.
  [[nodiscard]] virtual std::optional<std::size_t> greedy_choice(const State& s) const = 0;

  // Every module's activation at the last decision (Q(s,·) for Q-learning).
  [[nodiscard]] virtual std::span<const double> activation() const = 0;

 protected:
  std::shared_ptr<const SpreadingNetwork> net_;
  LearnerParams params_;
  mutable std::mutex priorities_mutex_;
  std::vector<double> priorities_;  // guarded by priorities_mutex_
  QTable q_;
  Rng rng_;
  EpisodeMode mode_ = EpisodeMode::train;
};

class SanRlLearner final : public Learner {
 public:
  SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);

  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::san_rl; }
  void begin_episode(std::uint64_t episode_seed, EpisodeMode mode) override;
  std::optional<Decision> decide(const State& s) override;
  // Q(s,x) ← Q(s,x) + α(γ^i r − Q(s,x)), i = 0 for the last pair of the history.
  void end_episode(double reward) override;
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const State& s) const override;
  // As the selecting cycle left them, the chosen module's before its reset.
  [[nodiscard]] std::span<const double> activation() const override { return decision_activation_; }
  [[nodiscard]] const std::vector<std::pair<State, std::size_t>>& history() const { return history_; }

 private:
  ActionSelector selector_;
  std::vector<std::pair<State, std::size_t>> history_;
  std::vector<double> decision_activation_;
};

class QLearner final : public Learner {
 public:
  QLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed);

  [[nodiscard]] LearnerKind kind() const override { return LearnerKind::q_learning; }
  void begin_episode(std::uint64_t episode_seed, EpisodeMode mode) override;
  // ε-greedy over all modules, executable or not; updates the previous pair one step.
  std::optional<Decision> decide(const State& s) override;
  // The terminal transition: its target is the episode reward alone.
  void end_episode(double reward) override;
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
