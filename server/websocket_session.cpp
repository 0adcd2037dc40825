#include "server/websocket_session.hpp"

#include <algorithm>

#include "server/log.hpp"
#include "server/shared_state.hpp"

namespace sanrl::server {

websocket_session::websocket_session(tcp::socket&& socket, std::shared_ptr<shared_state> state,
                                     api::Metrics& metrics, std::int64_t agent, api::Subscription subscription)
    : ws_(std::move(socket)),
      state_(std::move(state)),
      metrics_(metrics),
      agent_(agent),
      subscription_(subscription),
      retry_timer_(ws_.get_executor()),
      watchdog_(ws_.get_executor()) {}

websocket_session::~websocket_session() {
  if (channel_) {
    state_->leave(agent_, id_);
    metrics_.websocket_clients(-1);
  }
}

void websocket_session::run(http::request<http::string_body> request) {
  // Subscribed before the handshake's answer goes out: a client that starts a run as soon as
  // its stream is open sees that run from its first frame.
  metrics_.websocket_clients(+1);
  std::tie(channel_, id_) = state_->join(agent_, subscription_, shared_from_this());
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
  // A small kernel buffer keeps what a slow client has queued fresh and bounded, so that the
  // channel above decides what it is sent (the kernel doubles it: 32 KiB in flight).
  beast::error_code ignored;
  auto& socket = beast::get_lowest_layer(ws_).socket();
  socket.set_option(net::socket_base::send_buffer_size(16 * 1024), ignored);
  // Each frame goes at once: Nagle would hold a frame behind the previous one's delayed ACK
  // (up to 40 ms), the stream's latency tail.
  socket.set_option(tcp::no_delay(true), ignored);
  ws_.text(true);
  // Clients have nothing to say: what they send is read and dropped, a few KiB at most.
  ws_.read_message_max(4096);
  accepted_ = true;
  arm_watchdog();
  do_read();
  pump();
}

void websocket_session::do_read() {
  ws_.async_read(buffer_, beast::bind_front_handler(&websocket_session::on_read, shared_from_this()));
}

void websocket_session::on_read(beast::error_code ec, std::size_t) {
  if (ec) {
    // Closed by the client (a close frame, or its end of the connection: it will read no
    // more), or by us. A write still pending would wait for a reader that is gone, so the
    // connection is closed; then the timers let the session go.
    closing_ = true;
    retry_timer_.cancel();
    watchdog_.cancel();
    if (writing_ && ec != websocket::error::closed) {
      beast::error_code ignored;
      beast::get_lowest_layer(ws_).socket().close(ignored);
    }
    return;
  }
  buffer_.consume(buffer_.size());  // clients have nothing to say; the stream is one way
  do_read();
}

void websocket_session::wake() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->writing_)
      self->woken_ = true;  // asked again once the write is done
    else
      self->pump();
  });
}

// Asks the channel for the next frame and writes it; or waits for the time a rate names,
// or for a wake.
void websocket_session::pump() {
  if (writing_ || !channel_ || !accepted_) return;
  if (stopping_) return drain();
  if (closing_) return;
  const auto now = StreamClock::now();
  auto next = channel_->next(id_, now);
  if (next.close) return next.normal_close ? close_normally(*next.close) : close_slow(*next.close);
  if (next.batch) next.frame = std::make_shared<const std::string>(next.batch->render(agent_));
  if (next.frame) {
    writing_ = true;
    more_ = next.more;
    woken_ = false;
    after_write_ = next.retry_at;
    write_started_ = now;
    writing_frame_ = std::move(next.frame);
    metrics_.stream_frame(next.batch ? "episodes" : api::to_string(next.kind));
    ws_.async_write(net::buffer(*writing_frame_),
                    beast::bind_front_handler(&websocket_session::on_write, shared_from_this()));
    return;
  }
  if (next.retry_at) retry_at(*next.retry_at, now);
}

void websocket_session::retry_at(StreamClock::time_point at, StreamClock::time_point now) {
  if (retry_at_ && at >= *retry_at_ && *retry_at_ > now) return;  // an earlier one is armed
  retry_at_ = at;
  retry_timer_.expires_at(at);
  retry_timer_.async_wait(beast::bind_front_handler(&websocket_session::on_retry, shared_from_this()));
}

void websocket_session::on_retry(beast::error_code ec) {
  if (ec) return;  // re-armed for an earlier time, or closing
  retry_at_.reset();
  if (!writing_) pump();
}

