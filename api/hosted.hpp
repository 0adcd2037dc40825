#pragma once
// The host's own record of an agent (private to agent_host*.cpp).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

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
  // On a database shared by replicas (docs/cluster.md), guarded by mutex_: `run` may be a run
  // another replica executes (remote), mirrored from its messages; `owner` is that replica.
  // lease_lost: this replica's run was taken over by another one (it writes nothing more).
  // finished_remote: the newest remote run seen finished (a late message of it is stale).
  bool remote = false;
  std::string owner;
  std::atomic<bool> lease_lost{false};
  std::int64_t finished_remote = 0;
  std::chrono::steady_clock::time_point last_progress_message;  // the run thread's
  // One change at a time of the agent's priorities, world or existence, each whole: read,
  // store, swap in and publish; a run starts between two changes. Taken before
  // AgentHost::mutex_, never after it.
  std::mutex changes;
  bool deleted = false;  // guarded by changes: a change that waited for a delete finds it gone
  // The agent as served (GET, the list), kept until what it shows changes; guarded by
  // AgentHost::mutex_. Changes the host makes (priorities, world) bump `revision`; the run
  // thread's (episodes, run progress) are seen by comparing what the text was made from.
  struct Shown {
    std::uint64_t revision = 0;
    std::int64_t episodes = -1, run_id = 0, run_completed = 0;
    int run_status = -1;  // none
    bool operator==(const Shown&) const = default;
  };
  std::uint64_t revision = 0;
  Shown shown;
  std::shared_ptr<const std::string> text;
  // When the last tick and decision frames were built, kept across episodes so that a run at
  // pace max, whose episodes last less than a frame period, is sampled all through its
  // episodes; and the rates the stream's clients want (all the run thread's).
  std::chrono::steady_clock::time_point last_tick_frame, last_decision_frame, rates_at;
  double tick_rate = 0, decision_rate = 0;
};

// Keeps the hosted agents in id order, as the list serves them: two creates (or a create and
// another replica's message) may store their agents in one order and host them in the other.
inline void AgentHost::insert_by_id(std::vector<std::shared_ptr<Hosted>>& by_id, std::shared_ptr<Hosted> h) {
  auto at = std::upper_bound(by_id.begin(), by_id.end(), h->record.id,
                             [](std::int64_t v, const auto& a) { return v < a->record.id; });
  by_id.insert(at, std::move(h));
}

}  // namespace sanrl::api
