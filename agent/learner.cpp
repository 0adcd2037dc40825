#include "agent/learner.hpp"

#include <cmath>
#include <stdexcept>

#include "agent/world.hpp"

namespace sanrl::agent {

std::string_view to_string(LearnerKind kind) {
  switch (kind) {
    case LearnerKind::san_rl: return "san-rl";
    case LearnerKind::san_rl_vector: return "san-rl-vector";
    case LearnerKind::q_learning: break;
  }
  return "q-learning";
}

std::optional<LearnerKind> learner_kind_from_string(std::string_view name) {
  if (name == "san-rl") return LearnerKind::san_rl;
  if (name == "san-rl-vector") return LearnerKind::san_rl_vector;
  if (name == "q-learning") return LearnerKind::q_learning;
  return std::nullopt;
}

std::optional<Error> validate(const LearnerParams& p) {
  const std::pair<const char*, double> fields[] = {{"gamma", p.gamma}, {"alpha", p.alpha}, {"epsilon", p.epsilon}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v) || v < 0 || v > 1) return Error{name, "must be a number in [0, 1]"};
  return std::nullopt;
}

Learner::Learner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
                 std::size_t value_tables)
    : net_(std::move(network)),
      params_(params),
      priorities_(net_->network().default_priorities()),
      q_(std::max<std::size_t>(value_tables, 1), QTable(net_->module_count())),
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
    : SanRlLearner(std::move(network), params, seed, 1) {}

SanRlLearner::SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
                           std::size_t value_tables)
    : Learner(std::move(network), params, seed, value_tables), selector_(net_) {}

std::span<const double> SanRlLearner::value_row(const State& s, std::span<const double>, std::vector<double>&) const {
  return q_.front().row(s);
}

void SanRlLearner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  Learner::begin_episode(episode_seed, mode);
  selector_.reset();
  history_.clear();
}

std::optional<Decision> SanRlLearner::decide(const State& s) {
  const auto w = priorities();
  selector_.situate(s, w, value_row(s, w, value_scratch_));
  const double epsilon = mode_ == EpisodeMode::train ? params_.epsilon : 0.0;
  auto selection = selector_.decide(epsilon, rng_);
  if (!selection) return std::nullopt;
  history_.emplace_back(s, selection->module);
  const auto& alpha = selector_.activation();
  decision_activation_.assign(alpha.data(), alpha.data() + alpha.size());
  decision_activation_[selection->module] = selection->activation;
  return Decision{selection->module, selection->explored, true, selection->cycles, selection->theta};
}

void SanRlLearner::update_from_history(QTable& table, double reward) {
  const std::size_t n = history_.size();
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<double>(n - 1 - k);  // position from the end
    double& q = table.at(history_[k].first, history_[k].second);
    q += params_.alpha * (std::pow(params_.gamma, i) * reward - q);
  }
}

void SanRlLearner::learn(double reward, std::span<const double>) { update_from_history(q_.front(), reward); }

void SanRlLearner::end_episode(double reward, std::span<const double> components) {
  if (mode_ == EpisodeMode::train) learn(reward, components);
  history_.clear();
}

std::optional<std::size_t> SanRlLearner::greedy_choice(const State& s) const {
  ActionSelector from_rest(net_);
  const auto w = priorities();
  std::vector<double> scratch;
  from_rest.situate(s, w, value_row(s, w, scratch));
  Rng tie_breaker(0);
  auto selection = from_rest.decide(0.0, tie_breaker);
  if (!selection) return std::nullopt;
  return selection->module;
}

// ---- SAN-RL with per-goal values ----

SanRlVectorLearner::SanRlVectorLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params,
                                       std::uint64_t seed)
    : SanRlLearner(network, params, seed, network->network().goals.size()) {}

void SanRlVectorLearner::learn(double, std::span<const double> components) {
  // One component per goal (a network without goals has one table and no component).
  if (components.size() > q_.size()) throw std::invalid_argument("san-rl-vector: expected one reward component per goal");
  for (std::size_t g = 0; g < components.size(); ++g) update_from_history(q_[g], components[g]);
}

std::span<const double> SanRlVectorLearner::value_row(const State& s, std::span<const double> priorities,
                                                      std::vector<double>& scratch) const {
  // scratch: the modules' combined values, then the goals' weights (no allocation once sized).
  const std::size_t n = net_->module_count();
  scratch.assign(n + q_.size(), 0.0);
  const std::span<double> weight(scratch.data() + n, q_.size());
  reward_weights(priorities, weight);
  for (std::size_t g = 0; g < q_.size(); ++g) {
    const auto row = q_[g].row(s);
    for (std::size_t x = 0; x < n; ++x) scratch[x] += weight[g] * row[x];
  }
  return {scratch.data(), n};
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
  QTable& table = q_table();
  const auto row = table.row(s);
  if (mode_ == EpisodeMode::train && previous_) {
    double max_next = row[0];
    for (double v : row) max_next = std::max(max_next, v);
    double& q = table.at(previous_->first, previous_->second);
    q += params_.alpha * (params_.gamma * max_next - q);  // r = 0 before the terminal transition
  }
  const auto current = table.row(s);  // the update above may have changed this very row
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

void QLearner::end_episode(double reward, std::span<const double>) {
  if (mode_ == EpisodeMode::train && previous_) {
    double& q = q_table().at(previous_->first, previous_->second);
    q += params_.alpha * (reward - q);
  }
  previous_.reset();
}

std::optional<std::size_t> QLearner::greedy_choice(const State& s) const {
  Rng tie_breaker(0);
  return argmax(q_table().row(s), tie_breaker);
}

std::unique_ptr<Learner> make_learner(LearnerKind kind, std::shared_ptr<const SpreadingNetwork> network,
                                      LearnerParams params, std::uint64_t seed) {
  if (kind == LearnerKind::san_rl) return std::make_unique<SanRlLearner>(std::move(network), params, seed);
  if (kind == LearnerKind::san_rl_vector)
    return std::make_unique<SanRlVectorLearner>(std::move(network), params, seed);
  return std::make_unique<QLearner>(std::move(network), params, seed);
}

}  // namespace sanrl::agent
