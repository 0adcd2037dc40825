// The host among replicas: several daemons on one PostgreSQL database (docs/cluster.md).
// Each hosts every agent; a run executes on the one replica holding its lease, and the others
// mirror it from the database's messages (storage::Cluster), so that any replica answers for
// any agent. The heartbeat renews this replica's leases and claims runs whose lease expired.
#include <algorithm>
#include <set>
#include <thread>

#include "api/agent_host.hpp"
#include "api/frames.hpp"
#include "api/hosted.hpp"
#include "api/requests.hpp"
#include "api/values.hpp"

namespace sanrl::api {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

// A run as a message carries it (storage/postgres_store.cpp's notify_run).
storage::RunRecord run_from_message(const json& m) {
  storage::RunRecord r;
  r.id = m.at("id").get<std::int64_t>();
  r.agent_id = m.at("agent_id").get<std::int64_t>();
  r.mode = storage::run_mode_from_string(m.at("mode").get<std::string>()).value();
  r.pace = storage::pace_from_string(m.at("pace").get<std::string>()).value();
  r.episodes = m.at("episodes").get<std::int64_t>();
  r.completed = m.at("completed").get<std::int64_t>();
  r.status = storage::run_status_from_string(m.at("status").get<std::string>()).value();
  r.error = m.value("error", "");
  r.created_at = m.value("created_at", "");
  r.finished_at = m.value("finished_at", "");
  return r;
}

// A relayed stream is kept this long after its run ended elsewhere (or its last client here
// left): the run's last frames come through it after the database said it ended.
constexpr auto k_relay_grace = std::chrono::seconds(2);

}  // namespace

void AgentHost::cluster_loop() {
  const auto lease = std::chrono::duration<double>(cluster_->lease_seconds());
  // Renewed three times a lease, so that a heartbeat or two may be late; claims looked for a
  // few times a lease (and at once when a replica hands runs back).
  const auto renew_every = std::chrono::duration_cast<Clock::duration>(lease / 3);
  const auto claim_every = std::min<Clock::duration>(std::chrono::seconds(1),
                                                     std::chrono::duration_cast<Clock::duration>(lease / 4));
  auto next_renew = Clock::now(), next_claim = Clock::now();
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    const auto now = Clock::now();
    const bool claim = std::exchange(claim_now_, false) || now >= next_claim;
    lock.unlock();
    if (now >= next_renew) {
      next_renew = now + renew_every;
      // The runs held before the heartbeat: one of them missing from what it renewed was taken
      // over while this replica could not reach the database.
      std::vector<std::pair<std::int64_t, std::int64_t>> local;  // agent, run
      {
        std::lock_guard l(mutex_);
        for (const auto& [id, h] : agents_)
          if (h->run && !h->remote) local.emplace_back(id, h->run->id);
      }
      try {
        const auto held = cluster_->renew(cluster_url_);
        for (const auto& [agent, run] : local)
          if (std::find(held.begin(), held.end(), run) == held.end()) lease_lost(agent, run);
      } catch (const std::exception&) {  // the database is away: the next heartbeat tries again
      }
    }
    if (claim) {
      next_claim = now + claim_every;
      int free = 0;
      {
        std::lock_guard l(mutex_);
        const int workers = static_cast<int>(split_.workers ? split_.workers : std::max(1U, std::thread::hardware_concurrency()));
        // As many as it has free workers for, and one a look even when it has none, so that a
        // dead replica's runs never wait for a free worker somewhere (they queue as a started
        // run does); the others, looking as often, take the rest.
        free = stopping_ ? 0 : std::clamp(workers - active_runs_, 1, 4);
      }
      if (free > 0) {
        try {
          for (auto& c : cluster_->claim_runs(free)) adopt(std::move(c));
        } catch (const std::exception&) {
        }
      }
    }
    follow_streams();
    lock.lock();
    cluster_wake_.wait_for(lock, std::chrono::milliseconds(100), [&] { return stopping_ || claim_now_; });
  }
}

