#include "agent/spreading.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>
#include <utility>

namespace sanrl::agent {
namespace {

using Triplet = Eigen::Triplet<double, std::int32_t>;

std::int32_t idx(std::size_t i) { return static_cast<std::int32_t>(i); }
Eigen::Index eix(std::size_t i) { return static_cast<Eigen::Index>(i); }

double inverse(std::size_t count) { return count == 0 ? 0.0 : 1.0 / static_cast<double>(count); }

}  // namespace

SpreadingNetwork::SpreadingNetwork(Network network) : net_(std::move(network)) {
  const std::size_t n = net_.modules.size();
  const std::size_t literals = literal_count();

  std::vector<std::size_t> m_count(literals, 0), a_count(literals, 0), u_count(literals, 0);
  for (const auto& x : net_.modules) {
    for (auto j : x.pre) ++m_count[j];
    for (auto j : x.add) ++a_count[j];
    for (auto j : x.del) ++u_count[j];
  }
  inv_m_.resize(eix(literals));
  inv_a_.resize(eix(literals));
  inv_u_.resize(eix(literals));
  for (std::size_t j = 0; j < literals; ++j) {
    inv_m_[eix(j)] = inverse(m_count[j]);
    inv_a_[eix(j)] = inverse(a_count[j]);
    inv_u_[eix(j)] = inverse(u_count[j]);
  }

  std::vector<Triplet> pre, add, del, pre_t, add_t;
  for (std::size_t x = 0; x < n; ++x) {
    const auto& m = net_.modules[x];
    for (auto j : m.pre) {
      pre.emplace_back(idx(x), idx(j), inverse(m.pre.size()));
      pre_t.emplace_back(idx(j), idx(x), 1.0);
    }
    for (auto j : m.add) {
      add.emplace_back(idx(x), idx(j), inverse(m.add.size()));
      add_t.emplace_back(idx(j), idx(x), 1.0);
    }
    for (auto j : m.del) del.emplace_back(idx(x), idx(j), inverse(m.del.size()));
  }
  auto build = [](SparseRows& mat, std::size_t rows, std::size_t cols, const std::vector<Triplet>& t) {
    mat.resize(eix(rows), eix(cols));
    mat.setFromTriplets(t.begin(), t.end());
    mat.makeCompressed();
  };
  build(pre_by_module_, n, literals, pre);
  build(add_by_module_, n, literals, add);
  build(del_by_module_, n, literals, del);
  build(pre_by_literal_, literals, n, pre_t);
  build(add_by_literal_, literals, n, add_t);

  // Modules by literal, to enumerate the module pairs that share a literal.
  std::vector<std::vector<std::uint32_t>> in_pre(literals), in_add(literals), in_del(literals);
  for (std::size_t x = 0; x < n; ++x) {
    for (auto j : net_.modules[x].pre) in_pre[j].push_back(static_cast<std::uint32_t>(x));
    for (auto j : net_.modules[x].add) in_add[j].push_back(static_cast<std::uint32_t>(x));
    for (auto j : net_.modules[x].del) in_del[j].push_back(static_cast<std::uint32_t>(x));
  }

  // Successor links x -> y for j ∈ a_x ∩ c_y (x ≠ y), counted for reporting only.
  {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
    for (std::size_t j = 0; j < literals; ++j)
      for (auto x : in_add[j])
        for (auto y : in_pre[j])
          if (x != y) pairs.emplace_back(x, y);
    std::sort(pairs.begin(), pairs.end());
    successor_links_ = static_cast<std::size_t>(std::unique(pairs.begin(), pairs.end()) - pairs.begin());
  }

  // Conflictor links x -> y for j ∈ c_x ∩ d_y (x ≠ y), with their literals.
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<ConflictLiteral>> links;
  for (std::size_t j = 0; j < literals; ++j)
    for (auto x : in_pre[j])
      for (auto y : in_del[j])
        if (x != y)
          links[{x, y}].push_back(
              {static_cast<LiteralIndex>(j), inv_u_[eix(j)] * inverse(net_.modules[y].del.size())});
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::int32_t> link_index;
  for (const auto& [pair, lits] : links) {
    link_index[pair] = static_cast<std::int32_t>(conflicts_.size());
    const auto begin = static_cast<std::uint32_t>(conflict_literals_.size());
    conflict_literals_.insert(conflict_literals_.end(), lits.begin(), lits.end());
    conflicts_.push_back({pair.first, pair.second, begin, static_cast<std::uint32_t>(conflict_literals_.size()), -1});
  }
  for (auto& link : conflicts_) {
    auto it = link_index.find({link.y, link.x});
    if (it != link_index.end()) link.reverse = it->second;
  }

  for (std::size_t x = 0; x < n; ++x) {
    const auto& m = net_.modules[x];
    for (auto j : m.pre)
      if (std::find(m.add.begin(), m.add.end(), j) != m.add.end())
        self_achieving_.push_back({static_cast<std::uint32_t>(x), j, inv_a_[eix(j)] * inverse(m.add.size())});
  }
}

ActionSelector::ActionSelector(std::shared_ptr<const SpreadingNetwork> network) : net_(std::move(network)) {
  if (!net_) throw std::invalid_argument("ActionSelector needs a network");
  const auto n = eix(net_->module_count());
  const auto literals = eix(net_->literal_count());
  alpha_ = Eigen::VectorXd::Zero(n);
  executable_mask_ = Eigen::VectorXd::Zero(n);
  non_executable_mask_ = Eigen::VectorXd::Ones(n);
  external_input_ = Eigen::VectorXd::Zero(n);
  self_backward_ = Eigen::VectorXd::Zero(n);
  backward_gain_ = Eigen::VectorXd::Zero(literals);
  forward_gain_ = Eigen::VectorXd::Zero(literals);
  by_module_.resize(n);
  spread_.resize(n);
  by_literal_.resize(literals);
  holds_.resize(literals);
  reset();
}

void ActionSelector::reset() {
  alpha_.setZero();
  theta_ = net_->network().params.theta;
}

void ActionSelector::situate(const State& s, std::span<const double> priorities, std::span<const double> q_row) {
  const auto& net = net_->network();
  const auto& p = net.params;
  const std::size_t n = net.modules.size();
  const std::size_t literals = net_->literal_count();
  if (s.size() != net.conditions.size()) throw std::invalid_argument("state does not match the network");
  if (priorities.size() != net.goals.size()) throw std::invalid_argument("priorities do not match the goals");
  if (!q_row.empty() && q_row.size() != n) throw std::invalid_argument("Q row does not match the modules");

  auto& holds = holds_;
  for (std::size_t j = 0; j < literals; ++j) holds[eix(j)] = s.holds(static_cast<LiteralIndex>(j)) ? 1.0 : 0.0;

  executable_.clear();
  for (std::size_t x = 0; x < n; ++x) {
    const bool e = net.executable(x, s);
    executable_mask_[eix(x)] = e ? 1.0 : 0.0;
    if (e) executable_.push_back(static_cast<std::uint32_t>(x));
  }
  non_executable_mask_ = 1.0 - executable_mask_.array();

  // Step 1, from the state: φ Σ_{j ∈ S ∩ c_x} 1/|M(j)|/|c_x|.
  by_literal_ = p.phi * holds.cwiseProduct(net_->inv_m_);
  external_input_.noalias() = net_->pre_by_module_ * by_literal_;

  // Steps 2 and 3, from the goals and taken by the protected goals, scaled by priority.
  auto& achieve = backward_gain_;  // borrowed as scratch; set for real below
  auto& protect = forward_gain_;
  achieve.setZero();
  protect.setZero();
  for (std::size_t g = 0; g < net.goals.size(); ++g) {
    const auto j = eix(net.goals[g].literal);
    if (holds[j] != 0) {
      protect[j] += priorities[g] * p.delta * net_->inv_u_[j];
    } else {
      achieve[j] += priorities[g] * p.zeta * net_->inv_a_[j];
    }
  }
  external_input_.noalias() += net_->add_by_module_ * achieve;
  external_input_.noalias() -= net_->del_by_module_ * protect;

  // Step 7, from the learned value function.
  if (!q_row.empty())
    external_input_ += p.omega * Eigen::Map<const Eigen::VectorXd>(q_row.data(), eix(n));

  // Steps 4 and 5 only spread for false literals.
  backward_gain_ = (1.0 - holds.array()) * net_->inv_a_.array();
  forward_gain_ = (p.phi / p.zeta) * (1.0 - holds.array()) * net_->inv_m_.array();

  // A non-executable module never spreads backward to itself. (An executable one has no
  // false precondition, so step 5 never reaches itself.)
  self_backward_.setZero();
  for (const auto& link : net_->self_achieving_)
    if (non_executable_mask_[link.x] != 0 && holds[eix(link.j)] == 0) self_backward_[link.x] += link.weight;

  // Step 6: the conflictor links whose literal holds now, and which of them go both ways.
  auto& weight = conflict_weight_;
  weight.assign(net_->conflicts_.size(), 0.0);
  for (std::size_t k = 0; k < net_->conflicts_.size(); ++k) {
    const auto& link = net_->conflicts_[k];
    double w = 0;
    for (auto i = link.begin; i < link.end; ++i) {
      const auto& cl = net_->conflict_literals_[i];
      w += cl.weight * holds[eix(cl.j)];  // branch-free: holds is 0 or 1
    }
    weight[k] = w;
  }
  conflicts_.clear();
  for (std::size_t k = 0; k < net_->conflicts_.size(); ++k) {
    if (weight[k] == 0) continue;
    const auto& link = net_->conflicts_[k];
    const bool mutual = link.reverse >= 0 && weight[static_cast<std::size_t>(link.reverse)] != 0;
    conflicts_.push_back({link.x, link.y, (p.delta / p.zeta) * weight[k], mutual});
  }
}

void ActionSelector::spread_cycle() {
  const auto& net = *net_;
  const double pi = net.network().params.pi;

  // Step 4, backward: a non-executable x gives α_x/|A(j)|/|a_y| to each y achieving one of
  // its false preconditions j.
  by_module_ = non_executable_mask_.cwiseProduct(alpha_);
  by_literal_.noalias() = net.pre_by_literal_ * by_module_;
  by_literal_.array() *= backward_gain_.array();
  spread_.noalias() = net.add_by_module_ * by_literal_;
  spread_ -= self_backward_.cwiseProduct(alpha_);

  // Step 5, forward: an executable x gives α_x(φ/ζ)/|M(j)|/|c_y| to each y for the false
  // preconditions j of y that x achieves.
  by_module_ = executable_mask_.cwiseProduct(alpha_);
  by_literal_.noalias() = net.add_by_literal_ * by_module_;
  by_literal_.array() *= forward_gain_.array();
  spread_.noalias() += net.pre_by_module_ * by_literal_;

  // Step 6, inhibition, from the previous cycle's activations; when two modules conflict
  // both ways only the stronger inhibits (both on a tie).
  by_module_.setZero();
  for (const auto& c : conflicts_) {
    const double ax = alpha_[c.x];
    const double ay = alpha_[c.y];
    if (c.mutual && ax < ay) continue;
    by_module_[c.y] += std::min(ax * c.weight, ay);
  }

  // Step 8.
  alpha_ += external_input_ + spread_ - by_module_;
  alpha_ = alpha_.cwiseMax(0.0);
  const double sum = alpha_.sum();
  if (sum > 0) alpha_ *= static_cast<double>(alpha_.size()) * pi / sum;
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
