// The run loop: a run's episodes on a worker, each stored as it ends, watched by the stream.
#include <chrono>
#include <cmath>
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
      if (!h->run || h->run->id != run.id) return;  // cancelled while queued
      world_doc = h->record.world;
      link = h->link;
      h->run->status = RunStatus::running;
    }
    store_.set_run_status(run.id, RunStatus::running);
    run.status = RunStatus::running;
    publish(id, FrameKind::run, run_frame(id, run), /*barrier=*/true);
    const auto& network = h->net->network();
    auto spec = worlds_.resolve(world_doc, "world", network, store_);
    if (!spec.ok()) throw std::runtime_error(spec.error().message);
    RunWorld run_world = spec.value()->make_run(link.get(), [h] { return h->cancel.load(); });
    agent::World& world = *run_world.world;
    const auto binding = agent::WorldBinding::bind(network, world).value();
    const auto mode = run.mode == storage::RunMode::train ? agent::EpisodeMode::train : agent::EpisodeMode::test;
    const std::string mode_name(storage::to_string(run.mode));
    auto goal_names = std::make_shared<std::vector<std::string>>();
    for (const auto& g : network.goals) goal_names->push_back(g.name);
    auto last_progress = Clock::now() - std::chrono::seconds(1);
    h->rates_at = {};  // ask the stream afresh: a client may have joined just before this run
    for (std::int64_t k = 0; k < run.episodes; ++k) {
      if (h->cancel) break;
      std::int64_t index = 0;
      {
        std::lock_guard lock(mutex_);
        index = h->record.episodes;
      }
      RunObserver observer(*this, *h, run_world, run.pace == storage::Pace::realtime, index);
      const auto result = agent::run_episode(*h->learner, world, binding,
                                             agent::mix_seed(h->record.seed, static_cast<std::uint64_t>(index)), mode,
                                             &observer);
      if (result.cancelled) break;  // run_episode had the learner put back what it changed
      if (k + 1 == run.episodes) observer.publish_final();
      // The values the episode changed, by name (and goal), with their counts.
      const auto changed = touched_rows(*h->learner);
      storage::EpisodeRecord e;
      e.agent_id = id;
      e.index = index;
      e.run_id = run.id;
      e.mode = run.mode;
      e.reward = result.reward;
      e.components = json::object();
      for (std::size_t g = 0; g < network.goals.size(); ++g) e.components[network.goals[g].name] = result.components[g];
      e.outcome = result.outcome;
      e.duration = result.duration;
      e.priorities = priorities_json(network, h->learner->priorities());
      e.decisions = static_cast<std::int64_t>(result.decisions);
      e.wasted_decisions = static_cast<std::int64_t>(result.wasted_decisions);
      e.ticks = static_cast<std::int64_t>(result.ticks);
      const auto t0 = Clock::now();
      store_.record_episode(e, changed);
      metrics_.db_write(std::chrono::duration<double>(Clock::now() - t0).count());
      metrics_.episode(id, mode_name);
      ++run.completed;
      {
        std::lock_guard lock(mutex_);
        h->record.episodes = index + 1;
        if (h->run) h->run->completed = run.completed;
      }
      if (frames_.has_subscribers(id)) {
        auto summary = std::make_shared<api::EpisodeSummary>();
        summary->agent_id = id;
        summary->index = index;
        summary->run_id = run.id;
        summary->mode = mode_name;
        summary->outcome = e.outcome;
        summary->reward = e.reward;
        summary->duration = e.duration;
        summary->decisions = e.decisions;
        summary->wall_time = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
        summary->components = result.components;
        summary->priorities = h->learner->priorities();
        summary->component_names = goal_names;
        frames_.publish(id, {FrameKind::episode, nullptr, std::move(summary), false});
      }
      // Progress at most 10 times a second; status changes are always sent.
      if (Clock::now() - last_progress >= std::chrono::milliseconds(100) && frames_.has_subscribers(id)) {
        last_progress = Clock::now();
        publish(id, FrameKind::run, run_frame(id, run));
      }
    }
    if (h->cancel) {
      std::lock_guard lock(mutex_);
      status = stopping_ ? RunStatus::interrupted : RunStatus::cancelled;  // a shutdown interrupts; a user cancels
    }
  } catch (const std::exception& ex) {
    status = RunStatus::failed;
    error = ex.what();
  }
  run.status = status;
  run.error = error;
  {
    // The final status is stored and the agent freed under one lock, as a run is created:
    // a client that reads the run as finished may start the next one at once.
    std::lock_guard lock(mutex_);
    try {
      store_.set_run_status(run.id, status, error);
      if (auto stored = store_.run(id, run.id)) run = *stored;  // with the finished_at it got
    } catch (...) {  // the database is gone: the run shows as interrupted at the next start
    }
    h->run.reset();
    h->cancel = false;
    --active_runs_;
  }
  publish(id, FrameKind::run, run_frame(id, run), /*barrier=*/true);
  runs_done_.notify_all();
}

}  // namespace sanrl::api
