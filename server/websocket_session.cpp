#include "server/websocket_session.hpp"

#include "server/log.hpp"
#include "server/shared_state.hpp"

namespace sanrl::server {

websocket_session::websocket_session(tcp::socket&& socket, std::shared_ptr<shared_state> state,
                                     api::Metrics& metrics, std::int64_t agent, double tick_hz)
    : ws_(std::move(socket)),
      state_(std::move(state)),
      metrics_(metrics),
      agent_(agent),
      tick_period_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / tick_hz))) {}

websocket_session::~websocket_session() {
  if (joined_) {
    state_->leave(agent_, this);
    metrics_.websocket_clients(-1);
  }
}

void websocket_session::run(http::request<http::string_body> request) {
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(http::field::server, "sanrld"); }));
  ws_.async_accept(request, beast::bind_front_handler(&websocket_session::on_accept, shared_from_this()));
}

void websocket_session::on_accept(beast::error_code ec) {
  if (ec) {
    log_debug("websocket accept: " + ec.message());
    return;
  }
  joined_ = true;
  metrics_.websocket_clients(+1);
  state_->join(agent_, shared_from_this());
  do_read();
}

void websocket_session::do_read() {
  ws_.async_read(buffer_, beast::bind_front_handler(&websocket_session::on_read, shared_from_this()));
}

void websocket_session::on_read(beast::error_code ec, std::size_t) {
  if (ec) return;  // closed by the client, or by us
  buffer_.consume(buffer_.size());  // clients have nothing to say; the stream is one way
  do_read();
}

void websocket_session::send(api::FrameKind kind, std::shared_ptr<const std::string> frame) {
  net::post(ws_.get_executor(),
            beast::bind_front_handler(&websocket_session::on_send, shared_from_this(), kind, std::move(frame)));
}

void websocket_session::on_send(api::FrameKind kind, std::shared_ptr<const std::string> frame) {
  if (closing_) return;
  if (kind == api::FrameKind::tick) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_tick_ < tick_period_) return;  // this client's tick rate
    if (queue_.size() >= k_queue_limit) {
      metrics_.frame_dropped();
      return;
    }
    last_tick_ = now;
  } else if (queue_.size() >= k_queue_limit) {
    // Full: make room by dropping a queued tick frame (never the one being written).
    auto it = queue_.begin() + (writing_ ? 1 : 0);
    for (; it != queue_.end() && it->first != api::FrameKind::tick; ++it) {
    }
    if (it == queue_.end()) {
      metrics_.frame_dropped();
      fail_slow();
      return;
    }
    queue_.erase(it);
    metrics_.frame_dropped();
  }
  queue_.emplace_back(kind, std::move(frame));
  if (!writing_) do_write();
}

void websocket_session::do_write() {
  writing_ = true;
  ws_.text(true);
  ws_.async_write(net::buffer(*queue_.front().second),
                  beast::bind_front_handler(&websocket_session::on_write, shared_from_this()));
}

void websocket_session::on_write(beast::error_code ec, std::size_t) {
  writing_ = false;
  if (ec) {
    closing_ = true;
    return;
  }
  queue_.pop_front();
  if (!queue_.empty() && !closing_) do_write();
}

void websocket_session::fail_slow() {
  log_warn("stream client of agent " + std::to_string(agent_) + " cannot keep up; closing it");
  closing_ = true;
  queue_.clear();
  // Closing the socket ends any pending write, so the close never waits behind it.
  beast::get_lowest_layer(ws_).socket().close();
}

void websocket_session::close() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->closing_) return;
    self->closing_ = true;
    if (self->writing_) {
      beast::get_lowest_layer(self->ws_).socket().close();
      return;
    }
    self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code) {});
  });
}

}  // namespace sanrl::server
