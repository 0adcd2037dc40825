#include "server/stream_relay.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/log.hpp"
#include "server/shared_state.hpp"

namespace sanrl::server {
namespace {

using Clock = std::chrono::steady_clock;

struct Endpoint {
  std::string host, port;
};

// "http://host:port" or "http://[v6]:port", a trailing "/" allowed.
std::optional<Endpoint> parse_base_url(std::string url) {
  constexpr std::string_view scheme = "http://";
  if (url.compare(0, scheme.size(), scheme) != 0) return std::nullopt;
  url.erase(0, scheme.size());
  while (!url.empty() && url.back() == '/') url.pop_back();
  if (url.find('/') != std::string::npos || url.empty()) return std::nullopt;
  Endpoint e;
  std::size_t colon = 0;
  if (url.front() == '[') {
    const auto close = url.find(']');
    if (close == std::string::npos) return std::nullopt;
    e.host = url.substr(1, close - 1);
    colon = close + 1;
    if (colon < url.size() && url[colon] != ':') return std::nullopt;
  } else {
    colon = url.rfind(':');
    e.host = url.substr(0, colon);
  }
  e.port = colon < url.size() ? url.substr(colon + 1) : std::string("80");
  unsigned port = 0;
  auto [p, ec] = std::from_chars(e.port.data(), e.port.data() + e.port.size(), port);
  if (e.host.empty() || ec != std::errc() || p != e.port.data() + e.port.size() || port == 0 || port > 65535)
    return std::nullopt;
  return e;
}

void put_rate(std::string& out, double hz) {
  hz = std::clamp(hz, 0.0, api::Subscription::k_max_hz);
  if (hz > 0) hz = std::max(hz, api::Subscription::k_min_hz);
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, hz);
  out.append(buf, r.ptr);
}

double number(const nlohmann::json& v) {
  return v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();  // null: not finite
}

}  // namespace

std::string relay_target(std::int64_t agent, const api::FrameSink& sink, const RelayOptions& o) {
  const bool local = sink.has_subscribers(agent);
  const double tick = local ? sink.wanted_rate(agent, api::FrameKind::tick) : o.tick_hz;
  const double decision = local ? sink.wanted_rate(agent, api::FrameKind::decision) : o.decision_hz;
  double episode = local ? sink.wanted_rate(agent, api::FrameKind::episode) : o.episode_hz;
  if (episode <= 0) episode = o.episode_hz;  // nobody here wants them yet: the default
  std::string t;
  t.append("/v1/agents/").append(std::to_string(agent)).append("/stream?types=tick,decision,episode,run,link");
  t.append("&tick_hz=");
  put_rate(t, tick);
  t.append("&decision_hz=");
  if (std::isinf(decision))
    t.append("all");
  else
    put_rate(t, decision);
  t.append("&episode_hz=");
  if (std::isinf(episode))
    t.append("0");  // every episode
  else
    put_rate(t, episode);
  return t;
}

// One followed agent at one owner: its connections, on its strand.
class WebSocketRelay::Follower : public std::enable_shared_from_this<Follower> {
 public:
  Follower(net::io_context& ioc, std::shared_ptr<shared_state> sink, const RelayOptions& options, std::int64_t agent,
           std::string url, Endpoint endpoint)
      : strand_(net::make_strand(ioc)),
        sink_(std::move(sink)),
        options_(options),
        agent_(agent),
        url_(std::move(url)),
        endpoint_(std::move(endpoint)),
        retry_timer_(strand_),
        rate_timer_(strand_),
        backoff_(options.backoff_min) {}

  [[nodiscard]] const std::string& url() const { return url_; }
  [[nodiscard]] std::size_t connections() const { return connections_.load(); }

  void start() {
    net::post(strand_, [self = shared_from_this()] {
      self->connect(false);
      self->arm_rate_check();
    });
  }

  void stop() {
    net::post(strand_, [self = shared_from_this()] {
      self->stopped_ = true;
      self->retry_timer_.cancel();
      self->rate_timer_.cancel();
      for (auto* c : {&self->current_, &self->pending_, &self->retiring_}) {
        close(*c);
        c->reset();
      }
    });
  }

