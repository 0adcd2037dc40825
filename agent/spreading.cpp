#include "agent/spreading.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>
#include <utility>

namespace sanrl::agent {
namespace {

Eigen::Index eix(std::size_t i) { return static_cast<Eigen::Index>(i); }
std::uint32_t u32(std::size_t i) { return static_cast<std::uint32_t>(i); }

double inverse(std::size_t count) { return count == 0 ? 0.0 : 1.0 / static_cast<double>(count); }

// One list of every module (c_x, a_x or d_x) as rows.
template <typename List>
CompressedRows by_module(const std::vector<CompetenceModule>& modules, List list) {
  CompressedRows rows;
  for (const auto& m : modules) {
    const auto& literals = list(m);
    rows.index.insert(rows.index.end(), literals.begin(), literals.end());
    rows.offset.push_back(u32(rows.index.size()));
  }
  return rows;
}

// The transpose, by counting: row j lists the modules whose list holds j, in module order.
CompressedRows by_literal(const CompressedRows& modules, std::size_t literals) {
  CompressedRows rows;
  rows.offset.assign(literals + 1, 0);
  for (auto j : modules.index) ++rows.offset[j + 1];
  for (std::size_t j = 0; j < literals; ++j) rows.offset[j + 1] += rows.offset[j];
  rows.index.resize(modules.index.size());
  std::vector<std::uint32_t> fill(rows.offset.begin(), rows.offset.end() - 1);
  for (std::size_t x = 0; x < modules.rows(); ++x)
    for (auto j : modules.row(x)) rows.index[fill[j]++] = u32(x);
  return rows;
}

std::vector<double> inverse_sizes(const CompressedRows& rows) {
  std::vector<double> out(rows.rows());
  for (std::size_t r = 0; r < rows.rows(); ++r) out[r] = inverse(rows.size(r));
  return out;
}

}  // namespace

SpreadingNetwork::SpreadingNetwork(Network network) : net_(std::move(network)) {
  const std::size_t n = net_.modules.size();
  const std::size_t literals = literal_count();

  pre_ = by_module(net_.modules, [](const CompetenceModule& m) -> const auto& { return m.pre; });
  add_ = by_module(net_.modules, [](const CompetenceModule& m) -> const auto& { return m.add; });
  del_ = by_module(net_.modules, [](const CompetenceModule& m) -> const auto& { return m.del; });
  m_ = by_literal(pre_, literals);
  a_ = by_literal(add_, literals);
  u_ = by_literal(del_, literals);
  inv_pre_ = inverse_sizes(pre_);
  inv_add_ = inverse_sizes(add_);
  inv_del_ = inverse_sizes(del_);
  inv_m_ = inverse_sizes(m_);
  inv_a_ = inverse_sizes(a_);
  inv_u_ = inverse_sizes(u_);

  // Successor links x -> y for j ∈ a_x ∩ c_y (x ≠ y), counted for reporting only.
  {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    for (std::size_t j = 0; j < literals; ++j)
      for (auto x : a_.row(j))
        for (auto y : m_.row(j))
          if (x != y) pairs.emplace_back(x, y);
    std::sort(pairs.begin(), pairs.end());
    successor_links_ = static_cast<std::size_t>(std::unique(pairs.begin(), pairs.end()) - pairs.begin());
  }

  // Conflictor links x -> y for j ∈ c_x ∩ d_y (x ≠ y), with their literals, keyed (y, x):
  // ordered by the module they inhibit.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<ConflictLiteral>> links;
  for (std::size_t j = 0; j < literals; ++j)
    for (auto x : m_.row(j))
      for (auto y : u_.row(j))
        if (x != y) links[{y, x}].push_back({static_cast<LiteralIndex>(j), inv_u_[j] * inv_del_[y]});
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::int32_t> link_index;
  for (const auto& [pair, lits] : links) {
    link_index[pair] = static_cast<std::int32_t>(conflicts_.size());
    const auto begin = u32(conflict_literals_.size());
    conflict_literals_.insert(conflict_literals_.end(), lits.begin(), lits.end());
    conflicts_.push_back({pair.second, pair.first, begin, u32(conflict_literals_.size()), -1});
  }
  for (auto& link : conflicts_) {
    auto it = link_index.find({link.x, link.y});  // the link y -> x, keyed (x, y)
    if (it != link_index.end()) link.reverse = it->second;
  }

  for (std::size_t x = 0; x < n; ++x) {
    const auto& m = net_.modules[x];
    for (auto j : m.pre)
      if (std::find(m.add.begin(), m.add.end(), j) != m.add.end())
        self_achieving_.push_back({u32(x), j, inv_a_[j] * inv_add_[x]});
  }
}

ActionSelector::ActionSelector(std::shared_ptr<const SpreadingNetwork> network) : net_(std::move(network)) {
  if (!net_) throw std::invalid_argument("ActionSelector needs a network");
  const auto n = eix(net_->module_count());
  const auto literals = net_->literal_count();
  alpha_ = Eigen::VectorXd::Zero(n);
  next_ = Eigen::VectorXd::Zero(n);
  executable_mask_ = Eigen::VectorXd::Zero(n);
  executability_ = Eigen::VectorXd::Zero(n);
  external_input_ = Eigen::VectorXd::Zero(n);
  self_backward_ = Eigen::VectorXd::Zero(n);
  backward_.assign(literals, 0.0);
  forward_.assign(literals, 0.0);
  inhibition_.assign(static_cast<std::size_t>(n), 0.0);
  reset();
}

void ActionSelector::reset() {
  alpha_.setZero();
  theta_ = net_->network().params.theta;
}

void ActionSelector::situate(const State& s, std::span<const double> priorities, std::span<const double> q_row) {
  if (s.size() != net_->network().conditions.size()) throw std::invalid_argument("state does not match the network");
  truth_.resize(s.size());
  for (std::size_t c = 0; c < s.size(); ++c) truth_[c] = s.condition(c) ? 1.0 : 0.0;
  situate_truths(truth_, priorities, q_row);
}

// Every step weighs a literal by its truth τ(j) (τ(!c) = 1 − τ(c)) or by how false it is,
// 1 − τ(j). Terms whose weight is 0 are skipped and weights of 1 multiply exactly, so with
// truths of 0 and 1 the sums below are the boolean ones, term for term and in the same order.
void ActionSelector::situate_truths(std::span<const double> truth, std::span<const double> priorities,
                                    std::span<const double> q_row) {
  const auto& links = *net_;
  const auto& net = links.network();
  const auto& p = net.params;
  const std::size_t n = net.modules.size();
  const std::size_t literals = links.literal_count();
  if (truth.size() != net.conditions.size()) throw std::invalid_argument("state does not match the network");
  if (priorities.size() != net.goals.size()) throw std::invalid_argument("priorities do not match the goals");
  if (!q_row.empty() && q_row.size() != n) throw std::invalid_argument("Q row does not match the modules");
  for (double t : truth)
    if (!(t >= 0 && t <= 1)) throw std::invalid_argument("a truth value is outside [0, 1]");
  auto tau = [&](LiteralIndex j) {
    const double t = truth[condition_of(j)];
    return is_negated(j) ? 1.0 - t : t;
  };

  // The literals false to some degree: c by 1 − τ(c), !c by τ(c). With booleans exactly one
  // of each condition's two.
  false_literals_.clear();
  falsity_.clear();
  for (std::size_t c = 0; c < net.conditions.size(); ++c) {
    for (const bool negated : {false, true}) {
      const auto j = literal_of(c, negated);
      const double f = 1.0 - tau(j);
      if (f > 0) {
        false_literals_.push_back(j);
        falsity_.push_back(f);
      }
    }
  }

  // Step 1, from the state: φ Σ_{j ∈ c_x} τ(j)/|M(j)|/|c_x|; and executability, e_x = Π τ(j).
  executable_.clear();
  for (std::size_t x = 0; x < n; ++x) {
    double true_pre = 0;
    double e = 1;
    for (auto j : links.pre_.row(x)) {
      const double t = tau(j);
      if (t > 0) true_pre += t * links.inv_m_[j];
      e *= t;
    }
    external_input_[eix(x)] = p.phi * true_pre * links.inv_pre_[x];
    executability_[eix(x)] = e;
    const bool executable = e >= p.executability;
    executable_mask_[eix(x)] = executable ? 1.0 : 0.0;
    if (executable) executable_.push_back(u32(x));
  }

  // Steps 2 and 3, from the goals by how far they are from met, and taken by the protected
  // goals by how far they are met, scaled by priority: only the modules that achieve or undo
  // a goal's literal are visited.
  for (std::size_t g = 0; g < net.goals.size(); ++g) {
    const auto j = net.goals[g].literal;
    const double t = tau(j);
    if (t > 0) {
      const double taken = priorities[g] * p.delta * links.inv_u_[j] * t;
      for (auto y : links.u_.row(j)) external_input_[y] -= taken * links.inv_del_[y];
    }
    if (t < 1) {
      const double given = priorities[g] * p.zeta * links.inv_a_[j] * (1.0 - t);
      for (auto y : links.a_.row(j)) external_input_[y] += given * links.inv_add_[y];
    }
  }

  // Step 7, from the learned value function.
  if (!q_row.empty())
    external_input_ += p.omega * Eigen::Map<const Eigen::VectorXd>(q_row.data(), eix(n));

  // Steps 4 and 5 only spread through false literals; the cycles write those and leave the
  // true ones at 0. Of the achievers A(j) of a false literal only those with e_x > 0 spread
  // forward, by e_x (with booleans: the executable ones, by 1): listed once here, so that a
  // cycle reads neither the others nor a mask.
  backward_.assign(literals, 0.0);
  forward_.assign(literals, 0.0);
  offering_.offset.assign(1, 0);
  offering_.index.clear();
  offering_weight_.clear();
  for (auto j : false_literals_) {
    for (auto x : links.a_.row(j)) {
      if (executability_[x] > 0) {
        offering_.index.push_back(x);
        offering_weight_.push_back(executability_[x]);
      }
    }
    offering_.offset.push_back(u32(offering_.index.size()));
  }

  // A module never spreads to itself. Backward: through a false literal of c_x ∩ a_x. Forward:
  // only with truths between 0 and 1, where a module with e_x > 0 can have a precondition that
  // is partly false and that it achieves (with booleans e_x > 0 means every precondition true).
  self_backward_.setZero();
  for (const auto& link : links.self_achieving_) {
    const double f = 1.0 - tau(link.j);
    if (f > 0) self_backward_[link.x] += link.weight * f;
  }
  const double forward_gain = p.phi / p.zeta;
  for (const auto& link : links.self_achieving_) {
    const double f = 1.0 - tau(link.j);
    const double e = executability_[link.x];
    if (f > 0 && e > 0)
      self_backward_[link.x] += e * forward_gain * links.inv_m_[link.j] * f * links.inv_pre_[link.x];
  }

  // Step 6: the conflictor links whose literal holds now, and which of them go both ways.
  auto& weight = conflict_weight_;
  weight.assign(links.conflicts_.size(), 0.0);
  for (std::size_t k = 0; k < links.conflicts_.size(); ++k) {
    const auto& link = links.conflicts_[k];
    double w = 0;
    for (auto i = link.begin; i < link.end; ++i) {
      const auto& cl = links.conflict_literals_[i];
      const double t = tau(cl.j);
      if (t > 0) w += cl.weight * t;  // scaled by the truth of the threatened precondition
    }
    weight[k] = w;
  }
  conflicts_.clear();
  for (std::size_t k = 0; k < links.conflicts_.size(); ++k) {  // in order of y
    if (weight[k] == 0) continue;
    const auto& link = links.conflicts_[k];
    const bool mutual = link.reverse >= 0 && weight[static_cast<std::size_t>(link.reverse)] != 0;
    conflicts_.push_back({link.x, link.y, (p.delta / p.zeta) * weight[k], mutual});
  }
}

void ActionSelector::spread_cycle() {
  const auto& links = *net_;
  const auto& p = links.network().params;
  const std::size_t n = links.module_count();
  const double* alpha = alpha_.data();  // the previous cycle's, read by every step
  const double forward_gain = p.phi / p.zeta;

  // Literal pass, over the false literals only, each weighed by how false it is (1 with
  // booleans).
  // Step 4, backward: every x ∈ M(j) wants j made true (with booleans it is not executable)
  // and gives α_x/|A(j)| to be shared by the modules that achieve j.
  // Step 5, forward: every x ∈ A(j) that is executable to a degree e_x gives α_x e_x(φ/ζ)/|M(j)|
  // to the modules that need j.
  const auto* offer = offering_.index.data();
  const auto* offer_weight = offering_weight_.data();
  for (std::size_t c = 0; c < false_literals_.size(); ++c) {
    const auto j = false_literals_[c];
    double wanting = 0;
    for (auto x : links.m_.row(j)) wanting += alpha[x];
    double achieving = 0;
    for (auto k = offering_.offset[c]; k < offering_.offset[c + 1]; ++k) achieving += alpha[offer[k]] * offer_weight[k];
    backward_[j] = wanting * links.inv_a_[j] * falsity_[c];
    forward_[j] = achieving * forward_gain * links.inv_m_[j] * falsity_[c];
  }

  // Step 6, inhibition, over the active links in one flat loop: a module has 0, 1 or a few,
  // and a loop per module would end at a branch mispredicted about once a module.
  std::fill(inhibition_.begin(), inhibition_.end(), 0.0);
  for (const auto& c : conflicts_) {
    const double ax = alpha[c.x];
    const double ay = alpha[c.y];
    // When two modules conflict both ways only the stronger inhibits (both on a tie).
    const double taken = std::min(ax * c.weight, ay);
    inhibition_[c.y] += c.mutual && ax < ay ? 0.0 : taken;
  }

  // Module pass, fused: y takes its share 1/|a_y| of what its add list is wanted for (step
  // 4, less its share to itself) and 1/|c_y| of what its preconditions are offered (step 5),
  // loses what step 6 took, and is updated and clamped (step 8).
  double sum = 0;
  for (std::size_t y = 0; y < n; ++y) {
    const double ay = alpha[y];
    double back = 0;
    for (auto j : links.add_.row(y)) back += backward_[j];
    double fwd = 0;
    for (auto j : links.pre_.row(y)) fwd += forward_[j];
    const double spread = back * links.inv_add_[y] - self_backward_[eix(y)] * ay + fwd * links.inv_pre_[y];
    const double a = std::max(0.0, ay + external_input_[eix(y)] + spread - inhibition_[y]);
    next_[eix(y)] = a;
    sum += a;
  }

  // Step 8, normalised to the mean π.
  alpha_.swap(next_);
  if (sum > 0) alpha_ *= static_cast<double>(n) * p.pi / sum;
}

SelectionCheck ActionSelector::check_candidates(double epsilon, Rng& rng) {
  SelectionCheck check;
  check.theta = theta_;
  std::optional<std::uint32_t> winner;
  std::uint64_t ties = 0;
  for (auto x : executable_) {
    const double a = alpha_[x];
    if (a < theta_) continue;
    if (!winner || a > alpha_[*winner]) {
      winner = x;
      ties = 1;
    } else if (a == alpha_[*winner]) {
      // Reservoir choice among equal activations, so each tie wins with equal chance.
      if (rng.below(++ties) == 0) winner = x;
    }
  }
  if (!winner) {
    theta_ *= net_->network().params.theta_decay;
    return check;
  }
  std::size_t chosen = *winner;
  if (epsilon > 0 && executable_.size() > 1 && rng.bernoulli(epsilon)) {
    // ε-greedy over the *other* executable modules: never a non-executable one.
    auto k = rng.below(executable_.size() - 1);
    for (auto x : executable_) {
      if (x == *winner) continue;
      if (k-- == 0) {
        chosen = x;
        break;
      }
    }
    check.explored = true;
  }
  check.selected = chosen;
  check.activation = alpha_[eix(chosen)];
  alpha_[eix(chosen)] = 0;
  theta_ = net_->network().params.theta;
  return check;
}

std::optional<Selection> ActionSelector::decide(double epsilon, Rng& rng, bool fallback) {
  if (executable_.empty()) return std::nullopt;
  for (std::size_t cycle = 1; cycle <= k_max_cycles; ++cycle) {
    spread_cycle();
    auto check = check_candidates(epsilon, rng);
    if (check.selected) {
      chosen_activation_ = check.activation;
      return Selection{*check.selected, check.explored, cycle, check.theta, check.activation};
    }
  }
  const double theta = theta_;
  theta_ = net_->network().params.theta;
  if (!fallback) return std::nullopt;
  std::optional<std::uint32_t> best;
  std::uint64_t ties = 0;
  for (auto x : executable_) {
    if (!best || alpha_[x] > alpha_[*best]) {
      best = x;
      ties = 1;
    } else if (alpha_[x] == alpha_[*best] && rng.below(++ties) == 0) {
      best = x;
    }
  }
  chosen_activation_ = alpha_[*best];
  alpha_[*best] = 0;
  return Selection{*best, false, k_max_cycles, theta, chosen_activation_, true};
}

void ActionSelector::override_choice(std::size_t winner, double winner_activation, std::size_t chosen) {
  alpha_[eix(winner)] = winner_activation;
  chosen_activation_ = alpha_[eix(chosen)];
  alpha_[eix(chosen)] = 0;
}

}  // namespace sanrl::agent
