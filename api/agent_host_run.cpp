// The run loop: a run's episodes on a worker, each stored as it ends, watched by the stream;
// a test run at pace max in a world that can be built more than once split over the workers
// (docs/runs.md).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <utility>
#include <thread>

#include "agent/episode.hpp"
#include "agent/random.hpp"
#include "api/agent_host.hpp"
#include "api/frames.hpp"
#include "api/hosted.hpp"
#include "api/values.hpp"

namespace sanrl::api {
namespace {
using Clock = std::chrono::steady_clock;
// A split run's worker stores once this many episodes have ended unstored; at most
// k_store_batch of them go in one transaction.
constexpr std::size_t k_store_every = 32;
constexpr std::size_t k_store_batch = 256;
}  // namespace

// Watches a running episode: stream frames, real-time pacing, cancellation.
class AgentHost::RunObserver final : public agent::EpisodeObserver {
 public:
  RunObserver(AgentHost& host, Hosted& hosted, const RunWorld& world, bool realtime, std::int64_t episode)
      : host_(host), hosted_(hosted), world_(world), realtime_(realtime && !world.paced_by_world), episode_(episode),
        started_(Clock::now()) {}

  void on_decision(const agent::State& s, const agent::Decision& d, std::span<const double> activation) override {
    const auto now = Clock::now();
    refresh_rates(now);
    if (hosted_.decision_rate <= 0) return;  // nobody watches decisions
    // The latest decision is kept and built into a frame no faster than the fastest client
    // takes them, so that at pace max the run thread builds tens, not thousands, a second.
    pending_.state = s;
    pending_.decision = d;
    pending_.activation.assign(activation.begin(), activation.end());
    pending_.time = world_.world->time();
    unpublished_decision_ = true;
    if (now - hosted_.last_decision_frame >= gate(hosted_.decision_rate)) publish_decision(now);
  }

  void on_tick(const agent::World&) override {
    const auto now = Clock::now();
    unpublished_tick_ = true;
    refresh_rates(now);
    // Built at twice the rate of the fastest client (at most 60 a second) and only when
    // someone watches; each client's own rate is applied by the server, the latest winning.
    if (hosted_.tick_rate > 0 && now - hosted_.last_tick_frame >= gate(hosted_.tick_rate)) {
      hosted_.last_tick_frame = now;
      publish_tick();
    }
    if (unpublished_decision_ && now - hosted_.last_decision_frame >= gate(hosted_.decision_rate)) publish_decision(now);
    if (realtime_) {
      const auto due = started_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(world_.world->time()));
      if (due > now) std::this_thread::sleep_until(due);
    }
  }

  [[nodiscard]] bool cancelled() const override { return hosted_.cancel.load(); }

  // The run's final tick and decision, if the gates held them back: at the end of a run at
  // pace max a watcher would otherwise be left with the robot short of where it stopped.
  void publish_final() {
    const auto id = hosted_.record.id;
    if (unpublished_tick_ && host_.frames_.wanted_rate(id, FrameKind::tick) > 0) publish_tick();
    if (unpublished_decision_ && host_.frames_.wanted_rate(id, FrameKind::decision) > 0) publish_decision(Clock::now());
  }

 private:
  static Clock::duration gate(double wanted_hz) {
    if (std::isinf(wanted_hz)) return Clock::duration::zero();  // a client takes every one
    const double hz = std::min(Subscription::k_max_hz, 2 * wanted_hz);
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  }

  // What the clients want, asked of the sink at most 20 times a second.
  void refresh_rates(Clock::time_point now) {
    if (now - hosted_.rates_at < std::chrono::milliseconds(50)) return;
    hosted_.rates_at = now;
    hosted_.tick_rate = host_.frames_.wanted_rate(hosted_.record.id, FrameKind::tick);
    hosted_.decision_rate = host_.frames_.wanted_rate(hosted_.record.id, FrameKind::decision);
  }

  void publish_tick() {
    const auto id = hosted_.record.id;
    host_.publish(id, FrameKind::tick, tick_frame(id, episode_, world_.world->time(), world_.tick_fields()));
    unpublished_tick_ = false;
  }

