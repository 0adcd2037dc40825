#include "server/http_session.hpp"

#include <variant>

#include "server/log.hpp"
#include "server/shared_state.hpp"
#include "server/websocket_session.hpp"

namespace sanrl::server {
namespace {
api::Response error(int status, const char* code, const std::string& message) {
  return api::error_response({status, code, message, ""});
}
}  // namespace

http_session::http_session(tcp::socket&& socket, ServerContext& context)
    : stream_(std::move(socket)), context_(context) {}

void http_session::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&http_session::do_read, shared_from_this()));
}

void http_session::do_read() {
  parser_.emplace();
  parser_->body_limit(api::k_max_body);
  parser_->header_limit(k_header_limit);
  // The whole request must arrive in time: a client that trickles bytes is cut off.
  stream_.expires_after(context_.request_timeout);
  http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&http_session::on_read, shared_from_this()));
}

void http_session::on_read(beast::error_code ec, std::size_t) {
  if (ec == http::error::end_of_stream) return do_close();
  if (ec == beast::error::timeout) {
    log_debug("closing a connection whose request did not arrive in time");
    return do_close();
  }
  if (ec == http::error::body_limit) {
    drain_on_close_ = true;
    return send(error(413, "payload_too_large", "the body is larger than 1 MiB"), false);
  }
  if (ec == http::error::header_limit) {
    drain_on_close_ = true;
    return send(error(431, "header_too_large", "the request line and headers are larger than 8 KiB"), false);
  }
  if (ec == net::error::operation_aborted || ec == net::error::connection_reset || ec == net::error::eof) return;
  if (ec) {
    drain_on_close_ = true;
    return send(error(400, "bad_request", "malformed HTTP request: " + ec.message()), false);
  }

  auto req = parser_->release();
  if (websocket::is_upgrade(req)) {
    auto target = api::stream_target(std::string(req.target()), context_.host);
    if (auto* response = std::get_if<api::Response>(&target)) return send(std::move(*response), false);
    const auto& t = std::get<api::StreamTarget>(target);
    // What Beast's accept would refuse in plain text, refused here as JSON like any error.
    if (req[http::field::sec_websocket_version] != "13") {
      auto r = error(426, "upgrade_required", "only WebSocket version 13 is supported (Sec-WebSocket-Version: 13)");
      r.headers["Sec-WebSocket-Version"] = "13";
      return send(std::move(r), false);
    }
    if (req[http::field::sec_websocket_key].size() != 24)
      return send(error(400, "bad_request", "the WebSocket handshake needs a Sec-WebSocket-Key of 24 characters"),
                  false);
    stream_.expires_never();
    std::make_shared<websocket_session>(stream_.release_socket(), context_.streams, context_.metrics, t.agent,
                                        t.subscription)
        ->run(std::move(req));
    return;
  }
  api::Request request;
  request.method = std::string(req.method_string());
  request.target = std::string(req.target());
  request.content_type = std::string(req[http::field::content_type]);
  request.authorization = std::string(req[http::field::authorization]);
  request.if_none_match = std::string(req[http::field::if_none_match]);
  request.body = std::move(req.body());
  if (context_.compute != nullptr && api::is_computed(request)) {
    // Worked out on the compute pool; the answer is sent from this session's strand. No read is
    // pending meanwhile, so the next request on the connection waits for this answer.
    const bool keep_alive = req.keep_alive();
    if (auto ticket = context_.compute->take()) {
      context_.compute->post([self = shared_from_this(), request = std::move(request), keep_alive, ticket] {
        auto response = api::handle_request(request, self->context_.host, self->context_.metrics, self->context_.options);
        net::post(self->stream_.get_executor(), [self, keep_alive, ticket, response = std::move(response)]() mutable {
          self->computing_ = ticket;  // let go once written (on_write)
          self->send(std::move(response), keep_alive);
        });
      });
    } else {
      auto busy = error(503, "unavailable",
                        "busy: " + std::to_string(context_.compute->max_taken()) +
                            " computed requests (policies, spreading, validation; --max-policies) are being worked out "
                            "or waiting; try again shortly");
      busy.headers["Retry-After"] = "1";
      send(std::move(busy), keep_alive);
    }
    return;
  }
  send(api::handle_request(request, context_.host, context_.metrics, context_.options), req.keep_alive(),
       req.method() == http::verb::head);
}

void http_session::send(api::Response r, bool keep_alive, bool head) {
  response_ = std::make_shared<http::response<http::string_body>>();
  response_->version(11);
  response_->result(static_cast<unsigned>(r.status));
  response_->set(http::field::server, "sanrld");
  if (!r.content_type.empty() && (!r.body.empty() || (r.status != 204 && r.status != 304)))
    response_->set(http::field::content_type, r.content_type);
  for (const auto& [name, value] : r.headers) response_->set(name, value);
  response_->keep_alive(keep_alive);
  if (head) {
    response_->content_length(r.body.size());  // the length a GET would have, and no body
  } else {
    response_->body() = std::move(r.body);
    response_->prepare_payload();
  }
  stream_.expires_after(std::chrono::seconds(30));
  http::async_write(stream_, *response_,
                    beast::bind_front_handler(&http_session::on_write, shared_from_this(), keep_alive));
}

void http_session::on_write(bool keep_alive, beast::error_code ec, std::size_t) {
  computing_.reset();
  if (ec) return;
  if (!keep_alive) return do_close();
  do_read();
}

void http_session::do_close() {
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  if (drain_on_close_) drain();
}

// Closing with unread input makes the kernel reset the connection, which can destroy the
// answer before the client reads it; so, for a request cut short, read and discard what
// is still coming (for at most 2 s) before the socket closes.
void http_session::drain() {
  stream_.expires_after(std::chrono::seconds(2));
  stream_.async_read_some(net::buffer(scratch_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
    if (!ec) self->drain();
  });
}

}  // namespace sanrl::server
