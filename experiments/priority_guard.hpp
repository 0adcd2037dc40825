#pragma once
// Reconfiguring a trained policy for a while: the priorities set on construction, the previous
// ones back on scope exit, so a sweep never leaves a learner at its last point.
#include <stdexcept>
#include <vector>

#include "agent/policy.hpp"

namespace sanrl::experiments {

class ScopedPriorities {
 public:
  // std::logic_error when the policy refuses them (the experiments build only valid ones).
  ScopedPriorities(agent::Policy& policy, const std::vector<double>& priorities)
      : policy_(policy), previous_(policy.priorities()) {
    if (auto err = policy_.set_priorities(priorities)) throw std::logic_error(err->what());
  }
  ~ScopedPriorities() { (void)policy_.set_priorities(previous_); }
  ScopedPriorities(const ScopedPriorities&) = delete;
  ScopedPriorities& operator=(const ScopedPriorities&) = delete;

 private:
  agent::Policy& policy_;
  std::vector<double> previous_;
};

}  // namespace sanrl::experiments
