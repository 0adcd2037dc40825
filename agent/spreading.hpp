#pragma once
// Spreading activation and action selection (docs/algorithm.md §2).
//
// The link structures are fixed when a network is loaded. Successor and predecessor links
// run module -> literal -> module, so they are kept as compressed rows (module -> its
// literals, literal -> its modules) and a cycle is two passes over them (a link set M(j)
// shared by many modules costs O(|M(j)|), not O(|M(j)|²)). Conflictor links need the
// pairwise min(·, α_y) of step 6, so they are kept as explicit module pairs, ordered by the
// module they inhibit.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/state.hpp"

namespace sanrl::agent {

// Compressed rows of indices: row r is index[offset[r] .. offset[r + 1]). One contiguous
// array instead of a vector per row, so a pass over all rows streams through memory.
struct CompressedRows {
  std::vector<std::uint32_t> offset{0};
  std::vector<std::uint32_t> index;

  [[nodiscard]] std::size_t rows() const { return offset.size() - 1; }
  [[nodiscard]] std::span<const std::uint32_t> row(std::size_t r) const {
    return {index.data() + offset[r], index.data() + offset[r + 1]};
  }
  [[nodiscard]] std::size_t size(std::size_t r) const { return offset[r + 1] - offset[r]; }
};

class SpreadingNetwork {
 public:
  explicit SpreadingNetwork(Network network);

  [[nodiscard]] const Network& network() const { return net_; }
  [[nodiscard]] std::size_t module_count() const { return net_.modules.size(); }
  [[nodiscard]] std::size_t literal_count() const { return 2 * net_.conditions.size(); }
  // Module-to-module links (successor, predecessor, conflictor), counted per ordered pair.
  [[nodiscard]] std::size_t successor_links() const { return successor_links_; }
  [[nodiscard]] std::size_t conflictor_links() const { return conflicts_.size(); }

 private:
  friend class ActionSelector;

  // A conflictor link x -> y: some j in c_x ∩ d_y (x takes from y while j holds).
  struct ConflictorLink {
    std::uint32_t x, y;
    std::uint32_t begin, end;  // its literals in conflict_literals_
    std::int32_t reverse;      // index of the link y -> x, or -1
  };
  struct ConflictLiteral {
    LiteralIndex j;
    double weight;  // 1 / |U(j)| / |d_y|
  };

  Network net_;
  CompressedRows pre_, add_, del_;  // by module: c_x, a_x, d_x
  CompressedRows m_, a_, u_;        // by literal: M(j), A(j), U(j)
  std::vector<double> inv_pre_, inv_add_, inv_del_;  // 1/|c_x|, 1/|a_x|, 1/|d_x| (0 for empty lists)
  std::vector<double> inv_m_, inv_a_, inv_u_;        // 1/|M(j)|, 1/|A(j)|, 1/|U(j)| (0 for empty sets)
  std::vector<ConflictorLink> conflicts_;  // ordered by (y, x)
  std::vector<ConflictLiteral> conflict_literals_;
  // j ∈ c_x ∩ a_x: a module never spreads to itself, so this is taken back out of step 4.
  struct SelfLink {
    std::uint32_t x;
    LiteralIndex j;
    double weight;  // 1 / |A(j)| / |a_x|
  };
  std::vector<SelfLink> self_achieving_;
  std::size_t successor_links_ = 0;
};

// What one check of the candidates after a cycle found.
struct SelectionCheck {
  double theta = 0;                       // the threshold the candidates were checked against
  std::optional<std::size_t> selected;    // the module chosen, if any
  double activation = 0;                  // its α before the reset
  bool explored = false;                  // chosen by ε-exploration instead of the winner
};

struct Selection {
  std::size_t module = 0;
  bool explored = false;
  std::size_t cycles = 0;  // spreading cycles this decision took
  double theta = 0;        // the threshold θ the module's activation reached
  double activation = 0;   // the chosen module's α when it was chosen (it is then reset to 0)
  bool fallback = false;   // none reached θ within the bound: the most active executable one
};

// One agent's activation state over a shared SpreadingNetwork: α, θ, and the situation
// (everything that depends on S(t), the priorities and Q(s,·) but not on α).
class ActionSelector {
 public:
  static constexpr std::size_t k_max_cycles = 1000;

