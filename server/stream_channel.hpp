#pragma once
// One agent's stream, shared by all its clients. The run thread appends each frame once,
// whatever the number of clients; each client pulls what its subscription asks for when its
// socket can take a frame. A slow client is therefore never waited for: it pulls less often,
// so its ticks and decisions are thinned (the latest wins) and its episodes merge into
// coarser `episodes` batches. Only run, priorities and link frames, which are never lost, can
// pile up; a client is closed when the oldest of them has waited too long, or when they
// exceed a byte or frame bound (StreamLimits).
//
// Episodes are summed once, as they come, into buckets (up to 64 episodes or 10 ms, closed
// early by a run, priorities or link frame, so that buckets never straddle one); a client of
// batches merges whole buckets, so that 500 clients of a run at 6,000 episodes a second cost
// a few thousand merges a second, not millions of additions. Only a client of every episode
// (episode_hz 0) or of every decision reads them one by one.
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
#include <string_view>
#include <utility>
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

// Episodes summed, as an `episodes` frame reports them. Outcomes and modes are counted by
// the channel's label number, so that adding an episode is a few additions.
struct EpisodeBatch {
  std::int64_t first = 0, last = 0, count = 0, run_id = 0;
  double reward_sum = 0, reward_min = 0, reward_max = 0;
  std::vector<double> component_sums;
  std::shared_ptr<const std::vector<std::string>> component_names;
  std::vector<std::int64_t> outcomes, modes;               // by label number
  std::shared_ptr<const std::vector<std::string>> labels;  // the names of the label numbers
  double wall_time = 0;                                    // of the last episode
  std::shared_ptr<const std::string> last_episode;         // its frame

  void add(const api::EpisodeSummary& e, std::size_t outcome, std::size_t mode);
  void merge(const EpisodeBatch& later);  // the episodes right after these
  [[nodiscard]] std::string render(std::int64_t agent) const;
};

// An `episodes` frame another daemon rendered (a relayed stream, server/stream_relay.hpp), read
// back into its numbers: sums are mean times count, outcomes and modes by name.
struct RenderedBatch {
  EpisodeBatch batch;  // outcomes, modes and labels empty
  std::vector<std::pair<std::string, std::int64_t>> outcomes, modes;
};
[[nodiscard]] std::optional<RenderedBatch> parse_episodes_frame(std::string_view text);

class StreamChannel {
 public:
  using Id = std::uint64_t;

  // What a client should do now.
  struct Next {
    std::shared_ptr<const std::string> frame;  // write this
    api::FrameKind kind = api::FrameKind::tick;
    std::optional<EpisodeBatch> batch;               // or render this `episodes` batch and write it
    // Something else is to be sent now: ask again once this is written. Otherwise the client
    // is waiting from now on: it asks again at retry_at, or when woken.
    bool more = false;
    std::optional<StreamClock::time_point> retry_at;
    std::optional<std::string> close;  // close it, saying this: it cannot keep up (1013), or
    bool normal_close = false;         // its agent is gone (1000)
  };

  static constexpr std::int64_t k_bucket_episodes = 64;
  static constexpr StreamClock::duration k_bucket_age = std::chrono::milliseconds(10);

  StreamChannel(std::int64_t agent, StreamLimits limits);

  Id join(const api::Subscription& subscription, std::weak_ptr<StreamSubscriber> subscriber);
  // Returns whether the channel has no client left.
  bool leave(Id id);
  [[nodiscard]] bool empty() const;
  [[nodiscard]] std::int64_t agent() const { return agent_; }
  [[nodiscard]] std::size_t size() const;
  // Episodes: infinity when a client wants every one, else the highest episode_hz (0 for none).
  [[nodiscard]] double wanted_rate(api::FrameKind kind) const;

  // An episode frame with no summary but a text is an `episodes` batch relayed from another
  // daemon (parse_episodes_frame): it becomes a closed bucket of its own, merged into the
  // batches of clients of batches at their own rates like any bucket, and, for a client of every
  // episode, a batch in its queue, as when it falls behind. Its episodes cannot be told apart
  // again, so this is the only faithful place for it (as a frame queued like run frames it
  // would ignore the clients' batch rates and the runs' barriers). A text that is no such
  // frame is dropped.
  void publish(api::Frame frame, StreamClock::time_point now);
  Next next(Id id, StreamClock::time_point now);
  // The daemon is stopping: what is still queued for the client (run, priorities and link
  // frames, episodes), whatever the rates; nothing when it has all it is owed.
  Next drain(Id id);
  // The agent is gone: every client is told so and closed.
  void end(const std::string& reason);

  // For tests and metrics: the bytes the channel holds for clients that have not pulled
  // them, and what one client has waiting of the frames never dropped.
  [[nodiscard]] std::size_t log_bytes() const;
  [[nodiscard]] std::size_t backlog_bytes(Id id) const;

 private:
  using Woken = std::vector<std::shared_ptr<StreamSubscriber>>;

