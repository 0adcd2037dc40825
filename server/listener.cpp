#include "server/listener.hpp"

#include "server/log.hpp"

namespace sanrl::server {

listener::listener(net::io_context& ioc, tcp::endpoint endpoint, ServerContext& context)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), context_(context) {
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(net::socket_base::max_listen_connections);
}

void listener::run() { do_accept(); }

void listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor_.close(ec);
  });
}

void listener::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), beast::bind_front_handler(&listener::on_accept, shared_from_this()));
}

void listener::on_accept(beast::error_code ec, tcp::socket socket) {
  if (ec) {
    if (ec != net::error::operation_aborted) log_warn("accept: " + ec.message());
    if (!acceptor_.is_open()) return;
  } else {
    std::make_shared<http_session>(std::move(socket), context_)->run();
  }
  do_accept();
}

}  // namespace sanrl::server