 private:
  struct Conn {
    explicit Conn(const net::strand<net::io_context::executor_type>& strand)
        : ws(strand), resolver(strand), timer(strand) {}
    websocket::stream<beast::tcp_stream> ws;
    tcp::resolver resolver;
    net::steady_timer timer;  // the connect deadline; then, retiring, the end of the overlap
    beast::flat_buffer buffer;
    std::string target;
    bool open = false;
  };
  using ConnPtr = std::shared_ptr<Conn>;

  // A connection with the query of the rates wanted now; a replacement is made beside the
  // current one and takes over once open.
  void connect(bool replacement) {
    auto c = std::make_shared<Conn>(strand_);
    c->target = relay_target(agent_, *sink_, options_);
    (replacement ? pending_ : current_) = c;
    c->timer.expires_after(options_.connect_timeout);
    c->timer.async_wait([c](beast::error_code ec) {
      if (ec || c->open) return;
      c->resolver.cancel();
      beast::get_lowest_layer(c->ws).socket().close(ec);
    });
    c->resolver.async_resolve(endpoint_.host, endpoint_.port,
                              [self = shared_from_this(), c](beast::error_code ec, tcp::resolver::results_type r) {
                                self->on_resolve(c, ec, std::move(r));
                              });
  }

  void on_resolve(const ConnPtr& c, beast::error_code ec, const tcp::resolver::results_type& results) {
    if (ec || stopped_) return fail(c, ec);
    beast::get_lowest_layer(c->ws).async_connect(
        results, [self = shared_from_this(), c](beast::error_code e, const tcp::endpoint&) { self->on_connect(c, e); });
  }

  void on_connect(const ConnPtr& c, beast::error_code ec) {
    if (ec || stopped_) return fail(c, ec);
    beast::error_code ignored;
    beast::get_lowest_layer(c->ws).socket().set_option(tcp::no_delay(true), ignored);
    websocket::stream_base::timeout t{};
    t.handshake_timeout = options_.connect_timeout;  // and the closing handshake
    t.idle_timeout = options_.idle_timeout;           // an owner silent for it is gone (pinged at half)
    t.keep_alive_pings = true;
    c->ws.set_option(t);
    c->ws.read_message_max(options_.max_frame);
    std::string host;
    if (endpoint_.host.find(':') != std::string::npos)
      host.append("[").append(endpoint_.host).append("]");
    else
      host = endpoint_.host;
    host.append(":").append(endpoint_.port);
    c->ws.async_handshake(host, c->target,
                          [self = shared_from_this(), c](beast::error_code e) { self->on_handshake(c, e); });
  }

  void on_handshake(const ConnPtr& c, beast::error_code ec) {
    if (ec || stopped_) return fail(c, ec);
    c->open = true;
    c->timer.cancel();
    ++connections_;
    backoff_ = options_.backoff_min;
    if (c == pending_) {
      // The new rates are in force: the old connection is read a moment more, then closed.
      retiring_ = std::move(current_);
      current_ = std::move(pending_);
      pending_.reset();
      if (retiring_) {
        retiring_->timer.expires_after(options_.overlap);
        retiring_->timer.async_wait([self = shared_from_this(), old = retiring_](beast::error_code e) {
          if (e) return;
          close(old);
          if (self->retiring_ == old) self->retiring_.reset();
        });
      }
    }
    log_debug(std::string("relaying agent ").append(std::to_string(agent_)).append(" from ").append(url_).append(c->target));
    read(c);
  }

  void read(const ConnPtr& c) {
    c->ws.async_read(c->buffer, [self = shared_from_this(), c](beast::error_code ec, std::size_t) {
      self->on_read(c, ec);
    });
  }

  void on_read(const ConnPtr& c, beast::error_code ec) {
    if (ec) return fail(c, ec);
    if (stopped_) return;
    if (c->ws.got_text()) relay(beast::buffers_to_string(c->buffer.data()));
    c->buffer.consume(c->buffer.size());
    read(c);
  }

  void fail(const ConnPtr& c, beast::error_code ec) {
    if (c == pending_) {
      pending_.reset();  // the current one goes on; the next rate check tries again
    } else if (c == current_) {
      log_debug(std::string("relay of agent ").append(std::to_string(agent_)).append(" from ").append(url_)
                    .append(": ").append(ec.message()));
      current_.reset();
      if (pending_) {
        current_ = std::move(pending_);  // being made: it will do
        pending_.reset();
      } else if (!stopped_) {
        schedule_retry();
      }
    } else if (c == retiring_) {
      retiring_.reset();
    }
    close(c);
  }

