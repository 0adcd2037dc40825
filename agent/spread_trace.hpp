#pragma once
// A network seen thinking, with no learner: K spreading cycles from rest in one situation
// (`sanrl spread`, POST /v1/networks/spread), and the module chosen from rest in each state
// (the designer's "policy at rest", POST /v1/networks/policy). One implementation, so the
// CLI and the API give the same bytes for the same inputs.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <ostream>
#include <vector>

#include "agent/network.hpp"
#include "agent/spreading.hpp"

namespace sanrl::agent {

struct SpreadQuery {
  std::optional<State> state;       // the boolean spreading; without it, truth-valued over `truths`
  std::vector<double> truths;       // one per condition
  std::vector<double> priorities;   // one per goal
  long long cycles = 10;            // 1 to k_max_spread_cycles
  std::uint64_t seed = 0;           // of the tie-breaking RNG
};
inline constexpr long long k_max_spread_cycles = 100000;

// Writes {"cycles":[{"activation":{module: α, ...},"theta":θ,"selected":name|null}, ...]}
// and a newline, one cycle at a time (memory O(modules), not O(modules × cycles)). Stops early
// when the stream fails (the reader is gone), or when `stop` (asked every 64 cycles) says so:
// then it returns false and what it wrote is not a whole answer.
bool write_spread(std::ostream& out, const std::shared_ptr<const SpreadingNetwork>& network, const SpreadQuery& query,
                  const std::function<bool()>& stop = {});

// The decision from rest in one state, as an agent without values makes it (ε = 0, at most
// ActionSelector::k_max_cycles cycles, no fallback).
struct RestChoice {
  std::optional<std::size_t> module;  // none: nothing executable, or nothing reached θ in the bound
  std::size_t cycles = 0;             // the cycles it took (0 when nothing is executable)
  std::vector<std::uint32_t> executable;
};
RestChoice choose_at_rest(ActionSelector& selector, const State& state, const std::vector<double>& priorities, Rng& rng);

}  // namespace sanrl::agent