  void publish_decision(Clock::time_point now) {
    hosted_.last_decision_frame = now;
    unpublished_decision_ = false;
    const auto id = hosted_.record.id;
    host_.publish(id, FrameKind::decision,
                  decision_frame(id, episode_, pending_.time, hosted_.net->network(), pending_.state,
                                 pending_.activation, pending_.decision));
  }

  struct PendingDecision {
    agent::State state;
    agent::Decision decision;
    std::vector<double> activation;
    double time = 0;
  };

  AgentHost& host_;
  Hosted& hosted_;
  const RunWorld& world_;
  bool realtime_;
  std::int64_t episode_;
  Clock::time_point started_;
  bool unpublished_tick_ = false;      // a tick happened since the last tick frame
  bool unpublished_decision_ = false;  // pending_ is newer than the last decision frame
  PendingDecision pending_;
};

// An ended episode, as the run stores and streams it.
struct AgentHost::EpisodeOutcome {
  std::int64_t index = 0;
  agent::EpisodeResult result;
  std::vector<double> priorities;              // the ones it ran with
  std::vector<storage::QValueRecord> changed;  // the values it changed, by name (and goal), with their counts
  std::string mode_name;
  std::shared_ptr<const std::vector<std::string>> goal_names;
};

namespace {

// The lanes of a split run that do not hold its view watch only for a cancel.
class CancelObserver final : public agent::EpisodeObserver {
 public:
  explicit CancelObserver(const std::atomic<bool>& cancel) : cancel_(cancel) {}
  [[nodiscard]] bool cancelled() const override { return cancel_.load(std::memory_order_relaxed); }

 private:
  const std::atomic<bool>& cancel_;
};

std::shared_ptr<const std::vector<std::string>> goal_names_of(const agent::Network& network) {
  auto names = std::make_shared<std::vector<std::string>>();
  for (const auto& g : network.goals) names->push_back(g.name);
  return names;
}

}  // namespace

// A test run split over the workers. Episodes are dispatched one at a time in index order
// (each with the priorities in effect then), run by whichever job takes them, each job with a
// lane of its own (a world and a copy of the learner's values), and stored strictly in index
// order: an ended episode waits in `ended` until every one before it is stored.
struct AgentHost::SplitRun {
  struct Lane {
    RunWorld world;
    std::unique_ptr<agent::Learner> learner;
  };

  std::shared_ptr<Hosted> h;
  std::unique_ptr<ResolvedWorld> spec;
  agent::WorldBinding binding;
  std::uint64_t seed = 0;
  std::int64_t first = 0;  // the agent's episode count when the run began: the first index
  std::int64_t episodes = 0;
  std::string mode_name;
  std::shared_ptr<const std::vector<std::string>> goal_names;
  std::chrono::milliseconds slice{20};
  std::int64_t slice_episodes = 0;
  [[nodiscard]] Clock::time_point slice_end(Clock::time_point began) const { return began + slice; }

  std::mutex mutex;  // guards the members below
  std::int64_t next = 0;      // the next episode to dispatch, from 0
  std::int64_t stored = 0;    // how many are stored (a prefix)
  bool stop = false;          // nothing more is dispatched (a failure)
  std::string error;
  int jobs = 0;               // posted and not ended (parked ones included)
  // Jobs that found `backlog` episodes dispatched and not stored, the first of them still
  // running elsewhere: they wait off the pool until the storing catches up (or the run ends).
  int parked = 0;
  std::int64_t backlog = 1024;
  std::vector<std::unique_ptr<Lane>> lanes;  // free ones
  std::map<std::int64_t, EpisodeOutcome> ended;  // ended and not yet stored, by index from 0
  // Whether the first k_store_every unstored indices have all ended (the keys are unique and
  // from `stored` on); caller holds mutex.
  [[nodiscard]] bool head_ready() const {
    constexpr auto n = static_cast<std::int64_t>(k_store_every);
    return std::ssize(ended) >= n && std::next(ended.begin(), n - 1)->first == stored + n - 1;
  }

