#include "agent/linear_values.hpp"

#include <algorithm>

#include "agent/network.hpp"

namespace sanrl::agent {

LinearValues::LinearValues(std::size_t modules, std::size_t conditions)
    : conditions_(conditions),
      w_(Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(modules), static_cast<Eigen::Index>(feature_count(conditions)))) {}

std::vector<std::string> LinearValues::feature_names(const Network& network) {
  const auto& c = network.conditions;
  std::vector<std::string> names{"@bias"};  // "@": in no condition's name
  for (const auto& condition : c) names.push_back(condition);
  for (std::size_t i = 0; i < c.size(); ++i)
    for (std::size_t j = i + 1; j < c.size(); ++j) names.push_back(c[i] + "*" + c[j]);
  return names;
}

void LinearValues::features_of(std::span<const double> truths, Eigen::VectorXd& phi) const {
  phi.resize(static_cast<Eigen::Index>(features()));
  Eigen::Index k = 0;
  phi[k++] = 1.0;
  const std::size_t n = std::min(truths.size(), conditions_);
  for (std::size_t i = 0; i < conditions_; ++i) phi[k++] = i < n ? truths[i] : 0.0;
  for (std::size_t i = 0; i < conditions_; ++i)
    for (std::size_t j = i + 1; j < conditions_; ++j) phi[k++] = i < n && j < n ? truths[i] * truths[j] : 0.0;
}

void LinearValues::add_row(const Eigen::VectorXd& phi, double weight, std::span<double> out) const {
  const Eigen::VectorXd q = w_ * phi;
  for (std::size_t x = 0; x < out.size() && x < modules(); ++x) out[x] += weight * q[static_cast<Eigen::Index>(x)];
}

void LinearValues::update(std::size_t x, const Eigen::VectorXd& phi, double target, double a) {
  auto w = w_.row(static_cast<Eigen::Index>(x));
  const double error = target - w.dot(phi);
  w += (a * error / phi.squaredNorm()) * phi.transpose();  // φ·φ ≥ 1: the bias
}

}  // namespace sanrl::agent
