#pragma once
// The stream of an agent whose run executes on another daemon of the same database (its
// owner): a WebSocket client of the owner's /v1/agents/{id}/stream per followed agent, whose
// frames are published into this daemon's sink (shared_state) for this daemon's clients, as
// if the run were here. Each frame keeps the owner's text, hence its `wall_time` (latency is
// measured from it); episodes become numbers again (an EpisodeSummary, or an EpisodeBatch
// for an `episodes` frame: StreamChannel::publish), so that the local channel batches and
// thins them for its clients as the owner's does. Priorities frames are not relayed: every
// daemon publishes its own.
//
// Rates: the upstream is asked for what this daemon's clients of the agent want
// (FrameSink::wanted_rate: ticks and decisions at the highest rate, every decision if one
// wants it; every episode if one wants it, else batches at the highest episode_hz), or
// 30/10/10 Hz with no client. The stream protocol has no message to change rates (a client's
// messages are ignored), so when the wanted rates change (checked each second) a second
// connection is made with the new query, and the first stays the one published until a cut:
// the second one's frames are held (bounded) until they begin right after the last episode
// published, then published without what the first already brought (the same frame text, an
// episode index already published; a batch across the cut without the episodes the first sent
// one by one), and the first is closed. Nothing is lost or doubled, but for a change of batch
// rates whose batches never meet within 2 s: then the one batch across the cut counts its
// earlier episodes twice in this daemon's batches (logged; their min and max stay exact).
//
// A lost connection (the owner died, the network) is made again, 100 ms after, doubling to
// 2 s, until stop(). Everything is bounded: the connect (resolve, TCP and handshake) by a
// timeout, a frame by 1 MiB (a larger one closes the connection), the silence of an owner
// by the idle timeout (pings are sent at half of it); frames are published as they are read,
// one read at a time, so nothing queues here (the channel bounds what its clients hold).
//
// Threads: follow, stop and close_all are called from any thread but the io threads need
// not be; each followed agent does all its socket work on a strand of its own, and nothing
// here ever blocks an io thread.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "api/stream.hpp"
#include "server/net.hpp"

namespace sanrl::server {

class shared_state;

struct RelayOptions {
  std::chrono::milliseconds connect_timeout{3000};  // resolve, connect and handshake
  std::chrono::milliseconds idle_timeout{6000};     // nothing from the owner, not even a pong
  std::chrono::milliseconds backoff_min{100}, backoff_max{2000};
  std::chrono::milliseconds rate_check{1000};  // how often the wanted rates are read again
  std::chrono::milliseconds overlap{300};      // both connections read while rates change
  std::size_t max_frame = std::size_t{1} << 20;
  // Asked for when no client of this daemon wants the kind.
  double tick_hz = 30, decision_hz = 10, episode_hz = 10;
};

// The upstream stream target for the rates the sink's clients of the agent want:
// "/v1/agents/{agent}/stream?types=tick,decision,episode,run,link&tick_hz=..".
[[nodiscard]] std::string relay_target(std::int64_t agent, const api::FrameSink& sink, const RelayOptions& options);

class WebSocketRelay final : public api::StreamRelay {
 public:
  WebSocketRelay(net::io_context& ioc, std::shared_ptr<shared_state> sink, RelayOptions options = {});
  ~WebSocketRelay() override;  // close_all()
  WebSocketRelay(const WebSocketRelay&) = delete;
  WebSocketRelay& operator=(const WebSocketRelay&) = delete;

  // base_url: "http://host:port" (a trailing "/" allowed); another scheme is refused (logged).
  void follow(std::int64_t agent, const std::string& base_url) override;
  void stop(std::int64_t agent) override;
  // The daemon is stopping: every relay is closed (without waiting), and follow() does nothing
  // from now on. Call it before the io threads stop.
  void close_all();

  // For tests and metrics: the agents followed, and how many times an agent's relay has been
  // connected (handshakes done, rate changes included).
  [[nodiscard]] std::size_t following() const;
  [[nodiscard]] std::size_t connections(std::int64_t agent) const;

  class Follower;

 private:
  net::io_context& ioc_;
  const std::shared_ptr<shared_state> sink_;
  const RelayOptions options_;
  mutable std::mutex mutex_;
  std::unordered_map<std::int64_t, std::shared_ptr<Follower>> follows_;
  bool closed_ = false;
};

}  // namespace sanrl::server