  // The stream's view of the run: the one lane that has it watches its episodes through a
  // RunObserver (tick and decision frames), the others only for a cancel. Taken for a slice,
  // so that the frame state in Hosted is only ever one thread's at a time.
  std::atomic<bool> watched{false};

  std::mutex commit;           // the storing turn: one thread stores and streams at a time
  storage::RunRecord run;      // guarded by commit (its `completed`)
  Clock::time_point last_progress = Clock::now() - std::chrono::seconds(1);  // guarded by commit
};

void AgentHost::execute_run(std::shared_ptr<Hosted> h, storage::RunRecord run) {
  using storage::RunStatus;
  const auto id = run.agent_id;
  RunStatus status = RunStatus::completed;
  std::string error;
  try {
    json world_doc;
    std::shared_ptr<WorldLink> link;
    {
      std::lock_guard lock(mutex_);
      if (!h->run || h->run->id != run.id || h->remote) return;  // cancelled while queued
      world_doc = h->record.world;
      link = h->link;
    }
    if (cluster_) {
      // The run may have been another replica's, or the agent trained by one since this one
      // last ran it: its episode count and values as committed are where the run goes on.
      auto fresh = store_.agent(id);
      if (!fresh) throw std::runtime_error("agent " + std::to_string(id) + " is gone");
      load_values(*h->learner, store_.q_values(id));
      // A robot's link belongs to the replica running it, for the length of the run.
      if (!link) link = connect(id, world_doc);
      std::lock_guard lock(mutex_);
      h->record.episodes = fresh->episodes;
      h->link = link;
    }
    {
      std::lock_guard lock(mutex_);
      h->run->status = RunStatus::running;
    }
    store_.set_run_status(run.id, RunStatus::running);
    run.status = RunStatus::running;
    publish(id, FrameKind::run, run_frame(id, run), /*barrier=*/true);
    const auto& network = h->net->network();
    auto spec = worlds_.resolve(world_doc, "world", network, store_);
    if (!spec.ok()) throw std::runtime_error(spec.error().message);
    const auto mode = run.mode == storage::RunMode::train ? agent::EpisodeMode::train : agent::EpisodeMode::test;
    const std::string mode_name(storage::to_string(run.mode));
    const auto goal_names = goal_names_of(network);

    // A run resumed after another replica's: the episodes it has left.
    const std::int64_t remaining = run.episodes - run.completed;
    if (mode == agent::EpisodeMode::test && run.pace == storage::Pace::max && spec.value()->replicable() &&
        remaining > 0) {
      // Split over the workers: the jobs posted here take it from now on, the last one ends it.
      auto split = std::make_shared<SplitRun>();
      split->h = h;
      split->binding = agent::WorldBinding::bind(network, *spec.value()->make_run(nullptr, [] { return false; }).world).value();
      split->spec = std::move(spec).value();
      split->episodes = remaining;
      split->mode_name = mode_name;
      split->goal_names = goal_names;
      split->slice = split_.slice;
      split->slice_episodes = std::max<std::int64_t>(split_.slice_episodes, 1);
      split->backlog = std::max<std::int64_t>(split_.backlog, 2);
      split->run = run;
      {
        std::lock_guard lock(mutex_);
        split->seed = h->record.seed;
        split->first = h->record.episodes;
      }
      unsigned workers = split_.workers;
      if (workers == 0) workers = std::clamp(std::thread::hardware_concurrency(), 1U, 8U);
      const int jobs = static_cast<int>(std::min<std::int64_t>(workers, remaining));
      split->jobs = jobs;
      h->rates_at = {};  // ask the stream afresh: a client may have joined just before this run
      for (int j = 0; j < jobs; ++j) executor_.post([this, split] { run_slice(split); });
      return;
    }

    RunWorld run_world = spec.value()->make_run(link.get(), [h] { return h->cancel.load(); });
    agent::World& world = *run_world.world;
    // Checked when the agent was made (ResolvedWorld::bind); should the world that runs disagree,
    // the run fails saying so rather than with a bad variant access.
    auto bound = agent::WorldBinding::bind(network, world);
    if (!bound.ok()) throw std::runtime_error("the network cannot run in this world: " + bound.error().what());
    const auto binding = std::move(bound).value();
    auto last_progress = Clock::now() - std::chrono::seconds(1);
    h->rates_at = {};  // ask the stream afresh: a client may have joined just before this run
    for (std::int64_t k = run.completed; k < run.episodes; ++k) {
      if (h->cancel) break;
      std::int64_t index = 0;
      {
        std::lock_guard lock(mutex_);
        index = h->record.episodes;
      }
      RunObserver observer(*this, *h, run_world, run.pace == storage::Pace::realtime, index);
      EpisodeOutcome e;
      e.index = index;
      e.result = agent::run_episode(*h->learner, world, binding,
                                    agent::mix_seed(h->record.seed, static_cast<std::uint64_t>(index)), mode,
                                    &observer);
      if (e.result.cancelled) break;  // run_episode had the learner put back what it changed
      if (k + 1 == run.episodes) observer.publish_final();
      e.changed = touched_rows(*h->learner);
      e.priorities = h->learner->priorities();
      e.mode_name = mode_name;
      e.goal_names = goal_names;
      store_episode(*h, run, e, last_progress);
    }
    if (h->cancel) {
      std::lock_guard lock(mutex_);
      status = stopping_ ? RunStatus::interrupted : RunStatus::cancelled;  // a shutdown interrupts; a user cancels
    }
  } catch (const storage::LeaseLost& ex) {
    h->lease_lost = true;
    error = ex.what();
  } catch (const std::exception& ex) {
    status = RunStatus::failed;
    error = ex.what();
  }
  finish_run(*h, std::move(run), status, error);
}