void AgentHost::on_cluster_message(const std::string& payload) {
  const json m = json::parse(payload, nullptr, false);
  if (m.is_discarded() || !m.is_object()) return;
  if (m.value("from", "") == cluster_->replica()) return;  // its own change, already applied
  const auto kind = m.value("kind", "");
  if (kind == "agent") {
    const auto id = m.at("id").get<std::int64_t>();
    if (m.contains("priorities")) {
      apply_priorities_from(id, m["priorities"], m.value("revision", std::int64_t{0}));
      return;
    }
    if (auto record = store_.agent(id)) reconcile_agent(*record);
    else drop_agent(id);
  } else if (kind == "network") {
    forget_network(m.value("name", ""));
  } else if (kind == "run") {
    mirror_run(run_from_message(m.at("run")), m.value("owner", ""), m.value("agent_episodes", std::int64_t{-1}));
  } else if (kind == "progress") {
    auto h = find(m.at("agent").get<std::int64_t>());
    if (!h) return;
    std::lock_guard lock(mutex_);
    if (h->run && h->remote && h->run->id == m.at("run").get<std::int64_t>()) {
      h->run->completed = std::max(h->run->completed, m.at("completed").get<std::int64_t>());
      h->record.episodes = std::max(h->record.episodes, m.at("agent_episodes").get<std::int64_t>());
    }
  } else if (kind == "cancel") {
    auto h = find(m.at("agent").get<std::int64_t>());
    if (!h) return;
    std::lock_guard lock(mutex_);
    if (h->run && !h->remote && h->run->id == m.at("run").get<std::int64_t>()) {
      h->cancel = true;
      if (h->link) h->link->interrupt();
    }
  }
}

void AgentHost::resync() {
  {
    // A network replaced while the listener was away is read again.
    std::lock_guard lock(networks_mutex_);
    network_documents_.clear();
  }
  std::set<std::int64_t> stored;
  for (auto& record : store_.agents()) {
    stored.insert(record.id);
    reconcile_agent(record);
  }
  std::vector<std::int64_t> gone;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, h] : agents_)
      if (!stored.contains(id)) gone.push_back(id);
  }
  for (const auto id : gone) drop_agent(id);
  // The runs: each unfinished one mirrored, and a mirrored one that is no longer unfinished let go.
  const auto unfinished = cluster_->unfinished_runs();
  std::set<std::int64_t> live;
  for (const auto& [run, owner] : unfinished) {
    live.insert(run.id);
    if (owner != cluster_->replica()) mirror_run(run, owner, -1);
  }
  std::lock_guard lock(mutex_);
  for (auto& [id, h] : agents_) {
    if (h->run && h->remote && !live.contains(h->run->id)) {
      h->finished_remote = std::max(h->finished_remote, h->run->id);
      h->run.reset();
      h->remote = false;
    }
  }
}

void AgentHost::reconcile_agent(const storage::AgentRecord& record) {
  auto h = find(record.id);
  if (!h) {
    auto built = build(record);
    if (!built.ok()) return;
    std::lock_guard lock(mutex_);
    if (agents_.contains(record.id)) return;  // hosted meanwhile (start-up, another message)
    agents_[record.id] = built.value();
    insert_by_id(by_id_, built.value());
    return;
  }
  bool priorities_changed = false;
  {
    std::lock_guard change(h->changes);
    if (h->deleted) return;
    std::lock_guard lock(mutex_);
    // Only a newer state of its priorities and world than the one here (a message of an older
    // change may arrive after a newer one was applied).
    if (record.revision > h->record.revision) {
      if (record.priorities != h->record.priorities) {
        auto w = h->learner->priorities();
        if (!apply_priorities(h->net->network(), record.priorities, "", w)) {
          (void)h->learner->set_priorities(w);
          h->record.priorities = record.priorities;
          priorities_changed = true;
        }
      }
      h->record.world = record.world;
      h->record.revision = record.revision;
    }
    // A run here is the truth of its agent's episode count; otherwise the database is.
    if (!h->run || h->remote) h->record.episodes = std::max(h->record.episodes, record.episodes);
    ++h->revision;
  }
  if (priorities_changed) publish(record.id, FrameKind::priorities, priorities_frame(record.id, record.priorities));
}

