#include "agent/learner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "agent/world.hpp"

namespace sanrl::agent {

std::string_view to_string(LearnerKind kind) {
  switch (kind) {
    case LearnerKind::san_rl: return "san-rl";
    case LearnerKind::san_rl_vector: return "san-rl-vector";
    case LearnerKind::san_rl_consistent: return "san-rl-consistent";
    case LearnerKind::q_learning: break;
  }
  return "q-learning";
}

std::optional<LearnerKind> learner_kind_from_string(std::string_view name) {
  if (name == "san-rl") return LearnerKind::san_rl;
  if (name == "san-rl-vector") return LearnerKind::san_rl_vector;
  if (name == "san-rl-consistent") return LearnerKind::san_rl_consistent;
  if (name == "q-learning") return LearnerKind::q_learning;
  return std::nullopt;
}

std::string_view to_string(ValueKind kind) { return kind == ValueKind::linear ? "linear" : "table"; }

std::optional<ValueKind> value_kind_from_string(std::string_view name) {
  if (name == "table") return ValueKind::table;
  if (name == "linear") return ValueKind::linear;
  return std::nullopt;
}

std::span<const LearnerParamField> learner_param_fields() {
  using P = LearnerParams;
  constexpr auto bit = [](LearnerKind k) { return 1U << static_cast<unsigned>(k); };
  constexpr unsigned all = ~0U, q = bit(LearnerKind::q_learning), consistent = bit(LearnerKind::san_rl_consistent),
                     san = bit(LearnerKind::san_rl) | bit(LearnerKind::san_rl_vector) | consistent;
  static const LearnerParamField fields[] = {
      {"gamma", &P::gamma, nullptr, all},
      {"alpha", &P::alpha, nullptr, all},
      {"epsilon", &P::epsilon, nullptr, all},
      {"alpha_min", &P::alpha_min, nullptr, all},
      {"trust", &P::trust, nullptr, consistent},
      {"margin", &P::margin, nullptr, consistent},
      {"confidence", &P::confidence, nullptr, consistent},
      {"first_visit", nullptr, &P::first_visit, san},
      {"centre", nullptr, &P::centre, san},
      {"fallback", nullptr, &P::fallback, san},
      {"executable_max", nullptr, &P::executable_max, q},
      {"hold_goals", nullptr, &P::hold_goals, consistent},
      {"reward_to_go", nullptr, &P::reward_to_go, all},
      {"hold_choice", nullptr, &P::hold_choice, san},
      {"balanced_exploration", nullptr, &P::balanced_exploration, san},
      {"values", nullptr, nullptr, bit(LearnerKind::san_rl) | bit(LearnerKind::san_rl_vector),
       [](const P& p) { return to_string(p.values); },
       [](P& p, std::string_view name) {
         const auto kind = value_kind_from_string(name);
         if (kind) p.values = *kind;
         return kind.has_value();
       },
       "\"table\" or \"linear\""}};
  return fields;
}

std::optional<Error> validate(const LearnerParams& p) {
  const std::pair<const char*, double> fields[] = {
      {"gamma", p.gamma}, {"alpha", p.alpha}, {"epsilon", p.epsilon}, {"alpha_min", p.alpha_min}};
  for (const auto& [name, v] : fields)
    if (!std::isfinite(v) || v < 0 || v > 1) return Error{name, "must be a number in [0, 1]"};
  if (!std::isfinite(p.trust) || p.trust < 0 || p.trust > 1e6) return Error{"trust", "must be a number in [0, 1000000]"};
  if (!std::isfinite(p.margin) || p.margin < 0 || p.margin > 1) return Error{"margin", "must be a number in [0, 1]"};
  if (!std::isfinite(p.confidence) || p.confidence < 0 || p.confidence > 10)
    return Error{"confidence", "must be a number in [0, 10]"};
  return std::nullopt;
}

LearnerParams default_params(LearnerKind kind) {
  LearnerParams p;
  if (kind == LearnerKind::san_rl_consistent) {
    p.gamma = 1;
    p.first_visit = true;
    p.alpha_min = 0.05;
    p.centre = true;
    p.fallback = true;
    p.trust = 3;
    p.reward_to_go = true;
    p.hold_choice = true;
    p.confidence = 2;
    p.balanced_exploration = true;
    // A choice held for the episode explores once per state, not once per decision: twice the
    // paper's rate keeps the less-chosen modules known (measured on jobs: total regret 0.066
    // at 0.1, 0.045 at 0.2; the tests are greedy either way).
    p.epsilon = 0.2;
  }
  return p;
}

Learner::Learner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
                 std::size_t value_tables)
    : Policy(std::move(network)),
      params_(params),
      q_(std::max<std::size_t>(value_tables, 1), QTable(net_->module_count())),
      visits_(net_->module_count()),
      rng_(seed) {
  if (auto e = validate(params_)) throw std::invalid_argument(e->what());
  if (linear()) linear_.assign(q_.size(), LinearValues(net_->module_count(), net_->network().conditions.size()));
}