void AgentHost::store_episode(Hosted& h, storage::RunRecord& run, const EpisodeOutcome& o,
                              Clock::time_point& last_progress) {
  const auto e = episode_record(h, run, o);
  const auto t0 = Clock::now();
  write_retrying(h, run.id, e.index, [&] { store_.record_episode(e, o.changed); });
  metrics_.db_write(std::chrono::duration<double>(Clock::now() - t0).count());
  episode_stored(h, run, o, e, last_progress);
}

storage::EpisodeRecord AgentHost::episode_record(const Hosted& h, const storage::RunRecord& run,
                                                 const EpisodeOutcome& o) const {
  const auto id = run.agent_id;
  const auto& network = h.net->network();
  const auto& result = o.result;
  storage::EpisodeRecord e;
  e.agent_id = id;
  e.index = o.index;
  e.run_id = run.id;
  e.mode = run.mode;
  e.reward = result.reward;
  e.components = json::object();
  for (std::size_t g = 0; g < network.goals.size(); ++g) e.components[network.goals[g].name] = result.components[g];
  e.outcome = result.outcome;
  e.duration = result.duration;
  e.priorities = priorities_json(network, o.priorities);
  e.decisions = static_cast<std::int64_t>(result.decisions);
  e.wasted_decisions = static_cast<std::int64_t>(result.wasted_decisions);
  e.ticks = static_cast<std::int64_t>(result.ticks);
  return e;
}

void AgentHost::episode_stored(Hosted& h, storage::RunRecord& run, const EpisodeOutcome& o,
                               const storage::EpisodeRecord& e, Clock::time_point& last_progress) {
  const auto id = run.agent_id;
  const auto& result = o.result;
  metrics_.episode(id, o.mode_name);
  ++run.completed;
  {
    std::lock_guard lock(mutex_);
    h.record.episodes = o.index + 1;
    if (h.run) h.run->completed = run.completed;
  }
  if (frames_.has_subscribers(id)) {
    auto summary = std::make_shared<api::EpisodeSummary>();
    summary->agent_id = id;
    summary->index = o.index;
    summary->run_id = run.id;
    summary->mode = o.mode_name;
    summary->outcome = e.outcome;
    summary->reward = e.reward;
    summary->duration = e.duration;
    summary->decisions = e.decisions;
    summary->wall_time = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    summary->components = result.components;
    summary->priorities = o.priorities;
    summary->component_names = o.goal_names;
    frames_.publish(id, {FrameKind::episode, nullptr, std::move(summary), false});
  }
  // Progress at most 10 times a second; status changes are always sent.
  if (Clock::now() - last_progress >= std::chrono::milliseconds(100) && frames_.has_subscribers(id)) {
    last_progress = Clock::now();
    publish(id, FrameKind::run, run_frame(id, run));
  }
  // And to the other replicas 20 times a second, for what they show of the agent and its run.
  if (cluster_ && Clock::now() - h.last_progress_message >= std::chrono::milliseconds(50)) {
    h.last_progress_message = Clock::now();
    try {
      cluster_->notify(json{{"kind", "progress"},
                            {"from", cluster_->replica()},
                            {"agent", id},
                            {"run", run.id},
                            {"completed", run.completed},
                            {"agent_episodes", o.index + 1}}
                           .dump());
    } catch (const std::exception&) {  // the database is away: the next one tells
    }
  }
}

