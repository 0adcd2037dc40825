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
      tick_period_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / tick_hz))),
      tick_timer_(ws_.get_executor()) {}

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
  // A small kernel buffer keeps what a slow client holds up bounded, so the queue above is
  // what decides when it is too slow.
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().set_option(net::socket_base::send_buffer_size(64 * 1024), ignored);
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

namespace {
// What a full queue gives up first: tick frames, then decision frames. Episode, run and
// priorities frames are never dropped; a client that cannot take even those is closed.
int drop_rank(api::FrameKind kind) {
  switch (kind) {
    case api::FrameKind::tick: return 2;
    case api::FrameKind::decision: return 1;
    default: return 0;
  }
}
}  // namespace

void websocket_session::on_send(api::FrameKind kind, std::shared_ptr<const std::string> frame) {
  if (closing_) return;
  if (kind == api::FrameKind::tick) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last_tick_ < tick_period_) {
      pending_tick_ = std::move(frame);
      if (!tick_timer_armed_) {
        tick_timer_armed_ = true;
        tick_timer_.expires_at(last_tick_ + tick_period_);
        tick_timer_.async_wait(beast::bind_front_handler(&websocket_session::on_tick_period, shared_from_this()));
      }
      return;
    }
    last_tick_ = now;
    pending_tick_.reset();  // this one is newer
  }
  enqueue(kind, std::move(frame));
}

void websocket_session::on_tick_period(beast::error_code ec) {
  tick_timer_armed_ = false;
  if (ec || closing_ || !pending_tick_) return;
  last_tick_ = std::chrono::steady_clock::now();
  enqueue(api::FrameKind::tick, std::move(pending_tick_));
  pending_tick_.reset();
}

void websocket_session::enqueue(api::FrameKind kind, std::shared_ptr<const std::string> frame) {
  if (queue_.size() >= k_queue_limit) {
    // Full: drop the most droppable of the queued frames and this one (never the frame
    // being written); with only essential frames left, the client cannot keep up.
    auto victim = queue_.end();
    for (auto it = queue_.begin() + (writing_ ? 1 : 0); it != queue_.end(); ++it)
      if (drop_rank(it->first) > 0 && (victim == queue_.end() || drop_rank(it->first) > drop_rank(victim->first)))
        victim = it;
    metrics_.frame_dropped();
    if (victim != queue_.end() && drop_rank(victim->first) >= drop_rank(kind)) {
      if (drop_rank(kind) > 0) return;  // the new frame is no more important than what is queued
      queue_.erase(victim);
    } else if (drop_rank(kind) > 0) {
      return;
    } else {
      fail_slow();
      return;
    }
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
  if (!queue_.empty()) queue_.pop_front();  // the frame just written
  if (ec) {
    closing_ = true;
    queue_.clear();
    tick_timer_.cancel();
    return;
  }
  if (!queue_.empty() && !closing_) do_write();
}

void websocket_session::fail_slow() {
  log_warn("stream client of agent " + std::to_string(agent_) + " cannot keep up; closing it");
  closing_ = true;
  tick_timer_.cancel();
  // The frame being written must outlive its write; the rest can go.
  queue_.erase(queue_.begin() + (writing_ && !queue_.empty() ? 1 : 0), queue_.end());
  // Closing the socket ends any pending write, so the close never waits behind it.
  beast::get_lowest_layer(ws_).socket().close();
}

void websocket_session::close() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->closing_) return;
    self->closing_ = true;
    self->tick_timer_.cancel();
    if (self->writing_) {
      beast::get_lowest_layer(self->ws_).socket().close();
      return;
    }
    self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code) {});
  });
}

}  // namespace sanrl::server