void Learner::features_of(const State& s, std::span<const double> truths, Eigen::VectorXd& phi) const {
  if (truths.size() == s.size()) {
    linear_.front().features_of(truths, phi);
    return;
  }
  linear_.front().features_of(truths_of(s), phi);
}

std::span<const double> Learner::linear_row(const State& s, std::span<const double> truths,
                                            std::span<const double> weights, std::vector<double>& scratch) const {
  Eigen::VectorXd phi;
  features_of(s, truths, phi);
  scratch.assign(net_->module_count(), 0.0);
  for (std::size_t t = 0; t < linear_.size() && t < weights.size(); ++t) linear_[t].add_row(phi, weights[t], scratch);
  return scratch;
}

std::vector<double> Learner::values_at(std::span<const double> truths) const {
  State s(network().conditions.size());
  discretise(truths, s);
  // One table's weight 1, or each goal's p_g / Σp.
  std::vector<double> weights(q_.size(), 1.0);
  if (per_goal_values() && !network().goals.empty()) reward_weights(priorities(), weights);
  std::vector<double> out(net_->module_count(), 0.0);
  if (linear()) {
    linear_row(s, truths, weights, out);
    return out;
  }
  for (std::size_t t = 0; t < q_.size(); ++t) {
    const auto row = q_[t].row(s);
    for (std::size_t x = 0; x < out.size(); ++x) out[x] += weights[t] * row[x];
  }
  return out;
}

void Learner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  rng_.reseed(episode_seed);
  mode_ = mode;
  touched_.clear();
}

double Learner::step(const State& s, std::size_t x) {
  double& n = visits_.at(s, x);
  n += 1;
  if (std::find(touched_.begin(), touched_.end(), Touched{s, x}) == touched_.end()) touched_.push_back({s, x});
  return params_.alpha_min > 0 ? std::max(1.0 / n, params_.alpha_min) : params_.alpha;
}

// ---- SAN-RL ----

SanRlLearner::SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed)
    : SanRlLearner(std::move(network), params, seed, 1) {}

SanRlLearner::SanRlLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params, std::uint64_t seed,
                           std::size_t value_tables)
    : Learner(std::move(network), params, seed, value_tables), selector_(net_) {}

std::span<const double> SanRlLearner::value_row(const State& s, std::span<const double> truths,
                                                std::span<const double>, std::vector<double>& scratch) const {
  if (linear()) {
    const double one = 1.0;
    return linear_row(s, truths, std::span<const double>(&one, 1), scratch);
  }
  return q_.front().row(s);
}

