#pragma once
// What the agent host and the server share about the stream, and nothing else: the frame
// kinds, the sink frames go to, a client's subscription, and the executor runs go to. The
// server includes this, not the host, so a socket never depends on Eigen or storage.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sanrl::api {

enum class FrameKind { tick, decision, episode, priorities, run, link };
inline constexpr int k_frame_kinds = 6;

[[nodiscard]] std::string_view to_string(FrameKind kind);
[[nodiscard]] std::optional<FrameKind> frame_kind_from_string(std::string_view name);

// One stored episode, as its `episode` frame reports it. The stream builds the frame from
// these numbers only when a client needs it (a client of every episode, or a batch's last):
// at pace max a run stores thousands a second, and batches only sum their numbers.
struct EpisodeSummary {
  std::int64_t agent_id = 0;
  std::int64_t index = 0;
  std::int64_t run_id = 0;
  std::string mode;     // train | test
  std::string outcome;  // the world's
  double reward = 0;
  double duration = 0;
  std::int64_t decisions = 0;
  double wall_time = 0;  // when it left the host
  std::vector<double> components;  // one per goal, in the order of component_names
  std::vector<double> priorities;  // the same
  std::shared_ptr<const std::vector<std::string>> component_names;  // the goals
};

// The `episode` frame (schema EpisodeFrame).
[[nodiscard]] std::string episode_frame(const EpisodeSummary& e);

// One frame, serialized once by the host; an episode is its numbers (its text is built by
// the stream when needed).
struct Frame {
  FrameKind kind = FrameKind::tick;
  std::shared_ptr<const std::string> text;        // null for an episode
  std::shared_ptr<const EpisodeSummary> episode;  // kind == episode only
  // A run frame whose status changed: the episodes before it are sent before it, so that a
  // client sees a run's episodes before its end. Other frames may overtake a batch.
  bool barrier = false;
};

// What a stream client asked for (the query of /v1/agents/{id}/stream). Ticks and decisions
// come at most at their rate, the latest winning, or every decision (decision_hz=all) while
// the client keeps up; episodes one by one (episode_hz 0) or as `episodes` batches at most
// episode_hz times a second. Run, priorities and link frames always come, each of them, in
// order.
struct Subscription {
  static constexpr double k_max_hz = 60;
  static constexpr double k_min_hz = 0.01;  // the slowest positive rate: one frame in 100 s
  unsigned types = 0x3F;  // bit (1 << FrameKind) for each kind wanted
  double tick_hz = 30;
  double decision_hz = 10;
  bool every_decision = false;  // decision_hz=all
  double episode_hz = 10;
  [[nodiscard]] bool wants(FrameKind kind) const { return (types >> static_cast<unsigned>(kind) & 1U) != 0; }
};

// Where stream frames go: serialized once, fanned out by the server.
class FrameSink {
 public:
  virtual ~FrameSink() = default;
  [[nodiscard]] virtual bool has_subscribers(std::int64_t agent) const = 0;
  // The highest rate any client of the agent wants frames of this kind at (per second;
  // 0 for none, infinity for every one), so that the host builds no more of them than
  // someone can be sent.
  [[nodiscard]] virtual double wanted_rate(std::int64_t agent, FrameKind kind) const = 0;
  virtual void publish(std::int64_t agent, Frame frame) = 0;
  // The agent is gone: its clients are sent what they are owed, then closed.
  virtual void end(std::int64_t /*agent*/, const std::string& /*reason*/) {}
};

// The stream of an agent whose run executes on another daemon of the same database (a replica,
// docs/cluster.md): that daemon's own stream of it, relayed into this daemon's sink for this
// daemon's clients. The host says which agents to follow and where; the server connects.
class StreamRelay {
 public:
  virtual ~StreamRelay() = default;
  // From now until stop(agent): the agent's tick, decision, episode and run frames (and link
  // frames) from the stream of the daemon serving at base_url ("http://host:port"), published
  // into this daemon's sink as they arrive, at the rates this daemon's clients of the agent
  // want. Following another base_url replaces the former; a lost connection is made again.
  virtual void follow(std::int64_t agent, const std::string& base_url) = 0;
  virtual void stop(std::int64_t agent) = 0;
};

// Where runs execute (never on the network threads).
class Executor {
 public:
  virtual ~Executor() = default;
  virtual void post(std::function<void()> job) = 0;
};

}  // namespace sanrl::api
