#pragma once
// The one estimate the experiments report: a mean with its spread, its sample size and a 95 %
// confidence interval. Means use the normal approximation; rates use Wilson's score interval.
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

namespace sanrl::experiments {

// z of a two-sided 95 % interval.
inline constexpr double k_z95 = 1.959963984540054;

struct Estimate {
  double mean = 0;
  double sd = 0;             // of the values (n − 1 in the denominator); for a rate, √(p (1 − p))
  std::size_t n = 0;
  double low = 0, high = 0;  // 95 % confidence interval
};

// Welford's running mean and variance: the learners' curves add one value at a time.
class RunningStats {
 public:
  void add(double v) {
    ++n_;
    const double d = v - mean_;
    mean_ += d / static_cast<double>(n_);
    m2_ += d * (v - mean_);
  }
  [[nodiscard]] std::size_t count() const { return n_; }
  [[nodiscard]] double mean() const { return mean_; }
  [[nodiscard]] double variance() const { return n_ > 1 ? m2_ / static_cast<double>(n_ - 1) : 0.0; }
  [[nodiscard]] Estimate estimate() const {
    const double sd = std::sqrt(variance());
    const double half = n_ > 1 ? k_z95 * std::sqrt(variance() / static_cast<double>(n_)) : 0.0;
    return {mean_, sd, n_, mean_ - half, mean_ + half};
  }

 private:
  std::size_t n_ = 0;
  double mean_ = 0, m2_ = 0;
};

inline Estimate estimate_of(std::span<const double> values) {
  RunningStats s;
  for (double v : values) s.add(v);
  return s.estimate();
}
inline Estimate estimate_of(const std::vector<double>& values) { return estimate_of(std::span<const double>(values)); }

// The fixed policies' measurement (evaluate.hpp) sums first, then takes the squares about the
// mean, with z = 1.96 as its documentation says: the same estimate by another route, kept so
// that `sanrl evaluate` prints the very digits it always has.
inline Estimate two_pass_estimate(std::span<const double> values, double z = 1.96) {
  Estimate e;
  e.n = values.size();
  if (values.empty()) return e;
  const auto n = static_cast<double>(values.size());
  for (double v : values) e.mean += v;
  e.mean /= n;
  double squares = 0;
  for (double v : values) squares += (v - e.mean) * (v - e.mean);
  e.sd = values.size() > 1 ? std::sqrt(squares / (n - 1)) : 0.0;
  const double half = z * e.sd / std::sqrt(n);
  e.low = e.mean - half;
  e.high = e.mean + half;
  return e;
}

// k successes in n trials: the rate and its Wilson score interval.
inline Estimate wilson(std::size_t k, std::size_t n) {
  if (n == 0) return {};
  const double z = k_z95, nn = static_cast<double>(n), p = static_cast<double>(k) / nn;
  const double centre = (p + z * z / (2 * nn)) / (1 + z * z / nn);
  const double half = z * std::sqrt(p * (1 - p) / nn + z * z / (4 * nn * nn)) / (1 + z * z / nn);
  return {p, std::sqrt(p * (1 - p)), n, centre - half, centre + half};
}

// a[r] − b[r] for each run r: two learners met the same episodes in run r, so their
// difference is estimated paired, without the episodes' own noise.
inline Estimate paired_difference(std::span<const double> a, std::span<const double> b) {
  std::vector<double> diff;
  for (std::size_t r = 0; r < a.size() && r < b.size(); ++r) diff.push_back(a[r] - b[r]);
  return estimate_of(diff);
}

}  // namespace sanrl::experiments
