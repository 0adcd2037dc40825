// The stream channel on its own, with the clock passed in: what each subscription is sent,
// in which order, how a slow client degrades instead of being dropped, and when it is closed.
#include "server/stream_channel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sanrl::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

struct FakeClient final : StreamSubscriber {
  std::atomic<int> wakes{0}, closes{0};
  void wake() override { ++wakes; }
  void close() override { ++closes; }
};

const auto names = std::make_shared<const std::vector<std::string>>(std::vector<std::string>{"reach_target", "stay_safe"});

api::Frame episode(std::int64_t index, double reward, const std::string& outcome = "reached", std::int64_t run = 1,
                   const std::string& mode = "train") {
  auto summary = std::make_shared<api::EpisodeSummary>();
  summary->index = index;
  summary->run_id = run;
  summary->mode = mode;
  summary->outcome = outcome;
  summary->reward = reward;
  summary->wall_time = 1000.0 + static_cast<double>(index);
  summary->components = {reward / 2, reward / 2};
  summary->component_names = names;
  const json frame = {{"type", "episode"}, {"agent_id", 1},   {"episode", index}, {"run_id", run},
                      {"mode", mode},      {"reward", reward}, {"outcome", outcome}};
  return {api::FrameKind::episode, std::make_shared<const std::string>(frame.dump()), summary, false};
}

api::Frame frame(api::FrameKind kind, const std::string& tag, bool barrier = false) {
  const json f = {{"type", std::string(api::to_string(kind))}, {"tag", tag}};
  return {kind, std::make_shared<const std::string>(f.dump()), nullptr, barrier};
}

struct Received {
  std::vector<json> frames;
  std::optional<StreamClock::time_point> retry_at;
  std::optional<std::string> closed;
};

// Pulls until the channel has nothing more to send at `now`.
Received drain(StreamChannel& c, StreamChannel::Id id, StreamClock::time_point now, int limit = 100000) {
  Received r;
  for (int i = 0; i < limit; ++i) {
    auto next = c.next(id, now);
    if (next.close) {
      r.closed = next.close;
      break;
    }
    if (next.batch) {
      r.frames.push_back(json::parse(next.batch->render(c.agent())));
      continue;
    }
    if (!next.frame) {
      r.retry_at = next.retry_at;
      break;
    }
    r.frames.push_back(json::parse(*next.frame));
  }
  return r;
}

std::vector<std::string> types(const std::vector<json>& frames) {
  std::vector<std::string> out;
  for (const auto& f : frames) out.push_back(f["type"].get<std::string>());
  return out;
}

const StreamClock::time_point t0 = StreamClock::time_point{} + 1000s;

api::Subscription every_episode() {
  api::Subscription s;
  s.episode_hz = 0;
  return s;
}

TEST(StreamChannel, AClientOfEveryEpisodeGetsEachInOrder) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  const auto id = c.join(every_episode(), client);
  for (int i = 0; i < 10; ++i) c.publish(episode(i, -0.1 * i), t0);
  const auto r = drain(c, id, t0);
  ASSERT_EQ(r.frames.size(), 10U);
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(r.frames[static_cast<std::size_t>(i)]["type"], "episode");
    EXPECT_EQ(r.frames[static_cast<std::size_t>(i)]["episode"], i);
  }
}