  explicit ActionSelector(std::shared_ptr<const SpreadingNetwork> network);

  // Back to rest: all activations 0, θ at its initial value.
  void reset();

  // Fixes the inputs of the cycles that follow; q_row is Q(s,·) (empty: no value function).
  void situate(const State& s, std::span<const double> priorities, std::span<const double> q_row = {});
  // The same with a truth value in [0, 1] per condition (Dorer's reading, docs/algorithm.md §6).
  // With every truth 0 or 1 it is situate(State) bit for bit.
  void situate_truths(std::span<const double> truth, std::span<const double> priorities,
                      std::span<const double> q_row = {});

  // Steps 1-8 once.
  void spread_cycle();

  // After a cycle: the executable modules with α >= θ are candidates; with none, θ decays.
  // A chosen module is reset to 0 and θ to its initial value.
  SelectionCheck check_candidates(double epsilon, Rng& rng);

  // Cycles until a module is chosen, at most k_max_cycles; nullopt when no module is
  // executable (then no cycle is run: nothing could ever be chosen) or none was chosen. With
  // fallback, none chosen within the bound means the executable module with the highest
  // activation (ties by rng): with strongly negative values every executable module can sit
  // at 0 while θ decays towards it without end.
  std::optional<Selection> decide(double epsilon, Rng& rng, bool fallback = false);

  // Another module than the selected winner runs (a learner overruled the choice): the winner
  // gets its activation back and the chosen one is reset, as a chosen module is.
  void override_choice(std::size_t winner, double winner_activation, std::size_t chosen);
  // The activation of the module that was chosen last, before its reset.
  [[nodiscard]] double chosen_activation() const { return chosen_activation_; }

  [[nodiscard]] const Eigen::VectorXd& activation() const { return alpha_; }
  [[nodiscard]] double theta() const { return theta_; }
  [[nodiscard]] bool executable(std::size_t x) const { return executable_mask_[static_cast<Eigen::Index>(x)] != 0; }
  // e_x: the product of x's preconditions' truths (1 or 0 with boolean conditions).
  [[nodiscard]] double executability(std::size_t x) const { return executability_[static_cast<Eigen::Index>(x)]; }
  [[nodiscard]] const std::vector<std::uint32_t>& executable_modules() const { return executable_; }
  [[nodiscard]] const SpreadingNetwork& network() const { return *net_; }

 private:
  struct ActiveConflict {
    std::uint32_t x, y;
    double weight;      // (δ/ζ) Σ_{j ∈ c_x ∩ d_y ∩ S} 1/|U(j)|/|d_y|
    bool mutual;        // y also holds a true precondition that x deletes
  };

  std::shared_ptr<const SpreadingNetwork> net_;
  Eigen::VectorXd alpha_;
  double theta_ = 0;
  double chosen_activation_ = 0;

  // The situation.
  Eigen::VectorXd executable_mask_;  // 1 or 0 per module: e_x reaches the executability threshold
  Eigen::VectorXd executability_;    // e_x per module
  Eigen::VectorXd external_input_;   // steps 1 + 2 − 3 + 7
  Eigen::VectorXd self_backward_;    // per module: what step 4 would give itself, per unit α
  // The literals that are false to some degree, the only ones that spread, with how false
  // (1 − τ(j)): one per condition when conditions are boolean, and then each weight is 1.
  std::vector<LiteralIndex> false_literals_;
  std::vector<double> falsity_;
  CompressedRows offering_;  // per false literal j (in that order): the x ∈ A(j) with e_x > 0
  std::vector<double> offering_weight_;  // their e_x, beside offering_.index
  std::vector<ActiveConflict> conflicts_;     // the links active in S, in order of y
  std::vector<std::uint32_t> executable_;

  // Per literal, written by the literal pass of a cycle and read by its module pass; a true
  // literal's entries stay 0 for the whole situation.
  std::vector<double> backward_, forward_;

  // Scratch, kept to avoid allocating per cycle or per situation.
  std::vector<double> truth_;  // situate(State)'s truths
  Eigen::VectorXd next_;
  std::vector<double> conflict_weight_, inhibition_;
};

}  // namespace sanrl::agent
