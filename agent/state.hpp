#pragma once
// Conditions, literals and the state S(t) of the network (ALGORITHM.md §1).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace sanrl::agent {

// A literal is a condition or its negation, numbered 2c (c) and 2c+1 (!c), so the
// literal sets of a network index dense vectors.
using LiteralIndex = std::uint32_t;

constexpr LiteralIndex literal_of(std::size_t condition, bool negated) {
  return static_cast<LiteralIndex>(2 * condition + (negated ? 1U : 0U));
}
constexpr std::size_t condition_of(LiteralIndex l) { return l / 2; }
constexpr bool is_negated(LiteralIndex l) { return (l & 1U) != 0; }
constexpr LiteralIndex negation_of(LiteralIndex l) { return l ^ 1U; }

// The truth value of every condition; for each condition exactly one of c, !c holds.
class State {
 public:
  State() = default;
  explicit State(std::size_t conditions) : truth_(conditions, 0) {}

  [[nodiscard]] std::size_t size() const { return truth_.size(); }
  [[nodiscard]] bool condition(std::size_t c) const { return truth_[c] != 0; }
  void set(std::size_t c, bool value) { truth_[c] = value ? 1 : 0; }
  [[nodiscard]] bool holds(LiteralIndex l) const { return condition(condition_of(l)) != is_negated(l); }

  friend bool operator==(const State&, const State&) = default;

  [[nodiscard]] std::size_t hash() const {
    std::size_t h = 1469598103934665603ULL;
    for (auto b : truth_) h = (h ^ b) * 1099511628211ULL;
    return h ^ truth_.size();
  }

 private:
  std::vector<std::uint8_t> truth_;
};

struct StateHash {
  std::size_t operator()(const State& s) const { return s.hash(); }
};

}  // namespace sanrl::agent