TEST(StreamChannel, EpisodesAreBatchedAtTheRateAskedAndSumWhatTheyCover) {
  StreamChannel c(7, {});
  api::Subscription s;
  s.episode_hz = 10;
  s.types = 1U << static_cast<unsigned>(api::FrameKind::episode);
  auto client = std::make_shared<FakeClient>();
  const auto id = c.join(s, client);
  // The first episode after a quiet spell goes at once, as a batch of one.
  c.publish(episode(0, -0.5, "died"), t0);
  auto r = drain(c, id, t0);
  ASSERT_EQ(r.frames.size(), 1U);
  EXPECT_EQ(r.frames[0]["type"], "episodes");
  EXPECT_EQ(r.frames[0]["count"], 1);
  // The next ones gather until the period (100 ms) is over.
  for (int i = 1; i <= 99; ++i) c.publish(episode(i, i % 2 == 0 ? -0.2 : -0.4, i % 3 == 0 ? "died" : "reached"), t0 + 10ms);
  r = drain(c, id, t0 + 50ms);
  EXPECT_TRUE(r.frames.empty()) << "a second batch inside the period";
  ASSERT_TRUE(r.retry_at);
  EXPECT_EQ(*r.retry_at, t0 + 100ms);
  r = drain(c, id, t0 + 100ms);
  ASSERT_EQ(r.frames.size(), 1U);
  const auto& b = r.frames[0];
  EXPECT_EQ(b["agent_id"], 7);
  EXPECT_EQ(b["first"], 1);
  EXPECT_EQ(b["last"], 99);
  EXPECT_EQ(b["count"], 99);
  EXPECT_EQ(b["run_id"], 1);
  // 49 episodes at -0.2 (even), 50 at -0.4 (odd).
  EXPECT_NEAR(b["reward"]["mean"].get<double>(), (49 * -0.2 + 50 * -0.4) / 99, 1e-12);
  EXPECT_EQ(b["reward"]["min"], -0.4);
  EXPECT_EQ(b["reward"]["max"], -0.2);
  EXPECT_NEAR(b["components"]["stay_safe"].get<double>(), (49 * -0.1 + 50 * -0.2) / 99, 1e-12);
  EXPECT_EQ(b["outcomes"]["died"], 33);
  EXPECT_EQ(b["outcomes"]["reached"], 66);
  EXPECT_EQ(b["modes"], json({{"train", 99}}));
  EXPECT_EQ(b["last_episode"]["episode"], 99);
  EXPECT_EQ(b["wall_time"], 1099.0);
}

// A run's end is a barrier: the client sees its episodes first. Progress frames and
// priorities overtake a batch that is still gathering.
TEST(StreamChannel, ARunsEpisodesComeBeforeItsEndAndProgressOvertakesABatch) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  api::Subscription s;
  s.episode_hz = 1;
  const auto id = c.join(s, client);
  c.publish(episode(0, -0.1), t0);
  EXPECT_EQ(types(drain(c, id, t0).frames), std::vector<std::string>{"episodes"});
  c.publish(episode(1, -0.1), t0 + 1ms);
  c.publish(frame(api::FrameKind::run, "progress"), t0 + 2ms);
  c.publish(frame(api::FrameKind::priorities, "p"), t0 + 3ms);
  c.publish(episode(2, -0.1), t0 + 4ms);
  auto r = drain(c, id, t0 + 5ms);
  EXPECT_EQ(types(r.frames), (std::vector<std::string>{"run", "priorities"})) << "the batch gathers on";
  c.publish(frame(api::FrameKind::run, "completed", /*barrier=*/true), t0 + 6ms);
  r = drain(c, id, t0 + 7ms);
  ASSERT_EQ(types(r.frames), (std::vector<std::string>{"episodes", "run"}));
  EXPECT_EQ(r.frames[0]["first"], 1);
  EXPECT_EQ(r.frames[0]["last"], 2);
  EXPECT_EQ(r.frames[1]["tag"], "completed");
  // A batch never spans two runs.
  c.publish(episode(3, -0.1, "reached", 1), t0 + 2s);
  c.publish(episode(4, -0.1, "reached", 2, "test"), t0 + 2s);
  r = drain(c, id, t0 + 2s);
  ASSERT_EQ(r.frames.size(), 1U) << "the second run's batch gathers";
  EXPECT_EQ(r.frames[0]["run_id"], 1);
  r = drain(c, id, t0 + 4s);
  ASSERT_EQ(r.frames.size(), 1U);
  EXPECT_EQ(r.frames[0]["run_id"], 2);
  EXPECT_EQ(r.frames[0]["modes"], json({{"test", 1}}));
}

TEST(StreamChannel, TicksAndDecisionsComeAtTheirRateTheLatestWinning) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  api::Subscription s;
  s.tick_hz = 10;
  s.decision_hz = 0;  // none
  const auto id = c.join(s, client);
  c.publish(frame(api::FrameKind::tick, "a"), t0);
  c.publish(frame(api::FrameKind::decision, "d"), t0);
  auto r = drain(c, id, t0);
  ASSERT_EQ(r.frames.size(), 1U);
  EXPECT_EQ(r.frames[0]["tag"], "a");
  for (const char* tag : {"b", "c", "d"}) c.publish(frame(api::FrameKind::tick, tag), t0 + 20ms);
  r = drain(c, id, t0 + 50ms);
  EXPECT_TRUE(r.frames.empty());
  ASSERT_TRUE(r.retry_at);
  EXPECT_EQ(*r.retry_at, t0 + 100ms);
  r = drain(c, id, t0 + 100ms);
  ASSERT_EQ(r.frames.size(), 1U);
  EXPECT_EQ(r.frames[0]["tag"], "d") << "the latest tick of the period";
  EXPECT_TRUE(drain(c, id, t0 + 300ms).frames.empty()) << "no tick twice";
}

