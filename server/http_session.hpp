#pragma once
// One HTTP connection: reads requests with limits (1 MiB body, 8 KiB header, 10 s to
// arrive), answers them through api::handle_request, and hands WebSocket upgrades of
// /v1/agents/{id}/stream to a websocket_session.
#include <array>
#include <memory>
#include <optional>

#include "api/metrics.hpp"
#include "api/router.hpp"
#include "server/compute_pool.hpp"
#include "server/net.hpp"

namespace sanrl::server {

class shared_state;

struct ServerContext {
  api::AgentHost& host;
  api::Metrics& metrics;
  api::RouterOptions options;
  std::shared_ptr<shared_state> streams;
  std::chrono::milliseconds request_timeout{10000};  // the whole request must arrive within it
  ComputePool* compute = nullptr;  // where api::is_computed requests run (none: on the network thread)
};

class http_session : public std::enable_shared_from_this<http_session> {
 public:
  static constexpr std::size_t k_header_limit = 8 * 1024;

  http_session(tcp::socket&& socket, ServerContext& context);
  void run();

 private:
  void do_read();
  void on_read(beast::error_code ec, std::size_t bytes);
  void send(api::Response response, bool keep_alive, bool head = false);
  void on_write(bool keep_alive, beast::error_code ec, std::size_t bytes);
  void do_close();
  void drain();  // a lingering close: read what the client still sends, so it sees our answer

  bool drain_on_close_ = false;
  std::array<char, 16384> scratch_{};

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  ServerContext& context_;
  std::optional<http::request_parser<http::string_body>> parser_;
  std::shared_ptr<http::response<http::string_body>> response_;
  std::shared_ptr<ComputePool::Ticket> computing_;  // the computed answer being written
};

}  // namespace sanrl::server