void AgentHost::run_slice(const std::shared_ptr<SplitRun>& split) {
  SplitRun& sr = *split;
  Hosted& h = *sr.h;
  std::unique_ptr<SplitRun::Lane> lane;
  bool watching = false, parked = false;
  const auto began = Clock::now();
  try {
    {
      std::lock_guard lock(sr.mutex);
      if (!sr.lanes.empty()) {
        lane = std::move(sr.lanes.back());
        sr.lanes.pop_back();
      }
    }
    if (!lane && !h.cancel) {
      lane = std::make_unique<SplitRun::Lane>();
      lane->world = sr.spec->make_run(nullptr, [&h] { return h.cancel.load(); });
      lane->learner = agent::clone_values(*h.learner);  // a test run changes none of h's values
    }
    // This slice watches its episodes for the stream if no other lane does.
    watching = lane && !sr.watched.exchange(true, std::memory_order_acq_rel);
    for (std::int64_t n = 0; lane;) {
      EpisodeOutcome e;
      std::int64_t k = 0;
      bool behind = false;
      {
        // Dispatch in index order, each episode with the priorities in effect now.
        std::lock_guard lock(sr.mutex);
        if (sr.stop || h.cancel || sr.next >= sr.episodes) break;
        if (sr.next - sr.stored >= sr.backlog) {
          // The storing is behind: help it, or, when the first unstored episode is still
          // running elsewhere, park until it is stored.
          behind = true;
          if (!sr.ended.contains(sr.stored)) {
            ++sr.parked;
            parked = true;
            break;
          }
        } else {
          k = sr.next++;
          e.priorities = h.learner->priorities();
        }
      }
      if (behind) {
        commit_ended(split, sr.slice_end(began), /*wait=*/true);
        if (Clock::now() - began >= sr.slice) break;
        continue;
      }
      e.index = sr.first + k;
      e.mode_name = sr.mode_name;
      e.goal_names = sr.goal_names;
      if (auto err = lane->learner->set_priorities(e.priorities)) throw std::runtime_error(err->what());
      const auto seed = agent::mix_seed(sr.seed, static_cast<std::uint64_t>(e.index));
      if (watching) {
        RunObserver observer(*this, h, lane->world, false, e.index);
        e.result = agent::run_episode(*lane->learner, *lane->world.world, sr.binding, seed, agent::EpisodeMode::test,
                                      &observer);
        if (!e.result.cancelled && k + 1 == sr.episodes) observer.publish_final();
      } else {
        CancelObserver observer(h.cancel);
        e.result = agent::run_episode(*lane->learner, *lane->world.world, sr.binding, seed, agent::EpisodeMode::test,
                                      &observer);
      }
      if (e.result.cancelled) break;  // never stored: the ones after it are not either
      bool store_now = false;
      {
        std::lock_guard lock(sr.mutex);
        sr.ended.emplace(k, std::move(e));
        // A few at a time, in one commit (the rest when the slice ends).
        store_now = sr.head_ready();
      }
      if (store_now) commit_ended(split, sr.slice_end(began));
      // The worker goes back to the pool now and then: the job is posted again below.
      if (++n >= sr.slice_episodes || Clock::now() - began >= sr.slice) break;
    }
  } catch (const std::exception& ex) {
    std::lock_guard lock(sr.mutex);
    sr.stop = true;
    if (sr.error.empty()) sr.error = ex.what();
  }
  if (watching) sr.watched.store(false, std::memory_order_release);
  bool again = false, last = false;
  int unpark = 0;
  {
    std::lock_guard lock(sr.mutex);
    if (lane) sr.lanes.push_back(std::move(lane));
    if (parked) return;  // posted again by the storing (commit_ended) or by the run's end
  }
  // Within the slice while others are storing, and to the end when this job ends.
  commit_ended(split, sr.slice_end(began));
  {
    std::lock_guard lock(sr.mutex);
    again = !sr.stop && !h.cancel && sr.next < sr.episodes;
    if (!again) {
      last = --sr.jobs == 0;
      unpark = std::exchange(sr.parked, 0);  // they see the end and end too
    }
  }
  if (again) {
    executor_.post([this, split] { run_slice(split); });
    return;
  }
  for (int i = 0; i < unpark; ++i) executor_.post([this, split] { run_slice(split); });
  if (!last) return;
  commit_ended(split, std::nullopt, /*wait=*/true);  // every job has ended: what is left, all of it
  // The last job of the run: every other one has ended and stored what it could.
  using storage::RunStatus;
  RunStatus status = RunStatus::completed;
  std::string error;
  {
    std::lock_guard lock(sr.mutex);
    error = sr.error;
    sr.ended.clear();  // after a gap (a cancelled episode): never stored
    sr.lanes.clear();
  }
  if (!error.empty()) {
    status = RunStatus::failed;
  } else if (h.cancel) {
    std::lock_guard lock(mutex_);
    status = stopping_ ? RunStatus::interrupted : RunStatus::cancelled;
  }
  storage::RunRecord run;
  {
    std::lock_guard commit(sr.commit);
    run = sr.run;
  }
  finish_run(h, std::move(run), status, error);
}

