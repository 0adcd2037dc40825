#pragma once
// Random, valid networks for the benchmarks: a deterministic function of (N, seed).
//
// The generator writes the network in its user file format and loads it with
// network_from_json, so the literal lists are completed and validated exactly as a user's
// file would be. Every module has 2 preconditions, 1-2 add literals and 1 delete literal
// on distinct conditions (so no list holds a literal beside its negation, and nothing is
// both added and deleted); after completion |a_x| and |d_x| are 2-3. The number of
// conditions is chosen so that a module has about `links_per_module` module-to-module
// links (successor + predecessor + conflictor, docs/algorithm.md §1).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/state.hpp"

namespace sanrl::bench {

struct GeneratorParams {
  std::size_t modules = 100;         // N
  double links_per_module = 10;      // the target; the real count is measured, not assumed
  std::size_t goals = 3;             // "a few", each with priority 1.0
  std::uint64_t seed = 1;
};

namespace detail {

// Draws k distinct values from [0, n) in the order drawn (k <= n, k small).
inline std::vector<std::size_t> distinct(agent::Rng& rng, std::size_t n, std::size_t k,
                                         const std::vector<std::size_t>& exclude = {}) {
  std::vector<std::size_t> out;
  while (out.size() < k) {
    const auto v = static_cast<std::size_t>(rng.below(n));
    if (std::find(out.begin(), out.end(), v) == out.end() &&
        std::find(exclude.begin(), exclude.end(), v) == exclude.end())
      out.push_back(v);
  }
  return out;
}

// Expected module-to-module links per module with `conditions` conditions. A literal of
// c_y lies in a given a_x with probability |a_x|/L (L literals), so a pair is linked with
// probability about 1 - (1 - |a_x|/L)^|c_y|; successor links count twice (their inverse is
// the predecessor link), conflictor links (c_x ∩ d_y) once. 2.5 = mean completed |a_x|, |d_x|.
inline double expected_links_per_module(std::size_t modules, std::size_t conditions) {
  constexpr double k_pre = 2.0, k_add = 2.5, k_del = 2.5;
  const double literals = 2.0 * static_cast<double>(conditions);
  const double others = static_cast<double>(modules) - 1.0;
  const double successor = 1.0 - std::pow(1.0 - std::min(1.0, k_add / literals), k_pre);
  const double conflictor = 1.0 - std::pow(1.0 - std::min(1.0, k_del / literals), k_pre);
  return others * (2.0 * successor + conflictor);
}

}  // namespace detail

// The number of conditions whose expected link count is closest to the target (at least 4,
// so that 1 + 2 + 1 literals on distinct conditions can be drawn).
inline std::size_t tuned_condition_count(std::size_t modules, double links_per_module) {
  std::size_t best = 4;
  double best_error = std::abs(detail::expected_links_per_module(modules, best) - links_per_module);
  for (std::size_t c = 5; c <= 4 * modules + 4; ++c) {
    const double error = std::abs(detail::expected_links_per_module(modules, c) - links_per_module);
    if (error < best_error) {
      best = c;
      best_error = error;
    }
  }
  return best;
}

// The network file, as a user would write it.
inline nlohmann::json random_network_json(const GeneratorParams& params) {
  if (params.modules == 0) throw std::invalid_argument("a network needs at least one module");
  agent::Rng rng(agent::mix_seed(params.seed, 0));
  const std::size_t conditions = tuned_condition_count(params.modules, params.links_per_module);

  // Appending (not "prefix" + std::string&&, which trips GCC 12's false -Wrestrict).
  auto numbered = [](const char* prefix, std::size_t i) {
    std::string name(prefix);
    name += std::to_string(i);
    return name;
  };
  auto literal = [&](std::size_t c) { return numbered(rng.bernoulli(0.5) ? "!c" : "c", c); };

  nlohmann::json doc;
  doc["name"] = numbered("random-", params.modules) + numbered("-", params.seed);
  auto& conds = doc["conditions"] = nlohmann::json::array();
  for (std::size_t c = 0; c < conditions; ++c) conds.push_back(numbered("c", c));

  auto& modules = doc["modules"] = nlohmann::json::array();
  for (std::size_t x = 0; x < params.modules; ++x) {
    nlohmann::json pre = nlohmann::json::array(), add = nlohmann::json::array(), del = nlohmann::json::array();
    for (auto c : detail::distinct(rng, conditions, 2)) pre.push_back(literal(c));
    const auto added = detail::distinct(rng, conditions, 1 + static_cast<std::size_t>(rng.below(2)));
    for (auto c : added) add.push_back(literal(c));
    for (auto c : detail::distinct(rng, conditions, 1, added)) del.push_back(literal(c));
    modules.push_back({{"name", numbered("m", x)}, {"pre", pre}, {"add", add}, {"del", del}});
  }

  auto& goals = doc["goals"] = nlohmann::json::array();
  std::size_t g = 0;
  for (auto c : detail::distinct(rng, conditions, std::min(params.goals, conditions)))
    goals.push_back({{"name", numbered("g", g++)}, {"literal", literal(c)}, {"priority", 1.0}});
  return doc;
}

// The loaded network. A generated file that fails validation is a bug here: it throws.
inline agent::Network random_network(const GeneratorParams& params) {
  auto loaded = agent::network_from_json(random_network_json(params));
  if (!loaded) throw std::logic_error("generated network is invalid: " + loaded.error().what());
  return std::move(loaded).value();
}

// A random situation: every condition true with probability 1/2.
inline agent::State random_state(const agent::Network& network, std::uint64_t seed) {
  agent::Rng rng(seed);
  agent::State s(network.conditions.size());
  for (std::size_t c = 0; c < s.size(); ++c) s.set(c, rng.bernoulli(0.5));
  return s;
}

}  // namespace sanrl::bench
