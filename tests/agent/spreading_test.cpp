// The engine's cycle (agent/spreading.cpp, its compressed link layout and fused passes)
// against the formulas of docs/algorithm.md §2 written as plain loops over module pairs, on
// generated networks, at 1e-9 in every cycle.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spreading.hpp"
#include "agent/state.hpp"
#include "bench/network_generator.hpp"

namespace {

using namespace sanrl::agent;

constexpr double k_tolerance = 1e-9;

// "c" + std::to_string(i), appended: GCC 12 warns falsely (-Wrestrict) on the operator+.
std::string numbered(const char* prefix, std::size_t i) {
  std::string name(prefix);
  name += std::to_string(i);
  return name;
}

bool contains(const std::vector<LiteralIndex>& list, LiteralIndex j) {
  return std::find(list.begin(), list.end(), j) != list.end();
}

double inverse(std::size_t count) { return count == 0 ? 0.0 : 1.0 / static_cast<double>(count); }

// The truths of a boolean state: 1 for a true condition, 0 for a false one.
std::vector<double> truths_of(const State& s) {
  std::vector<double> t(s.size());
  for (std::size_t c = 0; c < s.size(); ++c) t[c] = s.condition(c) ? 1.0 : 0.0;
  return t;
}

// docs/algorithm.md §2 term by term, in the truth-valued form of §5 (with truths of 0 and 1 it is
// §2 exactly): O(n² · literals), no shared structure with the engine.
class PairwiseOracle {
 public:
  PairwiseOracle(const Network& net, const State& s, const std::vector<double>& w, const std::vector<double>& q)
      : PairwiseOracle(net, truths_of(s), w, q) {}
  PairwiseOracle(const Network& net, std::vector<double> truth, const std::vector<double>& w,
                 const std::vector<double>& q)
      : net_(net), truth_(std::move(truth)), alpha_(net.modules.size(), 0.0) {
    const auto& p = net.params;
    const std::size_t n = net.modules.size();
    const std::size_t literals = 2 * net.conditions.size();
    m_.assign(literals, 0);
    a_.assign(literals, 0);
    u_.assign(literals, 0);
    for (const auto& x : net.modules) {
      for (auto j : x.pre) ++m_[j];
      for (auto j : x.add) ++a_[j];
      for (auto j : x.del) ++u_[j];
    }
    external_.assign(n, 0.0);
    executability_.assign(n, 1.0);
    for (std::size_t x = 0; x < n; ++x) {
      const auto& mx = net.modules[x];
      for (auto j : mx.pre) {
        executability_[x] *= tau(j);
        external_[x] += p.phi * tau(j) * inverse(m_[j]) * inverse(mx.pre.size());
      }
      for (std::size_t g = 0; g < net.goals.size(); ++g) {
        const auto j = net.goals[g].literal;
        if (contains(mx.add, j)) external_[x] += w[g] * p.zeta * (1 - tau(j)) * inverse(a_[j]) * inverse(mx.add.size());
        if (contains(mx.del, j)) external_[x] -= w[g] * p.delta * tau(j) * inverse(u_[j]) * inverse(mx.del.size());
      }
      if (!q.empty()) external_[x] += p.omega * q[x];
    }
  }

  // τ(j): a condition's truth, or 1 − it for a negated literal.
  [[nodiscard]] double tau(LiteralIndex j) const {
    const double t = truth_[condition_of(j)];
    return is_negated(j) ? 1 - t : t;
  }
  [[nodiscard]] bool executable(std::size_t x) const { return executability_[x] >= net_.params.executability; }

  // W_xy: the conflictor link x -> y in S, each literal by its truth.
  [[nodiscard]] double conflict(std::size_t x, std::size_t y) const {
    if (x == y) return 0;
    const auto& p = net_.params;
    double w = 0;
    for (auto j : net_.modules[x].pre)
      if (contains(net_.modules[y].del, j)) w += tau(j) * inverse(u_[j]) * inverse(net_.modules[y].del.size());
    return (p.delta / p.zeta) * w;
  }