void AgentHost::commit_ended(const std::shared_ptr<SplitRun>& split, std::optional<Clock::time_point> until,
                             bool wait) {
  SplitRun& sr = *split;
  int unpark = 0;
  bool stored_once = false;
  for (bool timed_out = false; !timed_out;) {
    // One thread stores at a time; the others go on running episodes (or wait, at the end).
    std::unique_lock commit(sr.commit, std::try_to_lock);
    if (!commit.owns_lock()) {
      if (!wait) break;
      commit.lock();
    }
    for (;;) {
      // The ended episodes at the head, in index order, stored in one transaction: an episode
      // of the paper map takes less time than a commit of its own.
      std::vector<EpisodeOutcome> batch;
      {
        std::lock_guard lock(sr.mutex);
        if (sr.stop) break;
        // After the first batch of this call, only full ones: a worker that keeps storing what
        // the others end one by one would commit each alone.
        if (stored_once && !wait && !sr.head_ready()) break;
        for (auto it = sr.ended.find(sr.stored + static_cast<std::int64_t>(batch.size()));
             it != sr.ended.end() && batch.size() < k_store_batch;
             it = sr.ended.find(sr.stored + static_cast<std::int64_t>(batch.size()))) {
          batch.push_back(std::move(it->second));
          sr.ended.erase(it);
        }
      }
      if (batch.empty()) break;
      std::vector<storage::Store::EpisodeWrite> writes;
      writes.reserve(batch.size());
      for (const auto& o : batch) writes.push_back({episode_record(*sr.h, sr.run, o), o.changed});
      try {
        const auto t0 = Clock::now();
        write_retrying(*sr.h, sr.run.id, writes.front().episode.index, [&] { store_.record_episodes(writes); });
        metrics_.db_write(std::chrono::duration<double>(Clock::now() - t0).count());
      } catch (const std::exception& ex) {
        if (dynamic_cast<const storage::LeaseLost*>(&ex)) sr.h->lease_lost = true;
        std::lock_guard lock(sr.mutex);
        sr.stop = true;
        if (sr.error.empty()) sr.error = ex.what();
        break;
      }
      for (std::size_t i = 0; i < batch.size(); ++i) episode_stored(*sr.h, sr.run, batch[i], writes[i].episode, sr.last_progress);
      stored_once = true;
      {
        std::lock_guard lock(sr.mutex);
        sr.stored += static_cast<std::int64_t>(batch.size());
        if (sr.parked > 0 && sr.next - sr.stored < sr.backlog / 2) unpark += std::exchange(sr.parked, 0);
      }
      if (until && Clock::now() >= *until) {
        timed_out = true;  // the worker goes back to its slice; the rest is stored by the next call
        break;
      }
    }
    commit.unlock();
    // One that ended while this thread stored and found it storing: stored now, not lost.
    std::lock_guard lock(sr.mutex);
    if (sr.stop || !sr.ended.contains(sr.stored) || (stored_once && !wait && !sr.head_ready())) break;
  }
  for (int i = 0; i < unpark; ++i) executor_.post([this, split] { run_slice(split); });
}