std::span<const double> SanRlLearner::value_input(const State& s, std::span<const double> values,
                                                  std::vector<double>& scratch) const {
  if (!params_.centre) return values;
  const auto& net = network();
  const auto visited = visits_.row(s);
  double sum = 0;
  std::size_t tried = 0;
  for (std::size_t x = 0; x < values.size(); ++x)
    if (visited[x] > 0 && net.executable(x, s)) {
      sum += values[x];
      ++tried;
    }
  const double mean = tried ? sum / static_cast<double>(tried) : 0.0;
  scratch.assign(values.size(), 0.0);
  for (std::size_t x = 0; x < values.size(); ++x)
    if (visited[x] > 0 && net.executable(x, s)) scratch[x] = values[x] - mean;
  return scratch;
}

void SanRlLearner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  Learner::begin_episode(episode_seed, mode);
  selector_.reset();
  history_.clear();
  history_accrued_.clear();
  history_truths_.clear();
  held_.clear();
  held_priorities_.clear();
}

std::optional<Decision> SanRlLearner::choose(ActionSelector& selector, const State& s, double epsilon, Rng& rng,
                                             std::vector<double>& values_scratch, std::vector<double>& input_scratch,
                                             std::optional<std::size_t> held, std::span<const double> truths) const {
  const auto w = priorities();
  const auto values = value_row(s, truths, w, values_scratch);
  if (truths.empty()) {
    selector.situate(s, goal_priorities(w), value_input(s, values, input_scratch));
  } else {
    selector.situate_truths(truths, goal_priorities(w), value_input(s, values, input_scratch));
    // The discretised state's executability is not the gate's (two preconditions at 0.6 hold
    // in it, and their product 0.36 is below 0.5): a held module the gate refuses is not run.
    if (held && !selector.executable(*held)) held.reset();
  }
  // A plain index from here: GCC 12 at -O1 takes the optional's payload for uninitialised.
  constexpr auto none = std::numeric_limits<std::size_t>::max();
  const std::size_t kept = held.value_or(none);
  auto selection = selector.decide(epsilon, rng, params_.fallback);
  if (!selection) {
    if (kept != none) return Decision{kept, false, true, 0, std::nullopt, false, false};
    return std::nullopt;
  }
  Decision d{selection->module, selection->explored, true, selection->cycles, selection->theta, selection->fallback, false};
  if (kept != none) {
    d.module = kept;
    d.explored = false;
    d.fallback = false;
  } else if (!d.explored) {
    review(s, values, selector.executable_modules(), d);
  } else if (params_.balanced_exploration) {
    // The executable module tried least (the first of equals after a random start).
    const auto& executable = selector.executable_modules();
    const auto visited = visits_.row(s);
    const auto start = rng.below(executable.size());
    for (std::size_t i = 0; i < executable.size(); ++i) {
      const auto x = executable[(start + i) % executable.size()];
      if (i == 0 || visited[x] < visited[d.module]) d.module = x;
    }
  }
  // The module that runs is the one whose activation goes back to 0.
  if (d.module != selection->module) selector.override_choice(selection->module, selection->activation, d.module);
  return d;
}

std::optional<Decision> SanRlLearner::decide(const State& s) {
  std::optional<std::size_t> held;
  if (params_.hold_choice) {
    // A priority change mid-episode is a new task: the choices are made afresh.
    if (auto w = priorities(); w != held_priorities_) {
      held_.clear();
      held_priorities_ = std::move(w);
    }
    const auto it = std::find_if(held_.begin(), held_.end(), [&](const auto& h) { return h.first == s; });
    if (it != held_.end()) held = it->second;  // executable: executability is the state's
  }
  const double epsilon = mode_ == EpisodeMode::train && !held ? params_.epsilon : 0.0;
  // Truths of another network's size are not this episode's: the state alone decides.
  const auto truths = truths_.size() == s.size() ? std::span<const double>(truths_) : std::span<const double>{};
  auto d = choose(selector_, s, epsilon, rng_, value_scratch_, input_scratch_, held, truths);
  if (!d) return std::nullopt;
  if (params_.hold_choice && !held) held_.emplace_back(s, d->module);
  history_.emplace_back(s, d->module);
  if (params_.reward_to_go) history_accrued_.push_back(accrued_);
  if (linear()) history_truths_.emplace_back(truths.begin(), truths.end());
  // As the selecting cycle left them, the chosen module's before its reset.
  const auto& alpha = selector_.activation();
  decision_activation_.assign(alpha.data(), alpha.data() + alpha.size());
  decision_activation_[d->module] = selector_.chosen_activation();
  return d;
}

