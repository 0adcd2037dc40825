#pragma once
// Conditions, literals and the state S(t) of the network (docs/algorithm.md §1).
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
// Packed in bits, the first 64 inline: the episode loop senses a state every tick, and a
// network of up to 64 conditions never allocates for it.
class State {
 public:
  State() = default;
  explicit State(std::size_t conditions)
      : size_(conditions), more_(conditions > 64 ? (conditions - 1) / 64 : 0, 0) {}

  [[nodiscard]] std::size_t size() const { return size_; }
  [[nodiscard]] bool condition(std::size_t c) const { return ((word(c / 64) >> (c % 64)) & 1U) != 0; }
  void set(std::size_t c, bool value) {
    std::uint64_t& w = c < 64 ? first_ : more_[c / 64 - 1];
    const std::uint64_t bit = std::uint64_t{1} << (c % 64);
    w = value ? (w | bit) : (w & ~bit);
  }
  [[nodiscard]] bool holds(LiteralIndex l) const { return condition(condition_of(l)) != is_negated(l); }

  friend bool operator==(const State&, const State&) = default;

  [[nodiscard]] std::size_t hash() const {
    std::uint64_t h = first_ * 0x9E3779B97F4A7C15ULL ^ size_;
    for (auto w : more_) h = (h ^ w) * 0x100000001B3ULL;
    return static_cast<std::size_t>(h ^ (h >> 29));
  }

 private:
  [[nodiscard]] std::uint64_t word(std::size_t w) const { return w == 0 ? first_ : more_[w - 1]; }

  std::size_t size_ = 0;
  std::uint64_t first_ = 0;
  std::vector<std::uint64_t> more_;
};

struct StateHash {
  std::size_t operator()(const State& s) const { return s.hash(); }
};

}  // namespace sanrl::agent