TEST(StreamChannel, AClientOfEveryDecisionGetsEachWhileItKeepsUpAndTheLatestWhenBehind) {
  StreamLimits limits;
  limits.individual_decisions = 8;
  StreamChannel c(1, limits);
  auto every = std::make_shared<FakeClient>(), rated = std::make_shared<FakeClient>();
  api::Subscription all;
  all.every_decision = true;
  const auto every_id = c.join(all, every);
  const auto rated_id = c.join({}, rated);
  EXPECT_TRUE(std::isinf(c.wanted_rate(api::FrameKind::decision))) << "the host builds every decision";
  for (int i = 0; i < 5; ++i) c.publish(frame(api::FrameKind::decision, std::to_string(i)), t0);
  auto r = drain(c, every_id, t0);
  ASSERT_EQ(r.frames.size(), 5U);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(r.frames[static_cast<std::size_t>(i)]["tag"], std::to_string(i));
  r = drain(c, rated_id, t0);
  ASSERT_EQ(r.frames.size(), 1U) << "a client at a rate gets the latest";
  EXPECT_EQ(r.frames[0]["tag"], "4");
  for (int i = 0; i < 100; ++i) c.publish(frame(api::FrameKind::decision, std::to_string(i)), t0);
  r = drain(c, every_id, t0);
  ASSERT_EQ(r.frames.size(), 8U);
  EXPECT_EQ(r.frames.front()["tag"], "92");
  EXPECT_EQ(r.frames.back()["tag"], "99");
  c.leave(every_id);
  EXPECT_EQ(c.wanted_rate(api::FrameKind::decision), 10.0);
}

// Every decision and batched episodes: the decisions never make the batches come faster.
TEST(StreamChannel, EveryDecisionLeavesTheBatchRateAlone) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  api::Subscription s;
  s.every_decision = true;
  s.episode_hz = 10;
  s.types = (1U << static_cast<unsigned>(api::FrameKind::decision)) | (1U << static_cast<unsigned>(api::FrameKind::episode));
  const auto id = c.join(s, client);
  int batches = 0, decisions = 0;
  std::int64_t covered = 0;
  // One second: an episode and a decision each millisecond, the client pulling all the time.
  for (int i = 0; i < 1000; ++i) {
    const auto now = t0 + std::chrono::milliseconds(i);
    c.publish(episode(i, -0.1), now);
    c.publish(frame(api::FrameKind::decision, std::to_string(i)), now);
    for (const auto& f : drain(c, id, now).frames) {
      if (f["type"] == "episodes") {
        ++batches;
        covered += f["count"].get<std::int64_t>();
      }
      if (f["type"] == "decision") ++decisions;
    }
  }
  EXPECT_LE(batches, 11) << "at most 10 a second, the first at once";
  EXPECT_EQ(decisions, 1000) << "and every decision";
  for (const auto& f : drain(c, id, t0 + 1100ms).frames)
    if (f["type"] == "episodes") covered += f["count"].get<std::int64_t>();
  EXPECT_EQ(covered, 1000) << "the last batch at its time";
}

// A client of every decision and every episode that pulls rarely: the episodes merge, only
// the latest decisions are kept, and its run frames all come, the channel staying small.
TEST(StreamChannel, EveryDecisionAndEveryEpisodeDegradeForASlowClient) {
  StreamLimits limits;
  limits.individual_decisions = 8;
  StreamChannel c(1, limits);
  auto client = std::make_shared<FakeClient>();
  api::Subscription s;
  s.every_decision = true;
  s.episode_hz = 0;
  const auto id = c.join(s, client);
  for (int i = 0; i < 5000; ++i) {
    const auto now = t0 + std::chrono::microseconds(i);
    c.publish(episode(i, -0.1), now);
    for (int d = 0; d < 3; ++d) c.publish(frame(api::FrameKind::decision, std::to_string(i)), now);
    if (i % 1000 == 0) c.publish(frame(api::FrameKind::run, std::to_string(i)), now);
  }
  const auto r = drain(c, id, t0 + 10ms);
  int runs = 0, decisions = 0;
  std::int64_t covered = 0;
  for (const auto& f : r.frames) {
    runs += f["type"] == "run";
    decisions += f["type"] == "decision";
    if (f["type"] == "episodes") covered += f["count"].get<std::int64_t>();
    if (f["type"] == "episode") ++covered;
  }
  EXPECT_EQ(runs, 5);
  EXPECT_EQ(decisions, 8) << "the latest 8";
  EXPECT_EQ(covered, 5000);
  EXPECT_LT(r.frames.size(), 100U) << "episodes merged into batches";
}