void SanRlLearner::update_from_history(std::span<const double> rewards,
                                       const std::function<double(std::size_t, std::size_t)>& accrued) {
  const std::size_t n = history_.size();
  Eigen::VectorXd phi;
  for (std::size_t k = 0; k < n; ++k) {
    const auto& [s, x] = history_[k];
    if (params_.first_visit) {
      bool earlier = false;
      for (std::size_t j = 0; j < k && !earlier; ++j) earlier = history_[j].second == x && history_[j].first == s;
      if (earlier) continue;
    }
    const double discount = std::pow(params_.gamma, static_cast<double>(n - 1 - k));  // i: position from the end
    const double a = step(s, x);
    if (linear()) features_of(s, k < history_truths_.size() ? std::span<const double>(history_truths_[k]) : std::span<const double>{}, phi);
    targets_.assign(std::min(rewards.size(), q_.size()), 0.0);
    for (std::size_t t = 0; t < targets_.size(); ++t) {
      const double target = rewards[t] - (params_.reward_to_go && k < history_accrued_.size() ? accrued(k, t) : 0.0);
      targets_[t] = discount * target;
      if (linear()) {
        linear_[t].update(x, phi, targets_[t], a);
      } else {
        double& q = q_[t].at(s, x);
        q += a * (targets_[t] - q);
      }
    }
    on_update(s, x, a, targets_);
  }
}

void SanRlLearner::learn(double reward, std::span<const double>) {
  // One table of the combined reward: what had accrued is combined the same way.
  const auto w = priorities();
  update_from_history(std::span<const double>(&reward, 1),
                      [&](std::size_t k, std::size_t) { return combine_reward(history_accrued_[k], w); });
}

void SanRlLearner::end_episode(double reward, std::span<const double> components) {
  if (mode_ == EpisodeMode::train) learn(reward, components);
  history_.clear();
  history_accrued_.clear();
  history_truths_.clear();
}

std::optional<std::size_t> SanRlLearner::greedy_choice(const State& s) const {
  ActionSelector from_rest(net_);
  Rng tie_breaker(0);
  std::vector<double> values, input;
  auto d = choose(from_rest, s, 0.0, tie_breaker, values, input);
  if (!d) return std::nullopt;
  return d->module;
}

std::optional<std::size_t> SanRlLearner::greedy_choice_at(std::span<const double> truths) const {
  State s(network().conditions.size());
  if (truths.size() != s.size()) throw std::invalid_argument("greedy_choice_at: expected a truth per condition");
  discretise(truths, s);
  if (!network().continuous()) return greedy_choice(s);
  ActionSelector from_rest(net_);
  Rng tie_breaker(0);
  std::vector<double> values, input;
  auto d = choose(from_rest, s, 0.0, tie_breaker, values, input, std::nullopt, truths);
  if (!d) return std::nullopt;
  return d->module;
}

// ---- SAN-RL with per-goal values ----

SanRlVectorLearner::SanRlVectorLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params,
                                       std::uint64_t seed)
    : SanRlLearner(network, params, seed, network->network().goals.size()) {}

void SanRlVectorLearner::learn(double, std::span<const double> components) {
  // One component per goal (a network without goals has one table and no component).
  if (components.size() > q_.size()) throw std::invalid_argument("san-rl-vector: expected one reward component per goal");
  if (!components.empty())
    update_from_history(components, [&](std::size_t k, std::size_t g) {
      return g < history_accrued_[k].size() ? history_accrued_[k][g] : 0.0;
    });
}