  void cycle() {
    const auto& p = net_.params;
    const std::size_t n = net_.modules.size();
    std::vector<double> next(n);
    for (std::size_t y = 0; y < n; ++y) {
      const auto& my = net_.modules[y];
      double back = 0, fwd = 0, inh = 0;
      for (std::size_t x = 0; x < n; ++x) {
        if (x == y) continue;
        const auto& mx = net_.modules[x];
        // Backward through what x needs and y achieves, by how false it is (a true one
        // carries nothing: with booleans, x is then not executable).
        for (auto j : mx.pre)
          if (contains(my.add, j)) back += alpha_[x] * (1 - tau(j)) * inverse(a_[j]) * inverse(my.add.size());
        // Forward from x as far as it is executable, through what it achieves and y needs.
        for (auto j : mx.add)
          if (contains(my.pre, j))
            fwd += alpha_[x] * executability_[x] * (p.phi / p.zeta) * (1 - tau(j)) * inverse(m_[j]) *
                   inverse(my.pre.size());
        const double wxy = conflict(x, y);
        if (wxy > 0) {
          const bool mutual = conflict(y, x) > 0;
          if (!(mutual && alpha_[x] < alpha_[y])) inh += std::min(alpha_[x] * wxy, alpha_[y]);
        }
      }
      next[y] = std::max(0.0, alpha_[y] + external_[y] + back + fwd - inh);
    }
    double sum = 0;
    for (double a : next) sum += a;
    if (sum > 0)
      for (auto& a : next) a *= static_cast<double>(n) * p.pi / sum;
    alpha_ = next;
  }

  // The module chosen by the engine is reset to 0 in the oracle too.
  void reset_module(std::size_t x) { alpha_[x] = 0; }
  [[nodiscard]] const std::vector<double>& activation() const { return alpha_; }

