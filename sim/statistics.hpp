#pragma once
// The few statistics the experiments report: means with normal-approximation 95 % CIs,
// and Wilson intervals for rates.
#include <cmath>
#include <cstddef>
#include <utility>
#include <vector>

namespace sanrl::sim {

struct Estimate {
  double mean = 0;
  double low = 0, high = 0;  // 95 % confidence interval
  std::size_t n = 0;
};

// Welford's running mean and variance.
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
    const double half = n_ > 1 ? 1.959963984540054 * std::sqrt(variance() / static_cast<double>(n_)) : 0.0;
    return {mean_, mean_ - half, mean_ + half, n_};
  }

 private:
  std::size_t n_ = 0;
  double mean_ = 0, m2_ = 0;
};

inline Estimate estimate_of(const std::vector<double>& values) {
  RunningStats s;
  for (double v : values) s.add(v);
  return s.estimate();
}

// k successes in n trials: the rate and its Wilson score interval.
inline Estimate wilson(std::size_t k, std::size_t n) {
  if (n == 0) return {};
  const double z = 1.959963984540054, nn = static_cast<double>(n), p = static_cast<double>(k) / nn;
  const double centre = (p + z * z / (2 * nn)) / (1 + z * z / nn);
  const double half = z * std::sqrt(p * (1 - p) / nn + z * z / (4 * nn * nn)) / (1 + z * z / nn);
  return {p, centre - half, centre + half, n};
}

}  // namespace sanrl::sim