void AgentHost::finish_run(Hosted& h, storage::RunRecord run, storage::RunStatus status, const std::string& error) {
  const auto id = run.agent_id;
  std::shared_ptr<WorldLink> link;  // a robot's link opened for this run (among replicas)
  bool stopping = false;
  {
    std::lock_guard lock(mutex_);
    stopping = stopping_;
    if (cluster_) link = std::move(h.link);
  }
  if (h.lease_lost || (cluster_ && status == storage::RunStatus::interrupted && stopping)) {
    // Another replica has it now, or will at once: this one writes nothing of it but, on a
    // graceful stop, the handing back (queued, no owner: claimed now, not when the lease ends).
    const bool lost = h.lease_lost;
    metrics_.run_moved(lost ? Metrics::RunMove::lease_lost : Metrics::RunMove::handed_back);
    if (!lost) {
      try {
        cluster_->release_runs({run.id});
      } catch (const std::exception&) {  // the database is away: the lease ends by itself
      }
    }
    if (logger_)
      logger_(lost ? "warn" : "info", "agent " + std::to_string(id) + ": run " + std::to_string(run.id) +
                                          (lost ? " was taken over by another replica" : " handed back to the other replicas") +
                                          " at " + std::to_string(run.completed) + " episodes");
    link.reset();
    {
      std::lock_guard lock(mutex_);
      h.run.reset();
      h.cancel = false;
      h.lease_lost = false;
    }
    if (lost) {  // shown as the replica that has it now reports it (or gone, with its agent)
      try {
        if (auto now = store_.run(id, run.id)) {
          const auto owner = cluster_->owner_of(run.id);
          mirror_run(*now, owner ? owner->replica : "", -1);
        } else if (!store_.agent(id)) {
          drop_agent(id);
        }
      } catch (const std::exception&) {
      }
    }
    std::lock_guard lock(mutex_);
    --active_runs_;
    runs_done_.notify_all();
    return;
  }
  link.reset();
  run.status = status;
  run.error = error;
  // A failure is the operator's to see too, not only the run's `error` (a full disk, a lost database).
  if (status == storage::RunStatus::failed && logger_)
    logger_("error", "agent " + std::to_string(id) + ": run " + std::to_string(run.id) + " failed: " + error);
  {
    // The final status is stored and the agent freed under one lock, as a run is created:
    // a client that reads the run as finished may start the next one at once.
    std::lock_guard lock(mutex_);
    try {
      store_.set_run_status(run.id, status, error);
      if (auto stored = store_.run(id, run.id)) run = *stored;  // with the finished_at it got
    } catch (...) {  // the database is gone: the run shows as interrupted at the next start
    }
    h.run.reset();
    h.cancel = false;
  }
  publish(id, FrameKind::run, run_frame(id, run), /*barrier=*/true);
  // Last, and nothing of the host touched after it: a shutdown that sees no active run may
  // destroy the host (and the sink) at once, while this worker is still returning.
  std::lock_guard lock(mutex_);
  --active_runs_;
  runs_done_.notify_all();
}

}  // namespace sanrl::api