 private:
  const Network& net_;
  std::vector<double> truth_;
  std::vector<std::size_t> m_, a_, u_;
  std::vector<double> external_;
  std::vector<double> executability_;
  std::vector<double> alpha_;
};

struct Case {
  std::size_t modules;
  double links_per_module;
  std::uint64_t seed;
};

// Runs engine and oracle side by side, with selections (and their resets) in between. The
// cycles amplify rounding on some networks (by about 2× a cycle after a dozen cycles on the
// 150-module ones: two summation orders part), so a situation runs 15 cycles, where the two
// still agree to about 1e-12.
// A truth per condition: a third of them 0 or 1, the rest anywhere in between.
std::vector<double> random_truths(const Network& net, std::uint64_t seed) {
  Rng rng(seed);
  std::vector<double> t(net.conditions.size());
  for (auto& v : t) {
    const double u = rng.uniform();
    v = u < 1.0 / 6 ? 0.0 : u < 1.0 / 3 ? 1.0 : rng.uniform();
  }
  return t;
}

void expect_engine_matches_oracle(const Network& net, std::uint64_t seed, bool with_values, std::size_t cycles,
                                  bool fractional = false) {
  auto shared = std::make_shared<const SpreadingNetwork>(net);
  ActionSelector selector(shared);
  Rng rng(mix_seed(seed, 7));
  for (int situation = 0; situation < 3; ++situation) {
    SCOPED_TRACE(numbered("situation ", static_cast<std::size_t>(situation)));
    const auto s = sanrl::bench::random_state(net, mix_seed(seed, 100 + static_cast<std::uint64_t>(situation)));
    std::vector<double> w = net.default_priorities();
    for (auto& v : w) v = 2 * rng.uniform();
    std::vector<double> q;
    if (with_values)
      for (std::size_t x = 0; x < net.modules.size(); ++x) q.push_back(rng.uniform() - 0.5);

    const auto truths = random_truths(net, mix_seed(seed, 200 + static_cast<std::uint64_t>(situation)));
    selector.reset();
    if (fractional) {
      selector.situate_truths(truths, w, q);
    } else {
      selector.situate(s, w, q);
    }
    PairwiseOracle oracle = fractional ? PairwiseOracle(net, truths, w, q) : PairwiseOracle(net, s, w, q);
    for (std::size_t x = 0; x < net.modules.size(); ++x)
      ASSERT_EQ(selector.executable(x), oracle.executable(x)) << net.modules[x].name;
    for (std::size_t k = 0; k < cycles; ++k) {
      selector.spread_cycle();
      oracle.cycle();
      for (std::size_t x = 0; x < net.modules.size(); ++x)
        ASSERT_NEAR(selector.activation()[static_cast<Eigen::Index>(x)], oracle.activation()[x], k_tolerance)
            << "cycle " << k + 1 << ", module " << net.modules[x].name;
      const auto check = selector.check_candidates(0.0, rng);
      if (check.selected) oracle.reset_module(*check.selected);
    }
  }
}

TEST(Spreading, GeneratedNetworksMatchThePairwiseFormulas) {
  for (const auto& c : {Case{12, 4, 1}, Case{60, 10, 2}, Case{150, 10, 3}, Case{150, 30, 4}, Case{300, 6, 5}}) {
    SCOPED_TRACE(numbered("modules ", c.modules) + ", links/module " + std::to_string(c.links_per_module));
    sanrl::bench::GeneratorParams params;
    params.modules = c.modules;
    params.links_per_module = c.links_per_module;
    params.seed = c.seed;
    params.goals = 4;
    const auto net = sanrl::bench::random_network(params);
    expect_engine_matches_oracle(net, c.seed, /*with_values=*/false, 15);
    expect_engine_matches_oracle(net, c.seed, /*with_values=*/true, 15);
  }
}

Network chain(std::size_t n);

// Truths between 0 and 1 (docs/algorithm.md §6) against the same formulas weighed by truth.
TEST(Spreading, TruthValuesMatchThePairwiseFormulas) {
  for (const auto& c : {Case{12, 4, 1}, Case{60, 10, 2}, Case{150, 10, 3}, Case{300, 6, 5}}) {
    SCOPED_TRACE(numbered("modules ", c.modules) + ", links/module " + std::to_string(c.links_per_module));
    sanrl::bench::GeneratorParams params;
    params.modules = c.modules;
    params.links_per_module = c.links_per_module;
    params.seed = c.seed;
    params.goals = 4;
    auto doc = sanrl::bench::random_network_json(params);
    for (double executability : {0.5, 0.05, 1.0}) {
      doc["params"]["executability"] = executability;
      auto net = network_from_json(doc);
      ASSERT_TRUE(net.ok()) << net.error().what();
      expect_engine_matches_oracle(net.value(), c.seed, /*with_values=*/false, 15, /*fractional=*/true);
      expect_engine_matches_oracle(net.value(), c.seed, /*with_values=*/true, 15, /*fractional=*/true);
    }
  }
  // Modules that keep a precondition they achieve, partly false: neither spreads to itself.
  expect_engine_matches_oracle(chain(40), 14, /*with_values=*/true, 40, /*fractional=*/true);
}

// With every truth 0 or 1, situate_truths is situate(State) bit for bit: the same activations
// (==, not near) in every cycle, the same thresholds and the same choices, ties included.
void expect_truths_are_the_boolean_spreading(const Network& net, std::uint64_t seed) {
  auto shared = std::make_shared<const SpreadingNetwork>(net);
  ActionSelector boolean(shared), truths(shared);
  Rng rng_b(seed), rng_t(seed), draw(mix_seed(seed, 3));
  for (int situation = 0; situation < 4; ++situation) {
    const auto s = sanrl::bench::random_state(net, mix_seed(seed, 300 + static_cast<std::uint64_t>(situation)));
    std::vector<double> w = net.default_priorities();
    for (auto& v : w) v = 2 * draw.uniform();
    std::vector<double> q;
    if (situation % 2 == 1)
      for (std::size_t x = 0; x < net.modules.size(); ++x) q.push_back(draw.uniform() - 0.5);
    boolean.situate(s, w, q);
    truths.situate_truths(truths_of(s), w, q);
    for (std::size_t k = 0; k < 30; ++k) {
      boolean.spread_cycle();
      truths.spread_cycle();
      for (std::size_t x = 0; x < net.modules.size(); ++x)
        ASSERT_EQ(boolean.activation()[static_cast<Eigen::Index>(x)], truths.activation()[static_cast<Eigen::Index>(x)])
            << "situation " << situation << ", cycle " << k + 1 << ", module " << net.modules[x].name;
      const auto a = boolean.check_candidates(0.1, rng_b);
      const auto b = truths.check_candidates(0.1, rng_t);
      ASSERT_EQ(a.theta, b.theta);
      ASSERT_EQ(a.selected, b.selected);
      ASSERT_EQ(a.explored, b.explored);
    }
  }
}

TEST(Spreading, BooleanTruthsAreTheBooleanSpreadingBitForBit) {
  for (const auto& c : {Case{12, 4, 1}, Case{60, 10, 2}, Case{150, 30, 4}, Case{300, 6, 5}}) {
    SCOPED_TRACE(numbered("modules ", c.modules));
    sanrl::bench::GeneratorParams params;
    params.modules = c.modules;
    params.links_per_module = c.links_per_module;
    params.seed = c.seed;
    params.goals = 4;
    expect_truths_are_the_boolean_spreading(sanrl::bench::random_network(params), c.seed);
  }
  expect_truths_are_the_boolean_spreading(chain(40), 13);
}

// A chain c0 -> c1 -> ... -> cN in which most modules delete the precondition of the one
// before, some pairs conflict both ways and some modules keep their own precondition
// (j ∈ c_x ∩ a_x, the self-link step 4 leaves out).
Network chain(std::size_t n) {
  nlohmann::json doc;
  doc["name"] = "chain";
  auto& conds = doc["conditions"] = nlohmann::json::array();
  for (std::size_t i = 0; i <= n; ++i) conds.push_back(numbered("c", i));
  auto& modules = doc["modules"] = nlohmann::json::array();
  for (std::size_t i = 0; i < n; ++i) {
    auto c = [](std::size_t k) { return numbered("c", k); };
    nlohmann::json pre = {c(i)}, add = {c(i + 1)}, del = nlohmann::json::array();
    if (i % 5 == 3) add.push_back(c(i));  // keeps its own precondition
    if (i >= 2 && i % 5 != 3) del.push_back(c(i - 1));
    // Modules i and i + 2 (i % 7 == 0) delete each other's precondition: a mutual conflict.
    if (i % 7 == 0 && i + 2 < n) del.push_back(c(i + 2));
    if (i % 7 == 2 && i >= 2) del.push_back(c(i - 2));
    modules.push_back({{"name", numbered("m", i)}, {"pre", pre}, {"add", add}, {"del", del}});
  }
  doc["goals"] = {{{"name", "end"}, {"literal", numbered("c", n)}}, {{"name", "mid"}, {"literal", "c2"}}};
  auto net = network_from_json(doc);
  EXPECT_TRUE(net.ok()) << (net.ok() ? "" : net.error().what());
  return std::move(net).value();
}

TEST(Spreading, ChainMatchesThePairwiseFormulas) {
  const auto net = chain(40);
  expect_engine_matches_oracle(net, 11, /*with_values=*/false, 40);
  expect_engine_matches_oracle(net, 12, /*with_values=*/true, 40);
}

// A network with every parameter set away from its default, including δ = 0 and φ = 0.
TEST(Spreading, ParametersOtherThanTheDefaultsMatchThePairwiseFormulas) {
  for (const auto& [phi, delta] : {std::pair{0.0, 30.0}, std::pair{35.0, 0.0}, std::pair{5.0, 120.0}}) {
    sanrl::bench::GeneratorParams params;
    params.modules = 80;
    params.seed = 9;
    auto doc = sanrl::bench::random_network_json(params);
    doc["params"] = {{"pi", 7}, {"theta", 30}, {"phi", phi}, {"zeta", 40}, {"delta", delta}, {"omega", 3},
                     {"theta_decay", 0.8}};
    auto net = network_from_json(doc);
    ASSERT_TRUE(net.ok()) << net.error().what();
    expect_engine_matches_oracle(net.value(), 21, /*with_values=*/true, 15);
  }
}

}  // namespace
