#pragma once
// What the episode loop runs: a policy over a network. It decides in each state under the
// current goal priorities; a learner (agent/learner.hpp) is a policy that also learns from
// its episodes, a scripted policy (the paper's fixed policies of Figure 5, the office's
// errand orders, a study's references) only decides.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <vector>

#include "agent/result.hpp"
#include "agent/spreading.hpp"

namespace sanrl::agent {

enum class EpisodeMode { train, test };  // test: greedy (ε = 0) and no update

struct Decision {
  std::size_t module = 0;
  bool explored = false;
  bool executable = true;  // false only for Q-learning, which may pick any module
  std::size_t cycles = 0;  // spreading cycles it took (0 for Q-learning)
  std::optional<double> threshold;  // θ when the module was selected (SAN-RL only)
  bool fallback = false;   // no module reached θ: the most active executable one was taken
  bool overruled = false;  // san-rl-consistent: the values overruled the network's choice
};

class Policy {
 public:
  explicit Policy(std::shared_ptr<const SpreadingNetwork> network);
  virtual ~Policy() = default;
  Policy(const Policy&) = delete;
  Policy& operator=(const Policy&) = delete;

  [[nodiscard]] const Network& network() const { return net_->network(); }
  [[nodiscard]] const std::shared_ptr<const SpreadingNetwork>& spreading_network() const { return net_; }

  // The current goal priorities, by goal index; the next decision uses them, and the
  // episode's reward is combined under them. Safe to call from another thread while an
  // episode runs (the daemon changes priorities mid-run).
  [[nodiscard]] std::vector<double> priorities() const;
  std::optional<Error> set_priorities(std::vector<double> priorities);

  // A new episode: its randomness reseeded, history cleared.
  virtual void begin_episode(std::uint64_t /*episode_seed*/, EpisodeMode /*mode*/) {}
  // The reward components accrued so far (by goal index), told before each decision.
  virtual void note_accrued(std::span<const double> /*accrued*/) {}
  // A network with continuous conditions: the truths of its conditions at this decision, told
  // before it; decide's state is their discretised state (docs/algorithm.md §6). The network
  // learners spread with them; the value tables and scripted policies use the state.
  void note_truths(std::span<const double> truths) { truths_.assign(truths.begin(), truths.end()); }
  // A decision in state s; nullopt when nothing can be chosen.
  virtual std::optional<Decision> decide(const State& s) = 0;
  // The episode's reward, combined under the current priorities, and its components by goal
  // index (a learner updates from them in a training episode).
  virtual void end_episode(double /*reward*/, std::span<const double> /*components*/) {}
  // A cancelled episode never happened: what it changed is put back.
  virtual void discard_episode() {}

  // The module chosen greedily (ε = 0, from rest) in s under the current priorities.
  [[nodiscard]] virtual std::optional<std::size_t> greedy_choice(const State& s) const = 0;
  // Every module's activation at the last decision (Q(s,·) for Q-learning; 0 for a script).
  [[nodiscard]] virtual std::span<const double> activation() const = 0;

 protected:
  std::shared_ptr<const SpreadingNetwork> net_;
  std::vector<double> truths_;  // note_truths's; empty for a boolean network

 private:
  mutable std::mutex priorities_mutex_;
  std::vector<double> priorities_;  // guarded by priorities_mutex_
};

// A policy that only decides: in each state its greedy_choice, no spreading, no learning.
class ScriptedPolicy : public Policy {
 public:
  explicit ScriptedPolicy(std::shared_ptr<const SpreadingNetwork> network);
  std::optional<Decision> decide(const State& s) override;
  [[nodiscard]] std::span<const double> activation() const override { return zeros_; }

 private:
  std::vector<double> zeros_;
};

}  // namespace sanrl::agent
