// The fan-out under concurrency: clients joining and leaving on several threads while frames
// are published from another and the daemon closes every stream, each client's last reference
// dropped wherever it happens to be. A client's destructor leaves the channel, as a WebSocket
// session's does; were any destructor to run under a lock of the stream (the old
// shared_state::leave made a temporary strong pointer under its mutex), this deadlocks.
#include "server/shared_state.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <memory>
#include <random>
#include <thread>
#include <vector>

namespace sanrl::server {
namespace {

using namespace std::chrono_literals;

class LeavingClient final : public StreamSubscriber {
 public:
  LeavingClient(shared_state& state, std::int64_t agent) : state_(state), agent_(agent) {}
  ~LeavingClient() override {
    if (channel_) state_.leave(agent_, id_);
  }
  void join(const std::shared_ptr<LeavingClient>& self, const api::Subscription& s) {
    std::tie(channel_, id_) = state_.join(agent_, s, self);
  }
  // Pulls as a session does when woken: on the waking thread, after the channel's lock.
  void wake() override {
    for (int i = 0; i < 4; ++i) {
      auto next = channel_->next(id_, StreamClock::now());
      if (next.batch) (void)next.batch->render(channel_->agent());
      else if (!next.frame) break;
    }
    ++wakes;
  }
  void close() override { ++closes; }
  std::atomic<int> wakes{0}, closes{0};

 private:
  shared_state& state_;
  std::int64_t agent_;
  std::shared_ptr<StreamChannel> channel_;
  StreamChannel::Id id_ = 0;
};

api::Frame make(api::FrameKind kind, std::int64_t i) {
  auto text = std::make_shared<const std::string>("{\"type\":\"" + std::string(api::to_string(kind)) + "\",\"i\":" +
                                                  std::to_string(i) + "}");
  api::Frame f{kind, text, nullptr, i % 7 == 0};
  if (kind == api::FrameKind::episode) {
    auto e = std::make_shared<api::EpisodeSummary>();
    e->index = i;
    e->run_id = 1;
    e->mode = "train";
    e->outcome = "reached";
    f.episode = e;
  }
  return f;
}

TEST(SharedState, ClientsComingAndGoingWhileFramesArePublishedNeverHang) {
  StreamLimits limits;
  limits.log_bytes = 16 << 10;  // small, so that the log is often moved into clients' queues
  shared_state state(limits);
  constexpr int k_agents = 3;
  std::atomic<bool> stop{false};
  std::atomic<long> published{0}, joined{0};

  auto work = std::async(std::launch::async, [&] {
    std::vector<std::thread> threads;
    // The run threads: every kind of frame, as fast as they go.
    for (int p = 0; p < 2; ++p)
      threads.emplace_back([&, p] {
        std::int64_t i = 0;
        while (!stop) {
          const auto kind = static_cast<api::FrameKind>(i % api::k_frame_kinds);
          state.publish((i + p) % k_agents, make(kind, i));
          (void)state.has_subscribers(i % k_agents);
          (void)state.wanted_rate(i % k_agents, api::FrameKind::decision);
          ++i;
          ++published;
        }
      });
    // Clients: each joins, pulls a little, and is dropped, its last reference sometimes
    // held by a publisher's wake and sometimes by another client thread.
    std::vector<std::shared_ptr<LeavingClient>> handoff(64);
    std::mutex handoff_mutex;
    for (int t = 0; t < 3; ++t)
      threads.emplace_back([&, t] {
        std::minstd_rand rng(static_cast<unsigned>(t) + 1U);
        while (!stop) {
          auto c = std::make_shared<LeavingClient>(state, static_cast<std::int64_t>(rng() % k_agents));
          api::Subscription s;
          s.episode_hz = (rng() % 2 == 0) ? 0 : 30;
          s.tick_hz = 60;
          s.decision_hz = 60;
          c->join(c, s);
          ++joined;
          c->wake();
          std::shared_ptr<LeavingClient> other;  // swapped out under the lock, dropped after it
          {
            std::lock_guard lock(handoff_mutex);
            std::swap(other, handoff[rng() % handoff.size()]);
            if (rng() % 2 == 0) handoff[rng() % handoff.size()].swap(c);
          }
        }
      });
    // The daemon stopping, again and again.
    threads.emplace_back([&] {
      while (!stop) {
        state.close_all();
        std::this_thread::sleep_for(1ms);
      }
    });
    // Long enough that the old code hung in every one of several tries (after 1 to 3 s).
    std::this_thread::sleep_for(8s);
    stop = true;
    for (auto& t : threads) t.join();
    std::lock_guard lock(handoff_mutex);
    handoff.clear();
  });
  if (work.wait_for(60s) != std::future_status::ready) {
    std::fprintf(stderr, "deadlock: %ld frames published, %ld clients joined, then nothing\n",
                 published.load(), joined.load());
    std::abort();  // the deadlocked threads cannot be joined
  }
  work.get();
  EXPECT_GT(joined.load(), 10000);
  EXPECT_GT(published.load(), 1000);
  for (std::int64_t a = 0; a < k_agents; ++a) EXPECT_FALSE(state.has_subscribers(a)) << "every client left";
}

}  // namespace
}  // namespace sanrl::server