void websocket_session::on_write(beast::error_code ec, std::size_t) {
  writing_ = false;
  writing_frame_.reset();
  if (ec) {
    closing_ = true;
    retry_timer_.cancel();
    watchdog_.cancel();
    return;
  }
  // Stopping: the drain starts (or goes on) now, even if this write had nothing after it; the
  // stop that came during it found the session writing and left the drain to this.
  if (stopping_ || more_ || woken_) return pump();
  if (after_write_) retry_at(*after_write_, StreamClock::now());
}

// A few times per stream timeout: a write that has taken no data for the whole timeout, or a
// close handshake past its deadline, ends the connection. One timer per client, not one per
// write, since clients write tens of frames a second.
void websocket_session::arm_watchdog() {
  const auto period = std::max<StreamClock::duration>(state_->limits().timeout / 4, std::chrono::milliseconds(20));
  auto at = StreamClock::now() + period;
  // Never past a close deadline: re-arming (a tick already due when it was set) must not defer it.
  if (close_deadline_) at = std::min(at, *close_deadline_);
  watchdog_.expires_at(at);
  watchdog_.async_wait(beast::bind_front_handler(&websocket_session::on_watchdog, shared_from_this()));
}

void websocket_session::on_watchdog(beast::error_code ec) {
  if (ec) return;
  const auto now = StreamClock::now();
  const auto timeout = state_->limits().timeout;
  beast::error_code ignored;
  if (close_deadline_ && now >= *close_deadline_) {
    beast::get_lowest_layer(ws_).socket().close(ignored);  // the close frame was not taken
    return;
  }
  if (closing_ && !close_deadline_) return;  // closed: the session may go
  if (writing_ && !closing_ && now - write_started_ > timeout) {
    // The socket took nothing for the whole timeout: no close frame can get through either.
    log_warn("stream client of agent " + std::to_string(agent_) + " took no data for " +
             std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count()) + " ms; closing it");
    metrics_.stream_client_closed("stalled");
    closing_ = true;
    retry_timer_.cancel();
    beast::get_lowest_layer(ws_).socket().close(ignored);
    return;
  }
  arm_watchdog();
}

void websocket_session::close_slow(const std::string& reason) {
  log_warn("stream client of agent " + std::to_string(agent_) + ": " + reason + "; closing it");
  metrics_.stream_client_closed("slow");
  closing_ = true;
  retry_timer_.cancel();
  // The close frame says why; a client that does not take even that within the timeout (at
  // least 5 s, to read what it has queued) is cut off.
  close_deadline_ = StreamClock::now() + std::max<StreamClock::duration>(state_->limits().timeout, std::chrono::seconds(5));
  websocket::close_reason why(websocket::close_code::try_again_later, reason.substr(0, 120));
  ws_.async_close(why, [self = shared_from_this()](beast::error_code) { self->watchdog_.cancel(); });
}

// The daemon is stopping: the client is sent what it is still owed (its run's last frame
// above all), then a close frame, 1001; a client that does not take it all within 2 s is cut off.
void websocket_session::close() {
  net::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->closing_ || self->stopping_) return;
    self->stopping_ = true;
    self->retry_timer_.cancel();
    self->close_deadline_ = StreamClock::now() + std::chrono::seconds(2);
    self->arm_watchdog();  // at the deadline at the latest
    // A write in flight goes on to the drain when it completes (on_write).
    if (!self->writing_) self->drain();
  });
}

void websocket_session::drain() {
  if (closing_ || !accepted_) return;  // before the handshake is done, on_accept drains
  auto next = channel_ ? channel_->drain(id_) : StreamChannel::Next{};
  if (next.batch) next.frame = std::make_shared<const std::string>(next.batch->render(agent_));
  if (next.frame) {
    writing_ = true;
    more_ = true;
    write_started_ = StreamClock::now();
    writing_frame_ = std::move(next.frame);
    metrics_.stream_frame(next.batch ? "episodes" : api::to_string(next.kind));
    ws_.async_write(net::buffer(*writing_frame_),
                    beast::bind_front_handler(&websocket_session::on_write, shared_from_this()));
    return;
  }
  closing_ = true;
  ws_.async_close(websocket::close_code::going_away, [self = shared_from_this()](beast::error_code) {
    self->watchdog_.cancel();
  });
}

void websocket_session::close_normally(const std::string& reason) {
  closing_ = true;
  retry_timer_.cancel();
  close_deadline_ = StreamClock::now() + std::chrono::seconds(5);
  websocket::close_reason why(websocket::close_code::normal, reason.substr(0, 120));
  ws_.async_close(why, [self = shared_from_this()](beast::error_code) { self->watchdog_.cancel(); });
}

}  // namespace sanrl::server
