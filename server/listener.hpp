#pragma once
// Accepts connections, each on its own strand, and starts an http_session for it.
#include <memory>

#include "server/http_session.hpp"
#include "server/net.hpp"

namespace sanrl::server {

class listener : public std::enable_shared_from_this<listener> {
 public:
  // Binds at once (port 0 picks a free one); throws on failure.
  listener(net::io_context& ioc, tcp::endpoint endpoint, ServerContext& context);
  void run();
  void stop();
  [[nodiscard]] tcp::endpoint local_endpoint() const { return acceptor_.local_endpoint(); }

 private:
  void do_accept();
  void on_accept(beast::error_code ec, tcp::socket socket);

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  ServerContext& context_;
};

}  // namespace sanrl::server