TEST(StreamChannel, AClientOfAGoneAgentIsSentWhatItIsOwedThenClosed) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  const auto id = c.join({}, client);
  c.publish(frame(api::FrameKind::run, "last", true), t0);
  c.end("agent 1 was deleted");
  EXPECT_EQ(client->wakes, 1);
  const auto first = c.next(id, t0);
  ASSERT_TRUE(first.frame);
  EXPECT_NE(first.frame->find("last"), std::string::npos);
  const auto then = c.next(id, t0);
  ASSERT_TRUE(then.close);
  EXPECT_TRUE(then.normal_close);
  EXPECT_EQ(*then.close, "agent 1 was deleted");
}

TEST(StreamChannel, TypesChooseTheFrames) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  api::Subscription s;
  s.types = (1U << static_cast<unsigned>(api::FrameKind::run)) | (1U << static_cast<unsigned>(api::FrameKind::tick));
  const auto id = c.join(s, client);
  c.publish(episode(0, -0.1), t0);
  c.publish(frame(api::FrameKind::priorities, "p"), t0);
  c.publish(frame(api::FrameKind::decision, "d"), t0);
  c.publish(frame(api::FrameKind::run, "r", true), t0);
  c.publish(frame(api::FrameKind::tick, "t"), t0);
  EXPECT_EQ(types(drain(c, id, t0).frames), (std::vector<std::string>{"run", "tick"}));
  EXPECT_EQ(c.wanted_rate(api::FrameKind::decision), 0.0) << "nobody wants decisions: the host builds none";
  EXPECT_EQ(c.wanted_rate(api::FrameKind::tick), 30.0);
}

// A client that pulls rarely is not dropped: it gets every run/priorities/link frame, in
// order, and all the episodes in a few batches; the channel's memory stays bounded.
TEST(StreamChannel, ASlowClientGetsCoarserBatchesAndNothingEssentialIsLost) {
  StreamLimits limits;
  limits.log_bytes = 64 << 10;
  StreamChannel c(1, limits);
  auto fast = std::make_shared<FakeClient>(), slow = std::make_shared<FakeClient>();
  const auto fast_id = c.join(every_episode(), fast);
  const auto slow_id = c.join(every_episode(), slow);
  std::size_t most = 0;
  int fast_episodes = 0;
  for (int i = 0; i < 20000; ++i) {
    c.publish(episode(i, -0.25), t0 + std::chrono::microseconds(i));
    if (i % 500 == 0) c.publish(frame(api::FrameKind::run, std::to_string(i)), t0 + std::chrono::microseconds(i));
    if (i % 2000 == 0) c.publish(frame(api::FrameKind::priorities, std::to_string(i)), t0 + std::chrono::microseconds(i));
    for (const auto& f : drain(c, fast_id, t0 + std::chrono::microseconds(i)).frames)
      if (f["type"] == "episode") ++fast_episodes;
    most = std::max(most, c.log_bytes());
  }
  EXPECT_EQ(fast_episodes, 20000) << "a client that keeps up gets every episode one by one";
  EXPECT_LE(most, limits.log_bytes + 1024) << "the channel holds what the slow client has not pulled, bounded";
  const auto r = drain(c, slow_id, t0 + 30ms);
  ASSERT_FALSE(r.closed);
  std::vector<std::string> essential;
  std::int64_t covered = 0, expect_first = 0;
  for (const auto& f : r.frames) {
    if (f["type"] == "run" || f["type"] == "priorities") essential.push_back(f["tag"].get<std::string>());
    if (f["type"] == "episodes") {
      EXPECT_EQ(f["first"], expect_first) << "batches cover every episode, without a gap";
      expect_first = f["last"].get<std::int64_t>() + 1;
      covered += f["count"].get<std::int64_t>();
    }
    if (f["type"] == "episode") {
      EXPECT_EQ(f["episode"], expect_first);
      ++expect_first;
      ++covered;
    }
  }
  EXPECT_EQ(covered, 20000);
  std::vector<std::string> expected;
  for (int i = 0; i < 20000; ++i) {
    if (i % 500 == 0) expected.push_back(std::to_string(i));
    if (i % 2000 == 0) expected.push_back(std::to_string(i));
  }
  EXPECT_EQ(essential, expected);
  EXPECT_LT(r.frames.size(), 200U) << "the slow client got the episodes in batches, not one by one";
}