  void schedule_retry() {
    retry_timer_.expires_after(backoff_);
    backoff_ = std::min(backoff_ * 2, options_.backoff_max);
    retry_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->stopped_ || self->current_) return;
      self->connect(false);
    });
  }

  void arm_rate_check() {
    rate_timer_.expires_after(options_.rate_check);
    rate_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->stopped_) return;
      const auto& c = self->current_;
      if (c && c->open && !self->pending_ && !self->retiring_ &&
          relay_target(self->agent_, *self->sink_, self->options_) != c->target)
        self->connect(true);
      self->arm_rate_check();
    });
  }

  static void close(const ConnPtr& c) {
    if (!c) return;
    beast::error_code ignored;
    c->timer.cancel();
    if (c->open) {
      c->open = false;
      // Bounded by the handshake timeout; a pending read ends with it.
      c->ws.async_close(websocket::close_code::normal, [c](beast::error_code) {});
    } else {
      c->resolver.cancel();
      beast::get_lowest_layer(c->ws).socket().close(ignored);
    }
  }

  // One frame of the owner's stream, into the local sink.
  void relay(std::string text) {
    auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return;
    auto type_it = j.find("type");
    if (type_it == j.end() || !type_it->is_string()) return;
    const auto& type = type_it->get_ref<const std::string&>();
    if (type == "episode") {
      auto e = summary(j);
      if (!e || e->index <= last_episode_) return;  // brought already by the other connection
      last_episode_ = e->index;
      sink_->publish(agent_, api::Frame{api::FrameKind::episode, nullptr, std::move(e), false});
      return;
    }
    if (type == "episodes") {
      auto last = j.find("last");
      if (last == j.end() || !last->is_number_integer() || last->get<std::int64_t>() <= last_episode_) return;
      last_episode_ = last->get<std::int64_t>();
      // Read back into its numbers by the channel (StreamChannel::publish, parse_episodes_frame).
      sink_->publish(agent_, api::Frame{api::FrameKind::episode, std::make_shared<const std::string>(std::move(text)),
                                        nullptr, false});
      return;
    }
    const auto kind = api::frame_kind_from_string(type);
    if (!kind || *kind == api::FrameKind::priorities || *kind == api::FrameKind::episode) return;
    if (seen(text)) return;
    // A run frame is a barrier: the owner's stream sends one only after the episodes before it.
    const bool barrier = *kind == api::FrameKind::run;
    sink_->publish(agent_, api::Frame{*kind, std::make_shared<const std::string>(std::move(text)), nullptr, barrier});
  }

  // Whether this text was relayed lately (by the other connection, while rates change); a
  // frame's text holds its wall_time, so two frames are never the same text.
  bool seen(const std::string& text) {
    const std::pair key{std::hash<std::string>{}(text), text.size()};
    if (std::find(recent_.begin(), recent_.end(), key) != recent_.end()) return true;
    recent_[recent_next_] = key;
    recent_next_ = (recent_next_ + 1) % recent_.size();
    return false;
  }

  // An `episode` frame back into the numbers it was built from (api::episode_frame).
  std::shared_ptr<const api::EpisodeSummary> summary(const nlohmann::json& j) {
    auto integer = [&](const char* key) -> std::optional<std::int64_t> {
      auto it = j.find(key);
      if (it == j.end() || !it->is_number_integer()) return std::nullopt;
      return it->get<std::int64_t>();
    };
    auto text = [&](const char* key) {
      auto it = j.find(key);
      return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
    };
    auto real = [&](const char* key) {
      auto it = j.find(key);
      return it == j.end() ? std::numeric_limits<double>::quiet_NaN() : number(*it);
    };
    const auto index = integer("episode");
    if (!index) return nullptr;
    auto e = std::make_shared<api::EpisodeSummary>();
    e->agent_id = integer("agent_id").value_or(agent_);
    e->index = *index;
    e->run_id = integer("run_id").value_or(0);
    e->mode = text("mode");
    e->outcome = text("outcome");
    e->reward = real("reward");
    e->duration = real("duration");
    e->decisions = integer("decisions").value_or(0);
    e->wall_time = real("wall_time");
    // Components and priorities by goal, in the order of the names (as the frame writes them).
    std::vector<std::string> names;
    const auto components = j.find("components"), priorities = j.find("priorities");
    if (components != j.end() && components->is_object())
      for (auto it = components->begin(); it != components->end(); ++it) names.push_back(it.key());
    if (priorities != j.end() && priorities->is_object())
      for (auto it = priorities->begin(); it != priorities->end(); ++it)
        if (std::find(names.begin(), names.end(), it.key()) == names.end()) names.push_back(it.key());
    std::sort(names.begin(), names.end());
    if (!names_ || *names_ != names) names_ = std::make_shared<const std::vector<std::string>>(std::move(names));
    e->component_names = names_;
    for (auto [from, to] : {std::pair{components, &e->components}, std::pair{priorities, &e->priorities}}) {
      if (from == j.end() || !from->is_object()) continue;
      // Only a prefix can be written (api::episode_frame): a goal missing ends the vector.
      for (const auto& name : *names_) {
        auto it = from->find(name);
        if (it == from->end()) break;
        to->push_back(number(*it));
      }
    }
    return e;
  }

  net::strand<net::io_context::executor_type> strand_;
  const std::shared_ptr<shared_state> sink_;
  const RelayOptions options_;
  const std::int64_t agent_;
  const std::string url_;
  const Endpoint endpoint_;
  net::steady_timer retry_timer_, rate_timer_;
  std::chrono::milliseconds backoff_;
  ConnPtr current_, pending_, retiring_;
  bool stopped_ = false;
  std::atomic<std::size_t> connections_{0};
  // What was relayed already: the latest episode index, and the last frames' texts.
  std::int64_t last_episode_ = std::numeric_limits<std::int64_t>::min();
  std::array<std::pair<std::size_t, std::size_t>, 128> recent_{};
  std::size_t recent_next_ = 0;
  std::shared_ptr<const std::vector<std::string>> names_;  // the goals, shared by the episodes
};