// ---- SAN-RL with reward-consistent reconfiguration ----

SanRlConsistentLearner::SanRlConsistentLearner(std::shared_ptr<const SpreadingNetwork> network, LearnerParams params,
                                               std::uint64_t seed)
    : SanRlVectorLearner(std::move(network), params, seed) {
  // Its trust and confidence count each state's returns: its values are a table.
  if (linear()) throw std::invalid_argument("values: san-rl-consistent's values are a table");
  const std::size_t goals = q_.size();
  moments_.assign(goals * (goals + 1) / 2, QTable(net_->module_count()));
}

void SanRlConsistentLearner::review(const State& s, std::span<const double> values,
                                    const std::vector<std::uint32_t>& executable, Decision& d) const {
  // The network's choice, untried, leads (it is how the agent learns what it is worth); once
  // it is known, a known module the reward rates higher in s, by more than the margin and the
  // values' own uncertainty, is chosen instead.
  const auto visited = visits_.row(s);
  const double trust = std::max(params_.trust, 1.0);  // a module never tried is never known
  if (visited[d.module] < trust) return;
  std::optional<std::size_t> best;
  for (const auto x : executable)
    if (visited[x] >= trust && (!best || values[x] > values[*best])) best = x;
  if (!best || *best == d.module) return;
  double bar = params_.margin;
  if (params_.confidence > 0) {
    std::vector<double> w(q_.size());
    reward_weights(priorities(), w);
    const double se_best = standard_error(s, *best, w), se_chosen = standard_error(s, d.module, w);
    bar += params_.confidence * std::sqrt(se_best * se_best + se_chosen * se_chosen);
  }
  if (values[*best] > values[d.module] + bar) {
    d.module = *best;
    d.overruled = true;
  }
}

void SanRlConsistentLearner::on_update(const State& s, std::size_t x, double a, std::span<const double> targets) {
  const std::size_t goals = q_.size();
  if (moments_.empty()) moments_.assign(goals * (goals + 1) / 2, QTable(net_->module_count()));
  std::size_t i = 0;
  for (std::size_t g = 0; g < goals; ++g)
    for (std::size_t h = g; h < goals; ++h, ++i) {
      const double product = g < targets.size() && h < targets.size() ? targets[g] * targets[h] : 0.0;
      double& m = moments_[i].at(s, x);
      m += a * (product - m);
    }
}

double SanRlConsistentLearner::standard_error(const State& s, std::size_t x, std::span<const double> w) const {
  const double n = visits_.value(s, x);
  if (n <= 0 || moments_.empty()) return 0;
  const std::size_t goals = q_.size();
  double variance = 0;
  std::size_t i = 0;
  for (std::size_t g = 0; g < goals; ++g)
    for (std::size_t h = g; h < goals; ++h, ++i) {
      const double covariance = moments_[i].value(s, x) - q_[g].value(s, x) * q_[h].value(s, x);
      variance += (g == h ? 1.0 : 2.0) * w[g] * w[h] * covariance;
    }
  // A running mean of n returns has variance σ²/n; an exponential average with step α (the
  // floor alpha_min, or alpha itself without visit-aware steps), σ² α / (2 − α).
  const double a = params_.alpha_min > 0 ? params_.alpha_min : params_.alpha;
  const double factor = params_.alpha_min > 0 ? std::max(1.0 / n, a / (2 - a)) : a / (2 - a);
  return std::sqrt(std::max(variance, 0.0) * factor);
}