void AgentHost::apply_priorities_from(std::int64_t id, const json& priorities, std::int64_t revision) {
  auto h = find(id);
  if (!h) {
    if (auto record = store_.agent(id)) reconcile_agent(*record);
    return;
  }
  {
    std::lock_guard change(h->changes);
    if (h->deleted) return;
    auto w = h->learner->priorities();
    if (apply_priorities(h->net->network(), priorities, "", w)) return;  // not this network's: ignored
    std::lock_guard lock(mutex_);
    if (revision <= h->record.revision) return;  // this replica has a newer change already
    (void)h->learner->set_priorities(w);
    h->record.priorities = priorities_json(h->net->network(), w);
    h->record.revision = revision;
    ++h->revision;
  }
  publish(id, FrameKind::priorities, priorities_frame(id, priorities_json(h->net->network(), h->learner->priorities())));
}

void AgentHost::drop_agent(std::int64_t id) {
  auto h = find(id);
  if (!h) return;
  std::shared_ptr<WorldLink> link;
  {
    std::lock_guard change(h->changes);
    std::lock_guard lock(mutex_);
    if (h->run && !h->remote) return;  // its run here ends on its own (its writes now fail)
    h->deleted = true;
    link = std::move(h->link);
    agents_.erase(id);
    auto at = std::lower_bound(by_id_.begin(), by_id_.end(), id, [](const auto& a, std::int64_t v) { return a->record.id < v; });
    if (at != by_id_.end() && *at == h) by_id_.erase(at);
  }
  link.reset();
  frames_.end(id, "agent " + std::to_string(id) + " was deleted");
}

void AgentHost::mirror_run(const storage::RunRecord& run, const std::string& owner, std::int64_t agent_episodes) {
  auto h = find(run.agent_id);
  if (!h) {
    if (auto record = store_.agent(run.agent_id)) reconcile_agent(*record);
    h = find(run.agent_id);
    if (!h) return;
  }
  bool released = false;
  {
    std::lock_guard lock(mutex_);
    if (h->run && !h->remote) {
      // This replica's own run, reported as another's: it was taken over.
      if (h->run->id == run.id && !owner.empty() && owner != cluster_->replica() && !storage::is_final(run.status)) {
        h->lease_lost = true;
        h->cancel = true;
        if (h->link) h->link->interrupt();
      }
      return;
    }
    if (storage::is_final(run.status)) {
      if (h->run && h->run->id == run.id) {
        h->run.reset();
        h->remote = false;
      }
      h->finished_remote = std::max(h->finished_remote, run.id);
    } else if (run.id > h->finished_remote) {
      h->run = run;
      h->remote = true;
      h->owner = owner;
      released = owner.empty();
    }
    if (agent_episodes >= 0) h->record.episodes = std::max(h->record.episodes, agent_episodes);
  }
  if (released) {  // handed back by a replica that stopped: claimed now, not at the next look
    std::lock_guard lock(mutex_);
    claim_now_ = true;
    cluster_wake_.notify_all();
  }
}