WebSocketRelay::WebSocketRelay(net::io_context& ioc, std::shared_ptr<shared_state> sink, RelayOptions options)
    : ioc_(ioc), sink_(std::move(sink)), options_(options) {}

WebSocketRelay::~WebSocketRelay() { close_all(); }

void WebSocketRelay::follow(std::int64_t agent, const std::string& base_url) {
  auto endpoint = parse_base_url(base_url);
  std::shared_ptr<Follower> former, started;  // stopped and started after the lock
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    auto it = follows_.find(agent);
    if (it != follows_.end() && it->second->url() == base_url) return;
    if (it != follows_.end()) {
      former = std::move(it->second);
      follows_.erase(it);
    }
    if (endpoint) {
      started = std::make_shared<Follower>(ioc_, sink_, options_, agent, base_url, std::move(*endpoint));
      follows_.emplace(agent, started);
    }
  }
  if (!endpoint) log_warn(std::string("cannot relay agent ").append(std::to_string(agent)).append(" from \"")
                              .append(base_url).append("\": expected http://host:port"));
  if (former) former->stop();
  if (started) started->start();
}

void WebSocketRelay::stop(std::int64_t agent) {
  std::shared_ptr<Follower> gone;
  {
    std::lock_guard lock(mutex_);
    auto it = follows_.find(agent);
    if (it == follows_.end()) return;
    gone = std::move(it->second);
    follows_.erase(it);
  }
  gone->stop();
}

void WebSocketRelay::close_all() {
  std::unordered_map<std::int64_t, std::shared_ptr<Follower>> all;
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
    all.swap(follows_);
  }
  for (auto& [agent, f] : all) f->stop();
}

std::size_t WebSocketRelay::following() const {
  std::lock_guard lock(mutex_);
  return follows_.size();
}

std::size_t WebSocketRelay::connections(std::int64_t agent) const {
  std::lock_guard lock(mutex_);
  auto it = follows_.find(agent);
  return it == follows_.end() ? 0 : it->second->connections();
}

}  // namespace sanrl::server