TEST(StreamChannel, AClientIsClosedWhenAFrameWaitedLongerThanTheTimeout) {
  StreamLimits limits;
  limits.timeout = 2s;
  StreamChannel c(1, limits);
  auto client = std::make_shared<FakeClient>();
  const auto id = c.join({}, client);
  c.publish(frame(api::FrameKind::run, "r"), t0);
  c.publish(frame(api::FrameKind::run, "s"), t0 + 1s);
  const auto ok = c.next(id, t0 + 1500ms);
  ASSERT_TRUE(ok.frame);
  const auto late = c.next(id, t0 + 3500ms);
  ASSERT_TRUE(late.close);
  EXPECT_NE(late.close->find("waited more than 2000 ms"), std::string::npos) << *late.close;
}

TEST(StreamChannel, AClientIsClosedWhenItsBacklogExceedsItsBound) {
  StreamLimits limits;
  limits.backlog_frames = 100;
  StreamChannel c(1, limits);
  auto client = std::make_shared<FakeClient>();
  const auto id = c.join({}, client);
  for (int i = 0; i < 100; ++i) c.publish(frame(api::FrameKind::priorities, std::to_string(i)), t0);
  EXPECT_FALSE(c.next(id, t0).close) << "100 is within the bound";
  for (int i = 0; i < 200; ++i) c.publish(frame(api::FrameKind::priorities, std::to_string(i)), t0);
  const auto r = drain(c, id, t0);
  ASSERT_TRUE(r.closed);
  EXPECT_NE(r.closed->find("more than 100 frames"), std::string::npos);
  EXPECT_EQ(c.backlog_bytes(id), 0U) << "its frames are freed at once";
}

TEST(StreamChannel, AWaitingClientIsWokenByWhatItCanSendAtOnce) {
  StreamChannel c(1, {});
  auto client = std::make_shared<FakeClient>();
  api::Subscription s;
  s.tick_hz = 10;
  const auto id = c.join(s, client);
  EXPECT_FALSE(c.next(id, t0).frame);  // waits now
  c.publish(frame(api::FrameKind::tick, "a"), t0);
  EXPECT_EQ(client->wakes, 1);
  c.publish(frame(api::FrameKind::tick, "b"), t0);
  EXPECT_EQ(client->wakes, 1) << "woken once until it pulls";
  ASSERT_TRUE(c.next(id, t0).frame);
  // Inside the period it is left to its timer: the run thread does not wake it for ticks.
  const auto n = c.next(id, t0 + 10ms);
  EXPECT_FALSE(n.frame);
  ASSERT_TRUE(n.retry_at);
  EXPECT_EQ(*n.retry_at, t0 + 100ms);
  c.publish(frame(api::FrameKind::tick, "c"), t0 + 20ms);
  c.publish(frame(api::FrameKind::tick, "d"), t0 + 30ms);
  EXPECT_EQ(client->wakes, 1);
  c.publish(frame(api::FrameKind::run, "r"), t0 + 30ms);
  EXPECT_EQ(client->wakes, 2) << "a run frame goes at once";
  const auto r = drain(c, id, t0 + 100ms);
  ASSERT_EQ(r.frames.size(), 2U);
  EXPECT_EQ(r.frames[0]["tag"], "r");
  EXPECT_EQ(r.frames[1]["tag"], "d") << "then, at the period's end, the latest tick";
}

TEST(StreamChannel, LeavingClientsLeaveNothingBehind) {
  StreamChannel c(1, {});
  std::vector<StreamChannel::Id> ids;
  for (int i = 0; i < 50; ++i) {
    auto client = std::make_shared<FakeClient>();
    ids.push_back(c.join({}, client));
    (void)c.next(ids.back(), t0);  // now waiting on every kind
  }
  for (auto id : ids) c.leave(id);
  EXPECT_TRUE(c.empty());
  EXPECT_EQ(c.wanted_rate(api::FrameKind::tick), 0.0);
  c.publish(frame(api::FrameKind::link, "l"), t0);  // no client, no crash, nothing kept for anyone
  auto late = std::make_shared<FakeClient>();
  const auto id = c.join({}, late);
  EXPECT_TRUE(drain(c, id, t0).frames.empty()) << "a new client gets frames from its joining on";
}

}  // namespace
}  // namespace sanrl::server
