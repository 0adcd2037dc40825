#include "agent/learner.hpp"

#include <cmath>
#include <stdexcept>

namespace sanrl::agent {

std::string_view to_string(LearnerKind kind) {
  return kind == LearnerKind::san_rl ? "san-rl" : "q-learning";
}

std::optional<LearnerKind> learner_kind_from_string(std::string_view name) {
  if (name == "san-rl") return LearnerKind::san_rl;
  if (name == "q-learning") return LearnerKind::q_learning;
  return std::nullopt;
}

std::optional<Error> validate(const LearnerParams& p) {
  const std::pair<const char*, double> fields[] = {{"gamma", p.gamma}, {"alpha", p.alpha}, {"epsilon", p.epsilon}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v) || v < 0 || v > 1) return Error{name, "must be a number in [0, 1]"};
  return std::nullopt;
}

Learner::Learner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed)
    : net_(std::move(network)),
      params_(params),
      priorities_(net_->network().default_priorities()),
      q_(net_->module_count()),
      rng_(seed) {
  if (auto e = validate(params_)) throw std::invalid_argument(e->what());
}

std::optional<Error> Learner::set_priorities(std::vector<double> priorities) {
  const auto& goals = network().goals;
  if (priorities.size() != goals.size()) return Error{"priorities", "expected one priority per goal"};
  for (std::size_t g = 0; g < goals.size(); ++g)
    if (auto why = priority_error(priorities[g])) return Error{goals[g].name, *why};
  std::lock_guard lock(priorities_mutex_);
  priorities_ = std::move(priorities);
  return std::nullopt;
}

std::vector<double> Learner::priorities() const {
  std::lock_guard lock(priorities_mutex_);
  return priorities_;
}

void Learner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  rng_.reseed(episode_seed);
  mode_ = mode;
}

// ---- SAN-RL ----

SanRlLearner::SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed)
    : Learner(std::move(network), params, seed), selector_(net_) {}

void SanRlLearner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  Learner::begin_episode(episode_seed, mode);
  selector_.reset();
  history_.clear();
}

std::optional<Decision> SanRlLearner::decide(const State& s) {
  selector_.situate(s, priorities(), q_.row(s));
  const double epsilon = mode_ == EpisodeMode::train ? params_.epsilon : 0.0;
  auto selection = selector_.decide(epsilon, rng_);
  if (!selection) return std::nullopt;
  history_.emplace_back(s, selection->module);
  const auto& alpha = selector_.activation();
  decision_activation_.assign(alpha.data(), alpha.data() + alpha.size());
  decision_activation_[selection->module] = selection->activation;
  return Decision{selection->module, selection->explored, true, selection->cycles, selection->theta};
}

void SanRlLearner::end_episode(double reward) {
  if (mode_ == EpisodeMode::train) {
    const std::size_t n = history_.size();
    for (std::size_t k = 0; k < n; ++k) {
      const auto i = static_cast<double>(n - 1 - k);  // position from the end
      double& q = q_.at(history_[k].first, history_[k].second);
      q += params_.alpha * (std::pow(params_.gamma, i) * reward - q);
    }
  }
  history_.clear();
}

std::optional<std::size_t> SanRlLearner::greedy_choice(const State& s) const {
  ActionSelector from_rest(net_);
  from_rest.situate(s, priorities(), q_.row(s));
  Rng tie_breaker(0);
  auto selection = from_rest.decide(0.0, tie_breaker);
  if (!selection) return std::nullopt;
  return selection->module;
}

// ---- Q-learning ----

QLearner::QLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed)
    : Learner(std::move(network), params, seed), last_row_(net_->module_count(), 0.0) {}

void QLearner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  Learner::begin_episode(episode_seed, mode);
  previous_.reset();
}

std::size_t QLearner::argmax(std::span<const double> row, Rng& rng) const {
  std::size_t best = 0;
  std::uint64_t ties = 1;
  for (std::size_t a = 1; a < row.size(); ++a) {
    if (row[a] > row[best]) {
      best = a;
      ties = 1;
    } else if (row[a] == row[best] && rng.below(++ties) == 0) {
      best = a;
    }
  }
  return best;
}

std::optional<Decision> QLearner::decide(const State& s) {
  const auto row = q_.row(s);
  if (mode_ == EpisodeMode::train && previous_) {
    double max_next = row[0];
    for (double v : row) max_next = std::max(max_next, v);
    double& q = q_.at(previous_->first, previous_->second);
    q += params_.alpha * (params_.gamma * max_next - q);  // r = 0 before the terminal transition
  }
  const auto current = q_.row(s);  // the update above may have changed this very row
  last_row_.assign(current.begin(), current.end());
  Decision d;
  if (mode_ == EpisodeMode::train && rng_.bernoulli(params_.epsilon)) {
    d.module = static_cast<std::size_t>(rng_.below(current.size()));
    d.explored = true;
  } else {
    d.module = argmax(current, rng_);
  }
  d.executable = network().executable(d.module, s);
  previous_ = std::make_pair(s, d.module);
  return d;
}

void QLearner::end_episode(double reward) {
  if (mode_ == EpisodeMode::train && previous_) {
    double& q = q_.at(previous_->first, previous_->second);
    q += params_.alpha * (reward - q);
  }
  previous_.reset();
}

std::optional<std::size_t> QLearner::greedy_choice(const State& s) const {
  Rng tie_breaker(0);
  return argmax(q_.row(s), tie_breaker);
}

std::unique_ptr<Learner> make_learner(LearnerKind kind, std::shared_ptr<const SpreadingNetwork> network,
                                      LearnerParams params, std::uint64_t seed) {
  if (kind == LearnerKind::san_rl) return std::make_unique<SanRlLearner>(std::move(network), params, seed);
  return std::make_unique<QLearner>(std::move(network), params, seed);
}

}  // namespace sanrl::agent
