// A test run split over the workers (docs/runs.md), through the REST contract: the same
// episodes for any split and as the sequential loop runs them, a cancel or a shutdown that
// leaves a stored prefix, and the priorities each episode takes when it is dispatched.
// No timed assertion: a test waits for a state (a run finished, episodes stored), never for
// a time.
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "api/agent_host.hpp"
#include "api/metrics.hpp"
#include "api/router.hpp"
#include "api/stream.hpp"
#include "api/worlds.hpp"
#include "storage/store.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using namespace sanrl;

// The daemon's pool in small: `threads` threads taking the jobs in the order posted.
class ThreadPool final : public api::Executor {
 public:
  explicit ThreadPool(unsigned threads) {
    for (unsigned i = 0; i < threads; ++i) threads_.emplace_back([this] { work(); });
  }
  ~ThreadPool() override {
    {
      std::lock_guard lock(mutex_);
      done_ = true;
    }
    ready_.notify_all();
    for (auto& t : threads_) t.join();
  }
  void post(std::function<void()> job) override {
    {
      std::lock_guard lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    ready_.notify_one();
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> job;
      {
        std::unique_lock lock(mutex_);
        ready_.wait(lock, [&] { return done_ || !jobs_.empty(); });
        if (jobs_.empty()) return;  // done, and every job ran
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }

  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> jobs_;
  bool done_ = false;
  std::vector<std::thread> threads_;
};

// Jobs kept until the test runs them, one at a time, on its own thread.
class QueuedExecutor final : public api::Executor {
 public:
  void post(std::function<void()> job) override { jobs_.push_back(std::move(job)); }
  bool run_one() {
    if (jobs_.empty()) return false;
    auto job = std::move(jobs_.front());
    jobs_.pop_front();
    job();
    return true;
  }
  void drain() {
    while (run_one()) {
    }
  }

 private:
  std::deque<std::function<void()>> jobs_;
};

// Every frame, in the order published.
class RecordingSink final : public api::FrameSink {
 public:
  [[nodiscard]] bool has_subscribers(std::int64_t) const override { return true; }
  // Every decision frame for a test that sets it, else no tick or decision frame.
  [[nodiscard]] double wanted_rate(std::int64_t, api::FrameKind kind) const override {
    return kind == api::FrameKind::decision ? decision_rate : 0;
  }
  double decision_rate = 0;
  void publish(std::int64_t agent, api::Frame frame) override {
    const auto text = frame.episode ? api::episode_frame(*frame.episode) : *frame.text;
    std::lock_guard lock(mutex_);
    frames_.push_back({agent, frame.kind, json::parse(text)});
  }
  void end(std::int64_t, const std::string&) override {}

  struct Recorded {
    std::int64_t agent;
    api::FrameKind kind;
    json frame;
  };
  [[nodiscard]] std::vector<json> of(std::int64_t agent, api::FrameKind kind) const {
    std::lock_guard lock(mutex_);
    std::vector<json> out;
    for (const auto& r : frames_)
      if (r.agent == agent && r.kind == kind) out.push_back(r.frame);
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<Recorded> frames_;
};

// "sim-once": the simulator on a stored map, as a world that cannot be built twice (as a
// robot's cannot): its test runs take the sequential loop, the reference for the split ones.
class SequentialResolved final : public api::ResolvedWorld {
 public:
  SequentialResolved(std::unique_ptr<api::ResolvedWorld> inner, json document)
      : inner_(std::move(inner)), document_(std::move(document)) {}
  [[nodiscard]] const json& document() const override { return document_; }
  [[nodiscard]] agent::Result<agent::WorldBinding> bind(const agent::Network& network) const override {
    return inner_->bind(network);
  }
  [[nodiscard]] api::RunWorld make_run(api::WorldLink* link, std::function<bool()> cancelled) const override {
    return inner_->make_run(link, std::move(cancelled));
  }

 private:
  std::unique_ptr<api::ResolvedWorld> inner_;
  json document_;
};

class SequentialSimKind final : public api::WorldKind {
 public:
  [[nodiscard]] std::string_view name() const override { return "sim-once"; }
  [[nodiscard]] api::Expected<std::unique_ptr<api::ResolvedWorld>> resolve(const json& world, const std::string& path,
                                                                          const agent::Network& network,
                                                                          storage::Store& store) const override {
    json sim = world;
    sim["kind"] = "sim";
    auto inner = api::builtin_world_kinds().resolve(sim, path, network, store);
    if (!inner.ok()) return inner.error();
    return std::unique_ptr<api::ResolvedWorld>(std::make_unique<SequentialResolved>(std::move(inner).value(), world));
  }
};

api::WorldKinds kinds_with_sequential_sim() {
  api::WorldKinds kinds;
  kinds.add(std::make_unique<SequentialSimKind>());
  return kinds;
}

json agent_body(const std::string& kind, const std::string& learner = "san-rl") {
  if (kind == "symbolic")
    return {{"name", "clerk"}, {"network", "office"}, {"learner", learner},
            {"world", {{"kind", "symbolic"}, {"domain", "office"}}}, {"seed", 77}};
  return {{"name", "scout"}, {"network", "navigation"}, {"learner", learner},
          {"world", {{"kind", kind}, {"map", "paper"}}}, {"seed", 2002}};
}

// A daemon in small: a host over a fresh store, its runs on `executor`.
template <class Executor>
class Host {
 public:
  template <class... Args>
  explicit Host(api::AgentHost::SplitOptions split, Args&&... args)
      : store_(storage::open_store(dir_.path() + "/sanrl.db")),
        worlds_(kinds_with_sequential_sim()),
        executor_(std::forward<Args>(args)...),
        host_(*store_, executor_, sink_, metrics_, worlds_) {
    host_.set_split_options(split);
    host_.start();
  }

  api::Response request(const std::string& method, const std::string& target, const json& body = nullptr) {
    api::Request r;
    r.method = method;
    r.target = target;
    if (!body.is_null()) {
      r.body = body.dump();
      r.content_type = "application/json";
    }
    return api::handle_request(r, host_, metrics_, options_);
  }
  json call(const std::string& method, const std::string& target, const json& body = nullptr) {
    const auto r = request(method, target, body);
    EXPECT_LT(r.status, 300) << method << " " << target << ": " << r.body;
    return json::parse(r.body);
  }

  std::int64_t create(const json& body) { return call("POST", "/v1/agents", body)["id"].template get<std::int64_t>(); }
  static std::string path(std::int64_t id) { return "/v1/agents/" + std::to_string(id); }
  std::int64_t start(std::int64_t id, const std::string& mode, std::int64_t episodes) {
    return call("POST", path(id) + "/runs", {{"mode", mode}, {"episodes", episodes}})["id"].template get<std::int64_t>();
  }
  json run(std::int64_t id, std::int64_t run) { return call("GET", path(id) + "/runs/" + std::to_string(run)); }
  // Until the run has ended (the thread pool runs it meanwhile).
  json wait(std::int64_t id, std::int64_t r) {
    for (;;) {
      auto got = run(id, r);
      const auto status = got["status"].template get<std::string>();
      if (status != "queued" && status != "running") return got;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  std::int64_t episode_count(std::int64_t id) { return call("GET", path(id))["episodes"].template get<std::int64_t>(); }
  // Every stored episode of the mode, a page at a time.
  json episodes(std::int64_t id, const std::string& mode) {
    json all = json::array();
    for (;;) {
      const auto page = call("GET", path(id) + "/episodes?mode=" + mode + "&limit=1000&offset=" + std::to_string(all.size()))["items"];
      if (page.empty()) return all;
      for (const auto& e : page) all.push_back(e);
    }
  }

  Executor& executor() { return executor_; }
  RecordingSink& sink() { return sink_; }
  api::AgentHost& host() { return host_; }

 private:
  sanrl::test::TempDir dir_;
  std::unique_ptr<storage::Store> store_;
  api::WorldKinds worlds_;
  Executor executor_;  // after the host is gone: its shutdown waits for the runs on it
  RecordingSink sink_;
  api::Metrics metrics_;
  api::RouterOptions options_;
  api::AgentHost host_;
};

std::int64_t g_backlog = 1024;  // for the test of a short one

struct Trained {
  json test_episodes;  // the test run's, as GET .../episodes?mode=test answers
  json q_before, q_after;
  std::vector<json> episode_frames;
  json run;
};

// An agent trained `train` episodes (sequential), then tested `test` episodes.
Trained train_then_test(unsigned threads, const json& agent, std::int64_t train, std::int64_t test,
                        std::int64_t slice_episodes = 3) {
  Host<ThreadPool> d({threads, std::chrono::milliseconds(20), slice_episodes, g_backlog}, threads);
  const auto id = d.create(agent);
  EXPECT_EQ(d.wait(id, d.start(id, "train", train))["status"], "completed");
  Trained t;
  t.q_before = d.call("GET", d.path(id) + "/qtable");
  t.run = d.wait(id, d.start(id, "test", test));
  t.q_after = d.call("GET", d.path(id) + "/qtable");
  t.test_episodes = d.episodes(id, "test");
  for (const auto& f : d.sink().of(id, api::FrameKind::episode))
    if (f["mode"] == "test") t.episode_frames.push_back(f);
  EXPECT_EQ(d.episode_count(id), train + test);
  return t;
}

void expect_in_order(const Trained& t, std::int64_t first, std::int64_t count) {
  ASSERT_EQ(static_cast<std::int64_t>(t.test_episodes.size()), count);
  ASSERT_EQ(static_cast<std::int64_t>(t.episode_frames.size()), count);
  for (std::size_t i = 0; i < t.episode_frames.size(); ++i) {
    EXPECT_EQ(t.test_episodes[i]["index"], first + static_cast<std::int64_t>(i));
    EXPECT_EQ(t.episode_frames[i]["episode"], first + static_cast<std::int64_t>(i)) << "episode frames in index order";
    EXPECT_EQ(t.episode_frames[i]["reward"], t.test_episodes[i]["reward"]);
  }
}

TEST(SplitRun, TheSameEpisodesForAnySplitAndAsTheSequentialLoop) {
  constexpr std::int64_t train = 30, test = 60;
  const auto sequential = train_then_test(2, agent_body("sim-once"), train, test);
  EXPECT_EQ(sequential.run["status"], "completed");
  expect_in_order(sequential, train, test);
  for (unsigned threads : {1U, 2U, 4U}) {
    SCOPED_TRACE("threads " + std::to_string(threads));
    const auto split = train_then_test(threads, agent_body("sim"), train, test);
    EXPECT_EQ(split.run["status"], "completed");
    EXPECT_EQ(split.run["completed"], test);
    expect_in_order(split, train, test);
    EXPECT_EQ(split.test_episodes, sequential.test_episodes);
    EXPECT_EQ(split.q_after, split.q_before) << "a test run changes no value";
    EXPECT_EQ(split.q_after, sequential.q_after);
  }
}

TEST(SplitRun, EveryLearnerAndASymbolicWorldGiveTheSameEpisodesForAnySplit) {
  for (const std::string learner : {"q-learning", "san-rl-vector", "san-rl-consistent"}) {
    SCOPED_TRACE(learner);
    const auto one = train_then_test(1, agent_body("sim", learner), 20, 30, 1);
    const auto four = train_then_test(4, agent_body("sim", learner), 20, 30, 2);
    const auto sequential = train_then_test(1, agent_body("sim-once", learner), 20, 30);
    EXPECT_EQ(one.test_episodes, sequential.test_episodes);
    EXPECT_EQ(four.test_episodes, sequential.test_episodes);
    EXPECT_EQ(four.q_after, four.q_before);
  }
  const auto one = train_then_test(1, agent_body("symbolic"), 20, 40, 1);
  const auto three = train_then_test(3, agent_body("symbolic"), 20, 40, 2);
  expect_in_order(three, 20, 40);
  EXPECT_EQ(one.test_episodes, three.test_episodes);
}

// The prefix a cancel or a shutdown leaves: indices from the first, each once, each the
// episode a full run stores at that index.
void expect_prefix(const json& stored, const json& reference, std::int64_t first, std::int64_t completed) {
  ASSERT_EQ(static_cast<std::int64_t>(stored.size()), completed);
  ASSERT_LE(stored.size(), reference.size());
  for (std::size_t i = 0; i < stored.size(); ++i) {
    EXPECT_EQ(stored[i]["index"], first + static_cast<std::int64_t>(i));
    json a = stored[i], b = reference[i];
    a.erase("run_id");
    b.erase("run_id");
    EXPECT_EQ(a, b);
  }
}

TEST(SplitRun, ACancelMidSplitLeavesAStoredPrefix) {
  constexpr std::int64_t train = 10, test = 100000;
  Host<ThreadPool> d({4, std::chrono::milliseconds(20), 2}, 4U);
  const auto id = d.create(agent_body("sim"));
  d.wait(id, d.start(id, "train", train));
  const auto run = d.start(id, "test", test);
  while (d.episode_count(id) < train + 40) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(d.request("DELETE", d.path(id) + "/runs/" + std::to_string(run)).status, 202);
  const auto ended = d.wait(id, run);
  EXPECT_EQ(ended["status"], "cancelled");
  const auto completed = ended["completed"].get<std::int64_t>();
  EXPECT_GE(completed, 40);
  EXPECT_LT(completed, test);
  EXPECT_EQ(d.episode_count(id), train + completed);
  const auto stored = d.episodes(id, "test");
  const auto frames = d.sink().of(id, api::FrameKind::episode);
  std::int64_t test_frames = 0;
  for (const auto& f : frames) test_frames += f["mode"] == "test" ? 1 : 0;
  EXPECT_EQ(test_frames, completed) << "an episode frame for each stored episode, none for the rest";

  // The same agent (seed, training) run sequentially as far: the same episodes.
  const auto twin = d.create(agent_body("sim-once"));
  d.wait(twin, d.start(twin, "train", train));
  d.wait(twin, d.start(twin, "test", completed));
  expect_prefix(stored, d.episodes(twin, "test"), train, completed);
  // The agent is free, and its next run starts where the prefix ended.
  const auto next = d.wait(id, d.start(id, "test", 5));
  EXPECT_EQ(next["status"], "completed");
  EXPECT_EQ(d.episode_count(id), train + completed + 5);
}

TEST(SplitRun, AShutdownInterruptsASplitRunWithAStoredPrefix) {
  constexpr std::int64_t test = 100000;
  Host<ThreadPool> d({2, std::chrono::milliseconds(20), 3}, 2U);
  const auto id = d.create(agent_body("sim"));
  const auto run = d.start(id, "test", test);
  while (d.episode_count(id) < 30) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  d.host().shutdown();
  const auto ended = d.run(id, run);
  EXPECT_EQ(ended["status"], "interrupted");
  const auto completed = ended["completed"].get<std::int64_t>();
  EXPECT_GE(completed, 30);
  const auto stored = d.episodes(id, "test");
  ASSERT_EQ(static_cast<std::int64_t>(stored.size()), completed);
  for (std::size_t i = 0; i < stored.size(); ++i) EXPECT_EQ(stored[i]["index"], static_cast<std::int64_t>(i));
}

// The rule: an episode runs with the priorities in effect when it is dispatched, and
// episodes are dispatched in index order; a change reaches the episodes dispatched after it.
TEST(SplitRun, AnEpisodeRunsWithThePrioritiesInEffectWhenItIsDispatched) {
  const json changed = {{"reach_target", 0.2}, {"stay_safe", 1.0}};
  const json initial = {{"reach_target", 1.0}, {"stay_safe", 1.0}};
  Host<QueuedExecutor> d({2, std::chrono::milliseconds(600000), 3});
  const auto id = d.create(agent_body("sim"));
  const auto run = d.start(id, "test", 12);
  ASSERT_TRUE(d.executor().run_one());  // the run starts and posts its two slices
  ASSERT_TRUE(d.executor().run_one());  // the first slice: episodes 0 to 2
  EXPECT_EQ(d.episode_count(id), 3);
  d.call("PUT", d.path(id) + "/priorities", changed);
  d.executor().drain();
  EXPECT_EQ(d.run(id, run)["status"], "completed");
  const auto stored = d.episodes(id, "test");
  ASSERT_EQ(stored.size(), 12U);
  for (std::size_t i = 0; i < stored.size(); ++i) EXPECT_EQ(stored[i]["priorities"], i < 3 ? initial : changed) << i;

  // Each episode is the one an agent of those priorities runs at that index.
  const auto twin = d.create(agent_body("sim-once"));
  d.call("PUT", d.path(twin) + "/priorities", changed);
  d.start(twin, "test", 12);
  d.executor().drain();
  const auto reference = d.episodes(twin, "test");
  ASSERT_EQ(reference.size(), 12U);
  for (std::size_t i = 3; i < 12; ++i) {
    json a = stored[i], b = reference[i];
    a.erase("run_id");
    b.erase("run_id");
    EXPECT_EQ(a, b) << i;
  }
  const auto frames = d.sink().of(id, api::FrameKind::episode);
  ASSERT_EQ(frames.size(), 12U);
  for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(frames[i]["episode"], static_cast<std::int64_t>(i));
}

// A split run gives the pool back between its slices: another agent's run queued behind it
// runs before it ends.
TEST(SplitRun, AnotherAgentsRunIsNotStarvedByASplitRun) {
  Host<QueuedExecutor> d({2, std::chrono::milliseconds(600000), 2});
  const auto long_one = d.create(agent_body("sim")), other = d.create(agent_body("sim"));
  const auto split = d.start(long_one, "test", 400);
  ASSERT_TRUE(d.executor().run_one());  // it starts and posts its slices
  const auto training = d.start(other, "train", 3);
  while (d.run(other, training)["status"] != "completed") ASSERT_TRUE(d.executor().run_one());
  EXPECT_EQ(d.run(long_one, split)["status"], "running") << "the other run ended first";
  EXPECT_LT(d.episode_count(long_one), 400);
  d.executor().drain();
  EXPECT_EQ(d.run(long_one, split)["status"], "completed");
  EXPECT_EQ(d.episode_count(long_one), 400);
}

// The stream sees a split run's decisions through one lane at a time: all of them for a
// client that asks for every one, when one lane runs the run.
TEST(SplitRun, AClientThatAsksGetsEveryDecisionOfASplitRunOnOneWorker) {
  Host<QueuedExecutor> d({1, std::chrono::milliseconds(600000), 4});
  d.sink().decision_rate = std::numeric_limits<double>::infinity();
  const auto id = d.create(agent_body("sim"));
  d.start(id, "test", 5);
  d.executor().drain();
  std::int64_t decided = 0;
  for (const auto& e : d.episodes(id, "test")) decided += e["decisions"].get<std::int64_t>();
  const auto decisions = d.sink().of(id, api::FrameKind::decision);
  EXPECT_EQ(static_cast<std::int64_t>(decisions.size()), decided);
  ASSERT_FALSE(decisions.empty());
  EXPECT_EQ(decisions.front()["episode"], 0);
  EXPECT_EQ(decisions.back()["episode"], 4);
}

// A short backlog: the workers wait for the storing (or store) every few episodes, and the
// episodes are still the sequential loop's.
TEST(SplitRun, AShortBacklogGivesTheSameEpisodes) {
  const auto sequential = train_then_test(1, agent_body("sim-once"), 10, 300);
  g_backlog = 2;
  const auto four = train_then_test(4, agent_body("sim"), 10, 300, 1);
  g_backlog = 3;
  const auto two = train_then_test(2, agent_body("sim"), 10, 300, 2);
  g_backlog = 1024;
  expect_in_order(four, 10, 300);
  EXPECT_EQ(four.test_episodes, sequential.test_episodes);
  EXPECT_EQ(two.test_episodes, sequential.test_episodes);
}

}  // namespace
