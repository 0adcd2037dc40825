#pragma once
// One stream client. It pulls its frames from the agent's channel, one write at a time: when
// a write completes, when the channel wakes it, or when a rate it asked for allows the next
// frame. A client that reads slowly therefore just pulls less often; it is closed only when
// its channel says it cannot keep up, or when one write has taken longer than the stream
// timeout, and it never slows a run or another client.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "api/metrics.hpp"
#include "api/stream.hpp"
#include "server/net.hpp"
#include "server/stream_channel.hpp"

namespace sanrl::server {

class shared_state;

class websocket_session : public std::enable_shared_from_this<websocket_session>, public StreamSubscriber {
 public:
  websocket_session(tcp::socket&& socket, std::shared_ptr<shared_state> state, api::Metrics& metrics,
                    std::int64_t agent, api::Subscription subscription);
  ~websocket_session() override;

  void run(http::request<http::string_body> request);
  // Thread-safe: the channel has a frame this client may send now.
  void wake() override;
  // Thread-safe: the daemon is stopping.
  void close() override;

 private:
  void on_accept(beast::error_code ec);
  void do_read();
  void on_read(beast::error_code ec, std::size_t bytes);
  void pump();
  void on_retry(beast::error_code ec);
  void retry_at(StreamClock::time_point at, StreamClock::time_point now);
  void on_write(beast::error_code ec, std::size_t bytes);
  void arm_watchdog();
  void on_watchdog(beast::error_code ec);
  void close_slow(const std::string& reason);
  void close_normally(const std::string& reason);
  void drain();

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<shared_state> state_;
  api::Metrics& metrics_;
  std::int64_t agent_;
  api::Subscription subscription_;
  std::shared_ptr<StreamChannel> channel_;
  StreamChannel::Id id_ = 0;
  std::shared_ptr<const std::string> writing_frame_;  // must outlive its write
  net::steady_timer retry_timer_;  // the next frame a rate allows
  net::steady_timer watchdog_;     // a write, or the closing handshake, that takes too long (periodic)
  std::optional<StreamClock::time_point> retry_at_;
  StreamClock::time_point write_started_{};
  std::optional<StreamClock::time_point> close_deadline_;  // a close frame sent: cut off after
  std::optional<StreamClock::time_point> after_write_;  // when to ask again once the write is done
  bool writing_ = false, closing_ = false;
  bool stopping_ = false;  // the daemon is stopping: what is owed, then 1001
  bool accepted_ = false;  // the handshake is done: frames may be written
  bool more_ = false;   // the channel has more to send at once
  bool woken_ = false;  // woken while writing
};

}  // namespace sanrl::server
