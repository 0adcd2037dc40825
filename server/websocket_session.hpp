#pragma once
// One stream client. Frames arrive from any thread and are queued on the session's strand;
// one write at a time. The queue is bounded: tick frames are dropped first, then decision
// frames, and a client that cannot keep up with the rest (episode, run, priorities) is
// closed, so it never slows a run or another client.
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <string>

#include "api/agent_host.hpp"
#include "api/metrics.hpp"
#include "server/net.hpp"

namespace sanrl::server {

class shared_state;

class websocket_session : public std::enable_shared_from_this<websocket_session> {
 public:
  static constexpr std::size_t k_queue_limit = 256;

  websocket_session(tcp::socket&& socket, std::shared_ptr<shared_state> state, api::Metrics& metrics,
                    std::int64_t agent, double tick_hz);
  ~websocket_session();

  void run(http::request<http::string_body> request);
  // Thread-safe: posts the frame onto this session's strand.
  void send(api::FrameKind kind, std::shared_ptr<const std::string> frame);
  void close();

 private:
  using Frame = std::pair<api::FrameKind, std::shared_ptr<const std::string>>;

  void on_accept(beast::error_code ec);
  void do_read();
  void on_read(beast::error_code ec, std::size_t bytes);
  void on_send(api::FrameKind kind, std::shared_ptr<const std::string> frame);
  void enqueue(api::FrameKind kind, std::shared_ptr<const std::string> frame);
  void on_tick_period(beast::error_code ec);
  void do_write();
  void on_write(beast::error_code ec, std::size_t bytes);
  void fail_slow();

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<shared_state> state_;
  api::Metrics& metrics_;
  std::int64_t agent_;
  std::chrono::steady_clock::duration tick_period_;
  std::chrono::steady_clock::time_point last_tick_{};
  // This client's tick rate, latest wins: a tick inside the period waits for its end,
  // replaced by any newer one, so the last state of a burst is always shown.
  std::shared_ptr<const std::string> pending_tick_;
  net::steady_timer tick_timer_;
  bool tick_timer_armed_ = false;
  std::deque<Frame> queue_;
  bool writing_ = false, joined_ = false, closing_ = false;
};

}  // namespace sanrl::server