std::span<const double> SanRlVectorLearner::value_row(const State& s, std::span<const double> truths,
                                                      std::span<const double> priorities,
                                                      std::vector<double>& scratch) const {
  if (linear()) {
    std::vector<double> weight(q_.size());
    reward_weights(priorities, weight);
    return linear_row(s, truths, weight, scratch);
  }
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
    : Learner(std::move(network), params, seed), last_row_(net_->module_count(), 0.0) {
  if (linear()) throw std::invalid_argument("values: q-learning's values are a table");
}

void QLearner::begin_episode(std::uint64_t episode_seed, EpisodeMode mode) {
  Learner::begin_episode(episode_seed, mode);
  previous_.reset();
  previous_accrued_ = 0;
  undo_.clear();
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

void QLearner::update(const State& s, std::size_t x, double target) {
  // Before its first change this episode, the pair as it was, for a cancel.
  if (std::find(touched_.begin(), touched_.end(), Touched{s, x}) == touched_.end())
    undo_.push_back({s, x, q_table().value(s, x), visits_.value(s, x), q_table().has(s), visits_.has(s)});
  double& q = q_table().at(s, x);
  q += step(s, x) * (target - q);
}

std::optional<Decision> QLearner::decide(const State& s) {
  QTable& table = q_table();
  const auto row = table.row(s);
  if (mode_ == EpisodeMode::train && previous_) {
    // The bootstrap maximum, over the modules that can run in s with executable_max.
    std::optional<double> max_next;
    for (std::size_t x = 0; x < row.size(); ++x)
      if (!params_.executable_max || network().executable(x, s)) max_next = max_next ? std::max(*max_next, row[x]) : row[x];
    // r = 0 before the end, or with reward_to_go what accrued since the previous decision.
    const double r = params_.reward_to_go ? combine_reward(accrued_, priorities()) - previous_accrued_ : 0.0;
    update(previous_->first, previous_->second, r + params_.gamma * max_next.value_or(0.0));
  }
  if (params_.reward_to_go) previous_accrued_ = combine_reward(accrued_, priorities());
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
  if (mode_ == EpisodeMode::train && previous_)
    update(previous_->first, previous_->second, params_.reward_to_go ? reward - previous_accrued_ : reward);
  previous_.reset();
  previous_accrued_ = 0;
  undo_.clear();
}

void QLearner::discard_episode() {
  for (auto it = undo_.rbegin(); it != undo_.rend(); ++it) {
    if (it->q_row) q_table().at(it->state, it->module) = it->q;
    else q_table().erase(it->state);
    if (it->visits_row) visits_.at(it->state, it->module) = it->visits;
    else visits_.erase(it->state);
  }
  undo_.clear();
  touched_.clear();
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
  if (kind == LearnerKind::san_rl_consistent)
    return std::make_unique<SanRlConsistentLearner>(std::move(network), params, seed);
  return std::make_unique<QLearner>(std::move(network), params, seed);
}

std::unique_ptr<Learner> clone_values(const Learner& l) {
  auto c = make_learner(l.kind(), l.spreading_network(), l.params(), 0);
  if (c->q_tables().size() != l.q_tables().size()) throw std::logic_error("clone_values: value tables differ");
  for (std::size_t t = 0; t < l.q_tables().size(); ++t) c->q_tables()[t] = l.q_tables()[t];
  c->visits() = l.visits();
  if (c->linear_values().size() != l.linear_values().size()) throw std::logic_error("clone_values: linear values differ");
  for (std::size_t t = 0; t < l.linear_values().size(); ++t) c->linear_values()[t] = l.linear_values()[t];
  if (const auto* from = dynamic_cast<const SanRlConsistentLearner*>(&l)) {
    auto& to = dynamic_cast<SanRlConsistentLearner&>(*c);
    if (to.moments().size() != from->moments().size()) throw std::logic_error("clone_values: moments differ");
    for (std::size_t i = 0; i < from->moments().size(); ++i) to.moments()[i] = from->moments()[i];
  }
  if (auto e = c->set_priorities(l.priorities())) throw std::invalid_argument(e->what());
  return c;
}

}  // namespace sanrl::agent
