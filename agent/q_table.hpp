#pragma once
// The learned value function Q(s, x): a table keyed by (state, module), starting at 0.
#include <cstddef>
#include <span>
#include <unordered_map>
#include <vector>

#include "agent/state.hpp"

namespace sanrl::agent {

class QTable {
 public:
  explicit QTable(std::size_t modules) : modules_(modules), zeros_(modules, 0.0) {}

  [[nodiscard]] std::size_t modules() const { return modules_; }
  [[nodiscard]] std::size_t states() const { return rows_.size(); }

  // Q(s, ·); all zeros for a state never updated.
  [[nodiscard]] std::span<const double> row(const State& s) const {
    auto it = rows_.find(s);
    return it == rows_.end() ? std::span<const double>(zeros_) : std::span<const double>(it->second);
  }
  [[nodiscard]] double value(const State& s, std::size_t x) const { return row(s)[x]; }
  double& at(const State& s, std::size_t x) {
    auto [it, inserted] = rows_.try_emplace(s, modules_, 0.0);
    return it->second[x];
  }
  [[nodiscard]] bool has(const State& s) const { return rows_.count(s) != 0; }
  void erase(const State& s) { rows_.erase(s); }

  // Rows in no particular order; sort by state for output.
  [[nodiscard]] const std::unordered_map<State, std::vector<double>, StateHash>& rows() const { return rows_; }

  friend bool operator==(const QTable&, const QTable&) = default;

 private:
  std::size_t modules_;
  std::vector<double> zeros_;
  std::unordered_map<State, std::vector<double>, StateHash> rows_;
};

}  // namespace sanrl::agent
