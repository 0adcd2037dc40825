#pragma once
// The host's own record of an agent (private to agent_host*.cpp).
#include <atomic>
#include <chrono>
#include <memory>
#include <optional>

#include "agent/learner.hpp"
#include "agent/spreading.hpp"
#include "api/agent_host.hpp"

namespace sanrl::api {

struct AgentHost::Hosted {
  storage::AgentRecord record;  // guarded by AgentHost::mutex_
  std::shared_ptr<const agent::SpreadingNetwork> net;
  agent::LearnerKind kind = agent::LearnerKind::san_rl;
  agent::LearnerParams params;
  std::unique_ptr<agent::Learner> learner;  // the run thread's while a run is active
  std::optional<storage::RunRecord> run;    // the active run, guarded by mutex_
  std::shared_ptr<WorldLink> link;          // a robot world's, guarded by mutex_
  std::atomic<bool> cancel{false};
  // When the last tick and decision frames were built, kept across episodes so that a run at
  // pace max, whose episodes last less than a frame period, is sampled all through its
  // episodes; and the rates the stream's clients want (all the run thread's).
  std::chrono::steady_clock::time_point last_tick_frame, last_decision_frame, rates_at;
  double tick_rate = 0, decision_rate = 0;
};

}  // namespace sanrl::api
