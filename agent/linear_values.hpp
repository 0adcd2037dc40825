#pragma once
// Values over features (docs/algorithm.md §6.6): instead of a table entry per (state, module),
// one weight vector per module, Q(τ, x) = w_x · φ(τ), over the features φ(τ) of the
// conditions' truths τ: a bias, each truth, and the product of each pair of truths. A
// boolean state is the truths 0 and 1; a continuous network's decision gives its graded ones,
// so the value of hiding can grow with how near the enemy is, where a table sees only
// near or not.
#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace sanrl::agent {

class Network;

class LinearValues {
 public:
  LinearValues(std::size_t modules, std::size_t conditions);

  // 1 + n + n(n - 1)/2 features for n conditions.
  [[nodiscard]] static std::size_t feature_count(std::size_t conditions) {
    return 1 + conditions + conditions * (conditions - (conditions > 0 ? 1 : 0)) / 2;
  }
  // "@bias", then each condition's name, then "A*B" for each pair A before B.
  [[nodiscard]] static std::vector<std::string> feature_names(const Network& network);

  [[nodiscard]] std::size_t modules() const { return static_cast<std::size_t>(w_.rows()); }
  [[nodiscard]] std::size_t conditions() const { return conditions_; }
  [[nodiscard]] std::size_t features() const { return static_cast<std::size_t>(w_.cols()); }

  // φ(τ) into phi, which is resized to features().
  void features_of(std::span<const double> truths, Eigen::VectorXd& phi) const;
  // Q(τ, x) for the features of τ.
  [[nodiscard]] double value(const Eigen::VectorXd& phi, std::size_t x) const { return w_.row(static_cast<Eigen::Index>(x)).dot(phi); }
  // Q(τ, ·) added into out, scaled by weight (a per-goal learner sums its goals' rows).
  void add_row(const Eigen::VectorXd& phi, double weight, std::span<double> out) const;
  // The on-policy step towards target, normalised (NLMS): w_x ← w_x + a (target − w_x·φ) φ/(φ·φ).
  // The value at φ moves the fraction a of the way to the target, exactly as a table entry
  // does, whatever the number of features; with φ a single 1 it is the table's update.
  void update(std::size_t x, const Eigen::VectorXd& phi, double target, double a);

  // The weights: a row per module, a column per feature.
  [[nodiscard]] const Eigen::MatrixXd& weights() const { return w_; }
  Eigen::MatrixXd& weights() { return w_; }

  friend bool operator==(const LinearValues& a, const LinearValues& b) {
    return a.conditions_ == b.conditions_ && a.w_.rows() == b.w_.rows() && a.w_.cols() == b.w_.cols() && a.w_ == b.w_;
  }

 private:
  std::size_t conditions_;
  Eigen::MatrixXd w_;
};

}  // namespace sanrl::agent