void AgentHost::adopt(storage::Cluster::Claimed claimed) {
  auto run = claimed.run;
  auto h = find(run.agent_id);
  if (!h) {
    if (auto record = store_.agent(run.agent_id)) reconcile_agent(*record);
    h = find(run.agent_id);
  }
  if (!h || claimed.cancel_requested) {
    // Asked to be cancelled while no replica ran it: finished so, not resumed.
    try {
      store_.set_run_status(run.id, storage::RunStatus::cancelled);
    } catch (const std::exception&) {
    }
    if (h) {
      std::lock_guard lock(mutex_);
      if (h->run && h->run->id == run.id) h->run.reset();
      h->remote = false;
      h->finished_remote = std::max(h->finished_remote, run.id);
    }
    return;
  }
  bool give_back = false;
  {
    std::lock_guard change(h->changes);
    std::lock_guard lock(mutex_);
    if (stopping_ || (h->run && !h->remote)) {
      give_back = true;
    } else {
      h->run = run;
      h->remote = false;
      h->owner.clear();
      h->cancel = false;
      h->lease_lost = false;
      ++active_runs_;
    }
  }
  if (give_back) {
    try {
      cluster_->release_runs({run.id});
    } catch (const std::exception&) {
    }
    return;
  }
  metrics_.run_moved(Metrics::RunMove::claimed);
  if (logger_)
    logger_("info", "agent " + std::to_string(run.agent_id) + ": run " + std::to_string(run.id) + " claimed, resuming at " +
                        std::to_string(run.completed) + " of " + std::to_string(run.episodes) + " episodes");
  executor_.post([this, h, run] { execute_run(h, run); });
}

void AgentHost::lease_lost(std::int64_t agent, std::int64_t run) {
  auto h = find(agent);
  if (!h) return;
  std::lock_guard lock(mutex_);
  if (!h->run || h->remote || h->run->id != run) return;
  h->lease_lost = true;
  h->cancel = true;
  if (h->link) h->link->interrupt();
}

void AgentHost::follow_streams() {
  if (!relay_) return;
  const auto now = Clock::now();
  // The agents with a run elsewhere and a client here.
  std::map<std::int64_t, std::int64_t> wanted;  // agent -> run
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, h] : agents_)
      if (h->run && h->remote && !h->owner.empty() && frames_.has_subscribers(id)) wanted[id] = h->run->id;
  }
  for (const auto& [agent, run] : wanted) {
    auto& r = relayed_[agent];
    r.idle_since = {};
    std::optional<storage::Cluster::Owner> owner;
    try {
      owner = cluster_->owner_of(run);
    } catch (const std::exception&) {
    }
    if (owner && owner->url != r.url) {
      r.url = owner->url;
      relay_->follow(agent, r.url);
    }
  }
  for (auto it = relayed_.begin(); it != relayed_.end();) {
    auto& [agent, r] = *it;
    if (wanted.contains(agent)) {
      ++it;
      continue;
    }
    if (r.idle_since == Clock::time_point{}) r.idle_since = now;
    if (now - r.idle_since >= k_relay_grace || r.url.empty()) {
      if (!r.url.empty()) relay_->stop(agent);
      it = relayed_.erase(it);
    } else {
      ++it;
    }
  }
}

void AgentHost::write_retrying(Hosted& h, std::int64_t run_id, std::int64_t first_index,
                               const std::function<void()>& write) {
  auto backoff = std::chrono::milliseconds(50);
  for (bool logged = false;;) {
    try {
      write();
      return;
    } catch (const storage::StoreUnavailable& e) {
      if (!cluster_ || h.cancel) throw;
      if (!std::exchange(logged, true) && logger_)
        logger_("warn", "agent " + std::to_string(h.record.id) + ": the database is away; the run waits for it (" +
                            e.what() + ")");
    }
    std::this_thread::sleep_for(backoff);
    backoff = std::min(backoff * 2, std::chrono::milliseconds(2000));
    // The connection may have broken after the commit landed: then it is not written again.
    // Only while this replica holds the run is an episode of that index its own (after a
    // takeover it may be the other replica's).
    try {
      if (!cluster_->holds(run_id)) throw storage::LeaseLost("run " + std::to_string(run_id) + " is another replica's now");
      const auto got = store_.episodes(h.record.id, std::nullopt, first_index, 1);
      if (!got.empty() && got.front().index == first_index) return;
    } catch (const storage::StoreUnavailable&) {
    }
  }
}

}  // namespace sanrl::api
