#include "server/stream_relay.hpp"

#include <algorithm>
#include <array>
#include <deque>
#include <map>
#include <unordered_set>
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
    double episode_hz = 0;  // what it asked for: 0 every episode, else batches at most this often
    bool open = false;
  };
  // A frame read, and what it says of episodes.
  struct Parsed {
    api::FrameKind kind = api::FrameKind::tick;
    std::shared_ptr<const std::string> text;               // a tick, decision, run, link or `episodes`
    std::shared_ptr<const api::EpisodeSummary> episode;    // an `episode` frame's numbers
    bool batch = false;                                     // text is an `episodes` frame
    std::int64_t first = 0, last = -1;                      // the episodes it holds
    [[nodiscard]] bool episodes() const { return kind == api::FrameKind::episode; }
  };
  using ConnPtr = std::shared_ptr<Conn>;

  // A connection with the query of the rates wanted now; a replacement is made beside the
  // current one and takes over once open.
  void connect(bool replacement) {
    auto c = std::make_shared<Conn>(strand_);
    c->target = relay_target(agent_, *sink_, options_);
    if (auto at = c->target.find("episode_hz="); at != std::string::npos) c->episode_hz = std::stod(c->target.substr(at + 11));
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
      // The new rates: the old connection stays what is published until a cut (cut_soon).
      retiring_ = std::move(current_);
      current_ = std::move(pending_);
      pending_.reset();
      held_.clear();
      held_bytes_ = 0;
      if (retiring_) {
        // Its batch gathering is sent within its period: it is read at least that long.
        const auto period = retiring_->episode_hz > 0
                                ? std::chrono::duration_cast<std::chrono::milliseconds>(
                                      std::chrono::duration<double>(1.5 / retiring_->episode_hz))
                                : std::chrono::milliseconds(0);
        const auto wait = std::min<std::chrono::milliseconds>(std::max(options_.overlap, period), k_max_overlap);
        cut_from_ = Clock::now() + wait;
        cut_by_ = cut_from_ + k_cut_grace;
        arm_cut();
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
    if (c->ws.got_text()) relay(c, beast::buffers_to_string(c->buffer.data()));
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
      if (retiring_) {
        // The new one is lost while the old still goes on: the old one stays.
        current_ = std::move(retiring_);
        retiring_.reset();
        held_.clear();
        held_bytes_ = 0;
      } else if (pending_) {
        current_ = std::move(pending_);  // being made: it will do
        pending_.reset();
      } else if (!stopped_) {
        schedule_retry();
      }
      close(c);
      return;
    } else if (c == retiring_) {
      cut();  // the old one is gone: the new one takes over now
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

  // The switch to a new connection (new rates). Until the cut, what the old one brings is
  // published and what the new one brings is held (bounded); the cut comes at an episode where
  // the new one's frames begin (the episode after the last one published; with no episode
  // yet, once the old one has been read for its batch period, so that the batch it gathers
  // has come out), so that nothing is lost or doubled; the held
  // frames are then published (what the old one brought already dropped). A batch of the
  // new one that began before (the old one sent every episode, the new one batches) has the
  // episodes already published taken out of its numbers (episodes_after); when no such cut
  // comes within the grace (batch rates changed: neither stream's batches begin where the
  // other's end), the cut is made anyway, and the one batch across it counts its earlier
  // episodes twice in this daemon's batches (logged).
  static constexpr std::chrono::milliseconds k_max_overlap{10000}, k_cut_grace{2000};
  static constexpr std::size_t k_held_frames = 4096, k_held_bytes = std::size_t{8} << 20, k_singles = 4096;

  void arm_cut() {
    retiring_->timer.expires_at(std::max(cut_from_, Clock::now() + std::chrono::milliseconds(20)));
    retiring_->timer.async_wait([self = shared_from_this(), old = retiring_](beast::error_code e) {
      if (e || self->retiring_ != old) return;
      if (Clock::now() >= self->cut_by_) {
        log_debug(std::string("relay of agent ").append(std::to_string(self->agent_))
                      .append(": no clean cut between the old rates and the new; cut anyway"));
        self->cut();
      } else if (!self->cut_soon()) {
        self->arm_cut();
      }
    });
  }

  // Whether the held frames begin right after what is published (or there is no episode to
  // miss); if so, the cut is made.
  bool cut_soon() {
    if (!retiring_) return false;
    const Parsed* next = nullptr;
    bool any = false;
    for (const auto& h : held_) {
      if (!h.episodes()) continue;
      any = true;
      if (h.last > last_episode_) {
        next = &h;
        break;
      }
    }
    // A cut where the held frames begin right after what is published is exact at once;
    // with no episode held beyond it, only once the old one's batch gathering has come out.
    const bool clean = next ? next->first == last_episode_ + 1 || (next->batch && next->first <= last_episode_ && covered(next->first))
                            : Clock::now() >= cut_from_ &&
                                  (!any || current_->episode_hz <= 0 || retiring_->episode_hz <= 0);
    if (clean) cut();
    return clean;
  }

  void cut() {
    auto old = std::move(retiring_);
    retiring_.reset();
    auto held = std::move(held_);
    held_.clear();
    held_bytes_ = 0;
    const bool singles = current_ && current_->episode_hz <= 0;
    for (auto& h : held) publish(h, singles);
    close(old);
  }

  // One frame of the owner's stream: published, or held while the rates change.
  void relay(const ConnPtr& c, std::string text) {
    auto p = parse(std::move(text));
    if (!p) return;
    if (retiring_ && c == current_) {
      held_bytes_ += p->text ? p->text->size() : 256;
      held_.push_back(std::move(*p));
      if (held_.size() > k_held_frames || held_bytes_ > k_held_bytes) return cut();
      cut_soon();
      return;
    }
    if (c != current_ && c != retiring_) return;  // closing
    if (c == retiring_ && p->episodes()) {
      // The new one's frames begin at this very episode: the cut is here.
      for (const auto& h : held_) {
        if (!h.episodes() || h.last <= last_episode_) continue;
        if (h.first == p->first && p->first == last_episode_ + 1) return cut();
        break;
      }
    }
    publish(*p, c == current_ ? c->episode_hz <= 0 : retiring_->episode_hz <= 0);
    if (retiring_) cut_soon();
  }

  std::optional<Parsed> parse(std::string text) {
    auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return std::nullopt;
    auto type_it = j.find("type");
    if (type_it == j.end() || !type_it->is_string()) return std::nullopt;
    const auto& type = type_it->get_ref<const std::string&>();
    Parsed p;
    if (type == "episode") {
      p.kind = api::FrameKind::episode;
      p.episode = summary(j);
      if (!p.episode) return std::nullopt;
      p.first = p.last = p.episode->index;
      return p;
    }
    if (type == "episodes") {
      auto first = j.find("first"), last = j.find("last");
      if (first == j.end() || last == j.end() || !first->is_number_integer() || !last->is_number_integer())
        return std::nullopt;
      p.kind = api::FrameKind::episode;
      p.batch = true;
      p.first = first->get<std::int64_t>();
      p.last = last->get<std::int64_t>();
      p.text = std::make_shared<const std::string>(std::move(text));
      return p;
    }
    const auto kind = api::frame_kind_from_string(type);
    // Priorities are not asked for (every daemon publishes its own); ignored if they come.
    if (!kind || *kind == api::FrameKind::priorities || *kind == api::FrameKind::episode) return std::nullopt;
    p.kind = *kind;
    p.text = std::make_shared<const std::string>(std::move(text));
    return p;
  }

  // Into the local sink, unless it was published already (by the other connection, while the
  // rates change). `singles`: its connection sends every episode (kept, for episodes_after).
  void publish(const Parsed& p, bool singles) {
    if (!p.episodes()) {
      if (seen(*p.text)) return;
      // A run frame is a barrier: the owner's stream sends one only after the episodes before it.
      sink_->publish(agent_, api::Frame{p.kind, p.text, nullptr, p.kind == api::FrameKind::run});
      return;
    }
    if (p.last <= last_episode_) return;
    if (p.episode) {
      last_episode_ = p.last;
      if (singles) {
        singles_.push_back(p.episode);
        if (singles_.size() > k_singles) singles_.pop_front();
      }
      sink_->publish(agent_, api::Frame{api::FrameKind::episode, nullptr, p.episode, false});
      return;
    }
    // An `episodes` batch: read back into its numbers by the channel (StreamChannel::publish).
    auto text = p.text;
    if (p.first <= last_episode_) {
      if (auto rest = episodes_after(*p.text, last_episode_))
        text = std::make_shared<const std::string>(std::move(*rest));
      else
        log_debug(std::string("relay of agent ").append(std::to_string(agent_)).append(": a batch from episode ")
                      .append(std::to_string(p.first)).append(" counts episodes up to ")
                      .append(std::to_string(last_episode_)).append(" again"));
    }
    last_episode_ = p.last;
    sink_->publish(agent_, api::Frame{api::FrameKind::episode, std::move(text), nullptr, false});
  }

  // Whether the episodes from `first` to the last published are all among those kept one by one.
  [[nodiscard]] bool covered(std::int64_t first) const {
    if (first > last_episode_) return true;
    if (singles_.empty() || singles_.back()->index != last_episode_) return false;
    const auto n = static_cast<std::size_t>(last_episode_ - first + 1);
    return n <= singles_.size() && singles_[singles_.size() - n]->index == first;
  }

  // An `episodes` frame without its episodes up to `published` (kept one by one): its counts
  // and sums less theirs; its min and max stay (they bound the rest).
  std::optional<std::string> episodes_after(const std::string& text, std::int64_t published) const {
    auto j = nlohmann::json::parse(text, nullptr, false);
    const auto first = j.value("first", std::int64_t{0}), count = j.value("count", std::int64_t{0});
    if (!covered(first)) return std::nullopt;
    const auto n = static_cast<std::size_t>(published - first + 1);
    if (static_cast<std::int64_t>(n) >= count) return std::nullopt;
    const double total = static_cast<double>(count), rest = static_cast<double>(count) - static_cast<double>(n);
    double reward = number(j["reward"]["mean"]) * total;
    std::map<std::string, double> components;
    for (auto it = j["components"].begin(); it != j["components"].end(); ++it)
      components[it.key()] = number(it.value()) * total;
    for (std::size_t i = singles_.size() - n; i < singles_.size(); ++i) {
      const auto& e = *singles_[i];
      reward -= e.reward;
      for (std::size_t g = 0; e.component_names && g < e.components.size() && g < e.component_names->size(); ++g)
        components[(*e.component_names)[g]] -= e.components[g];
      for (auto [key, label] : {std::pair{"outcomes", &e.outcome}, std::pair{"modes", &e.mode}}) {
        auto& counts = j[key];
        if (!counts.contains(*label)) continue;
        const auto left = counts[*label].get<std::int64_t>() - 1;
        if (left > 0)
          counts[*label] = left;
        else
          counts.erase(*label);
      }
    }
    j["first"] = published + 1;
    j["count"] = count - static_cast<std::int64_t>(n);
    j["reward"]["mean"] = reward / rest;
    for (auto& [name, sum] : components) j["components"][name] = sum / rest;
    return j.dump();
  }

  // Whether this text was relayed lately (by the other connection, while rates change); a
  // frame's text holds its wall_time, so two frames are never the same text.
  bool seen(const std::string& text) {
    const std::uint64_t key = std::hash<std::string>{}(text) ^ (static_cast<std::uint64_t>(text.size()) << 48);
    if (!recent_set_.insert(key).second) return true;
    recent_.push_back(key);
    if (recent_.size() > k_recent) {
      recent_set_.erase(recent_.front());
      recent_.pop_front();
    }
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
  static constexpr std::size_t k_recent = 4096;
  std::deque<std::uint64_t> recent_;
  std::unordered_set<std::uint64_t> recent_set_;
  // The switch to new rates (cut_soon): what the new connection brought, held; when the cut may come.
  std::deque<Parsed> held_;
  std::size_t held_bytes_ = 0;
  Clock::time_point cut_from_{}, cut_by_{};
  std::deque<std::shared_ptr<const api::EpisodeSummary>> singles_;  // the last published one by one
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
