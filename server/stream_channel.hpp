#pragma once
// One agent's stream, shared by all its clients. The run thread appends each frame once, in
// O(1) whatever the number of clients; each client pulls what its subscription asks for when
// its socket can take a frame. A slow client is therefore never waited for: it pulls less
// often, so its ticks and decisions are thinned (the latest wins) and its episodes merge into
// coarser `episodes` batches. Only run, priorities and link frames, which are never lost, can
// pile up; a client is closed when the oldest of them has waited too long, or when they
// exceed a byte or frame bound (StreamLimits).
//
// Locking: one mutex per channel. No subscriber is ever destroyed while it is held: strong
// references made under it are moved to locals declared before the lock, and wakes are
// called after it is released.
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "api/stream.hpp"

namespace sanrl::server {

using StreamClock = std::chrono::steady_clock;

// A client of a channel: told when a frame it may send at once has arrived.
class StreamSubscriber {
 public:
  virtual ~StreamSubscriber() = default;
  // Both are called from any thread, never under a lock of the stream's. After wake() the
  // subscriber calls next(); close() ends it (the daemon is stopping).
  virtual void wake() = 0;
  virtual void close() = 0;
};

struct StreamLimits {
  // The longest a run, priorities or link frame may wait for a client (and a write may take).
  StreamClock::duration timeout = std::chrono::seconds(10);
  // What one client may have waiting of those frames.
  std::size_t backlog_bytes = std::size_t{1} << 20;
  std::size_t backlog_frames = 4096;
  // What the channel keeps for clients that have not pulled yet (beyond, it is moved to them).
  std::size_t log_bytes = std::size_t{4} << 20;
  // A client of every episode (episode_hz 0) that is this many behind gets them as a batch;
  // one of every decision, only the latest this many.
  std::size_t individual_episodes = 16;
  std::size_t individual_decisions = 64;
};

// Episodes summed, as an `episodes` frame reports them.
struct EpisodeBatch {
  std::int64_t first = 0, last = 0, count = 0, run_id = 0;
  double reward_sum = 0, reward_min = 0, reward_max = 0;
  std::vector<double> component_sums;
  std::shared_ptr<const std::vector<std::string>> component_names;
  std::vector<std::pair<std::string, std::int64_t>> outcomes, modes;  // few: linear search
  double wall_time = 0;                                              // of the last episode
  std::shared_ptr<const std::string> last_episode;                   // its frame

  void add(const api::EpisodeSummary& e, const std::shared_ptr<const std::string>& frame);
  [[nodiscard]] std::string render(std::int64_t agent) const;
};

class StreamChannel {
 public:
  using Id = std::uint64_t;

  // What a client should do now.
  struct Next {
    std::shared_ptr<const std::string> frame;  // write this
    api::FrameKind kind = api::FrameKind::tick;
    bool batch = false;                              // the frame is an `episodes` batch
    std::optional<StreamClock::time_point> retry_at;  // nothing yet: ask again then (or when woken)
    std::optional<std::string> close;                // it cannot keep up: close it, saying this
  };

  StreamChannel(std::int64_t agent, StreamLimits limits);

  Id join(const api::Subscription& subscription, std::weak_ptr<StreamSubscriber> subscriber);
  // Returns whether the channel has no client left.
  bool leave(Id id);
  [[nodiscard]] bool empty() const;
  [[nodiscard]] std::size_t size() const;
  [[nodiscard]] double wanted_rate(api::FrameKind kind) const;

  void publish(api::Frame frame, StreamClock::time_point now);
  Next next(Id id, StreamClock::time_point now);

  // For tests and metrics: the frames and bytes the channel holds for clients that have not
  // pulled them, and what one client has waiting.
  [[nodiscard]] std::size_t log_bytes() const;
  [[nodiscard]] std::size_t backlog_bytes(Id id) const;

 private:
  struct Entry {
    std::uint64_t seq = 0;
    StreamClock::time_point at;
    api::Frame frame;
    std::size_t bytes = 0;
  };
  // A client's own queue: frames read from the log and not yet sent, oldest first; episodes
  // merge into the batch at its tail.
  struct Item {
    api::FrameKind kind = api::FrameKind::run;
    StreamClock::time_point at;
    std::shared_ptr<const std::string> text;              // a run/priorities/link or single episode
    std::shared_ptr<const api::EpisodeSummary> episode;   // a single episode's numbers
    std::optional<EpisodeBatch> batch;                    // or a batch of episodes
    std::size_t bytes = 0;                                // counted against the backlog bound
    bool sealed = false;                                  // a batch that takes no more episodes
  };
  struct Latest {
    std::uint64_t version = 0;
    std::shared_ptr<const std::string> text;
  };
  struct Client {
    api::Subscription subscription;
    std::weak_ptr<StreamSubscriber> subscriber;
    std::uint64_t cursor = 0;  // the next log entry it has not read
    std::deque<Item> items;
    std::size_t essential_bytes = 0, essential_frames = 0, decisions = 0;
    std::uint64_t tick_seen = 0, decision_seen = 0;
    StreamClock::time_point last_tick{}, last_decision{}, last_batch{};
    unsigned waiting = 0;  // the kinds whose arrival wakes it (bits of FrameKind)
    unsigned listed = 0;   // the kinds whose waiter list holds it
    std::optional<std::string> overflow;  // why it must be closed
  };

  void read_log(Client& c);  // moves the log entries it has not read into its queue
  void add_episode(Client& c, const Entry& e);
  void trim();
  void recompute_rates();
  static StreamClock::duration period(double hz);

  const std::int64_t agent_;
  const StreamLimits limits_;
  mutable std::mutex mutex_;
  std::unordered_map<Id, Client> clients_;
  Id next_id_ = 1;
  std::deque<Entry> log_;  // episodes and run/priorities/link frames, in order
  std::uint64_t next_seq_ = 1;
  std::size_t log_bytes_ = 0, trim_at_ = 256;
  Latest tick_, decision_;
  std::vector<Id> waiters_[api::k_frame_kinds];
  double max_rate_[api::k_frame_kinds] = {};
  int every_decision_clients_ = 0;  // decisions go in the log only when one wants each
};

}  // namespace sanrl::server