  struct Entry {
    std::uint64_t seq = 0;
    StreamClock::time_point at;
    api::Frame frame;
    std::size_t bytes = 0;
    std::uint16_t outcome = 0, mode = 0;  // an episode's label numbers
    std::shared_ptr<const EpisodeBatch> batch = nullptr;  // a relayed batch, for clients of every episode
  };
  struct Bucket {
    std::uint64_t first_seq = 0, last_seq = 0;
    StreamClock::time_point at;  // of its first episode
    EpisodeBatch batch;
    std::shared_ptr<const api::EpisodeSummary> last;  // while open: its frame is built at the close
  };
  // A client's own queue: frames read from the logs and not yet sent, oldest first; episodes
  // merge into the batch at its tail.
  struct Item {
    api::FrameKind kind = api::FrameKind::run;
    StreamClock::time_point at;
    std::shared_ptr<const std::string> text;             // a run/priorities/link, single episode or decision
    std::shared_ptr<const api::EpisodeSummary> episode;  // a single episode's numbers
    std::uint16_t outcome = 0, mode = 0;                 // and its label numbers
    std::optional<EpisodeBatch> batch;                   // or a batch of episodes
    std::size_t bytes = 0;                               // counted against the backlog bound
    bool sealed = false;                                 // a batch that takes no more episodes
    std::uint64_t seq = 0;                               // of its frame (a batch: of its first episode)
  };
  struct Latest {
    std::uint64_t version = 0;
    std::shared_ptr<const std::string> text;
  };
  struct Client {
    api::Subscription subscription;
    std::weak_ptr<StreamSubscriber> subscriber;
    bool single_episodes = false;  // episode_hz 0: reads episodes one by one
    bool every_decision = false;
    std::uint64_t cursor = 0;          // the next run/priorities/link frame, bucket or single it has not read
    std::uint64_t decision_cursor = 0;  // a client of batches and every decision: the next decision
    std::deque<Item> items;  // run/priorities/link frames and episodes, in order
    // Every decision: beside the queue, so that a batch gathering in the queue holds none back;
    // with their sequence numbers, so that each still comes before the episode it led to.
    std::deque<std::pair<std::uint64_t, std::shared_ptr<const std::string>>> decisions;
    std::size_t essential_bytes = 0, essential_frames = 0;
    std::uint64_t tick_seen = 0, decision_seen = 0;
    StreamClock::time_point last_tick{}, last_decision{}, last_batch{};
    unsigned waiting = 0;  // the kinds whose arrival wakes it (bits of FrameKind, and k_bucket)
    unsigned listed = 0;   // the kinds whose waiter list holds it
    std::optional<std::string> overflow;  // why it must be closed
    std::optional<std::string> ended;     // why it is closed normally (the agent was deleted)
  };
  // Waiting for a bucket to close: what wakes a client of batches.
  static constexpr int k_bucket = api::k_frame_kinds;

  void read_logs(Client& c);  // moves what it has not read into its queue
  void add_essential(Client& c, const Entry& e);
  void add_bucket(Client& c, const Bucket& b);
  void add_single(Client& c, const Entry& e);
  void close_bucket(Woken& woken);
  Next pick(Client& c, StreamClock::time_point now);
  void wait(Client& c, Id id, StreamClock::time_point now, Next& n);
  [[nodiscard]] StreamClock::time_point batch_due(const Client& c) const;
  void wake(int kind, Woken& woken);
  void set_waiting(Client& c, unsigned mask);  // and keeps bucket_waiting_ true
  std::uint16_t label(const std::string& name);
  void trim();
  void recompute_rates();
  [[nodiscard]] bool reads_singles(const Client& c) const { return c.single_episodes || c.every_decision; }
  static StreamClock::duration period(double hz);

  const std::int64_t agent_;
  const StreamLimits limits_;
  mutable std::mutex mutex_;
  std::unordered_map<Id, Client> clients_;
  Id next_id_ = 1;
  // In the order of one sequence number: run/priorities/link frames; episodes and decisions
  // one by one, kept only while a client wants them so; closed buckets; and the open one.
  std::deque<Entry> essentials_, singles_;
  std::deque<Bucket> buckets_;
  std::optional<Bucket> open_;
  std::uint64_t next_seq_ = 1;
  std::size_t bytes_ = 0, trim_at_ = 256;
  Latest tick_, decision_;
  std::shared_ptr<const std::vector<std::string>> labels_ = std::make_shared<const std::vector<std::string>>();
  std::vector<Id> waiters_[api::k_frame_kinds + 1];
  double max_rate_[api::k_frame_kinds] = {};
  int single_episode_clients_ = 0, every_decision_clients_ = 0;
  int bucket_waiting_ = 0;  // clients of batches waiting for a bucket with nothing else to send
  // Of ticks, decisions and episodes: when the last came, and the time between them.
  StreamClock::time_point last_publish_[api::k_frame_kinds] = {};
  StreamClock::duration interval_[api::k_frame_kinds] = {StreamClock::duration::max(), StreamClock::duration::max(),
                                                         StreamClock::duration::max(), StreamClock::duration::max(),
                                                         StreamClock::duration::max(), StreamClock::duration::max()};
};

}  // namespace sanrl::server
