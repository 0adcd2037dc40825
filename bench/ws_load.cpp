// Stream load: N WebSocket clients of one agent's stream for T seconds. Prints, as one JSON
// object, the seconds it actually ran, the frames received per type, the latency from a frame
// leaving the host (its wall_time) to its arrival, and every client the server closed (when,
// with which code and reason).
//
//   sanrl_ws_load --port P [--agent A] [--clients N] [--seconds T] [--query 'episode_hz=10']
//                 [--reconnect] [--churn MS] [--read-delay MS] [--threads N]
//
// --reconnect: a client the server closes connects again at once.
// --churn MS:  each connection ends itself after a random 0..MS ms (half of them with a close
//              frame, half by dropping the TCP connection) and connects again: client churn.
// --read-delay MS: each client waits this long before each read (a slow client).
// --threads N: the clients' I/O threads (1 by default).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast.hpp>

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Options {
  unsigned short port = 0;
  std::string agent = "1";
  int clients = 100;
  double seconds = 10;
  std::string query;
  bool reconnect = false;
  int churn_ms = 0;
  int read_delay_ms = 0;
  int threads = 1;
};

struct Closed {
  int client = 0;
  double at = 0;
  int code = 0;
  std::string reason;
};

struct Totals {
  Clock::time_point start = Clock::now();
  std::map<std::string, std::size_t> by_type;
  std::size_t frames = 0, connections = 0, failures = 0, churned = 0;
  std::vector<double> latencies;
  std::vector<Closed> closed;
};

// The frame's "type" and "wall_time", found without parsing the whole frame (a client that
// parsed every frame would be the bottleneck on a 2-core machine).
std::string_view field(std::string_view frame, std::string_view key) {
  const auto at = frame.find(key);
  if (at == std::string_view::npos) return {};
  auto v = frame.substr(at + key.size());
  const auto end = v.find_first_of(",}\"");
  return v.substr(0, end);
}

// Each client counts on its own strand; main() adds them up at the end.
class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(net::io_context& ioc, const Options& o, Clock::time_point start, int index)
      : ioc_(ioc), o_(o), index_(index), rng_(static_cast<unsigned>(index) * 7919U + 1U) {
    t_.start = start;
  }
  const Totals& totals() const { return t_; }

  void start() {
    ws_ = std::make_unique<websocket::stream<beast::tcp_stream>>(strand_);
    buffer_ = std::make_shared<beast::flat_buffer>();  // each connection its own: an old read may still land
    auto& socket = beast::get_lowest_layer(*ws_);
    socket.expires_after(std::chrono::seconds(10));
    socket.async_connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), o_.port),
                         [self = shared_from_this()](beast::error_code ec) { self->on_connect(ec); });
  }

 private:
  void on_connect(beast::error_code ec) {
    if (ec) return fail();
    const std::string target = "/v1/agents/" + o_.agent + "/stream" + (o_.query.empty() ? "" : "?" + o_.query);
    ws_->async_handshake("127.0.0.1", target, [self = shared_from_this()](beast::error_code e) { self->on_handshake(e); });
  }

  void on_handshake(beast::error_code ec) {
    if (ec) return fail();
    beast::get_lowest_layer(*ws_).expires_never();
    ++t_.connections;
    ++generation_;
    if (o_.churn_ms > 0) {
      std::uniform_int_distribution<int> life(0, o_.churn_ms);
      timer_.expires_after(std::chrono::milliseconds(life(rng_)));
      timer_.async_wait([self = shared_from_this(), g = generation_](beast::error_code e) {
        if (!e && g == self->generation_) self->churn();
      });
    }
    read();
  }

  void read() {
    if (o_.read_delay_ms > 0) {
      timer_.expires_after(std::chrono::milliseconds(o_.read_delay_ms));
      timer_.async_wait([self = shared_from_this()](beast::error_code e) {
        if (!e) self->do_read();
      });
      return;
    }
    do_read();
  }

  void do_read() {
    ws_->async_read(*buffer_, [self = shared_from_this(), g = generation_, b = buffer_](beast::error_code ec, std::size_t) {
      self->on_read(ec, g);
    });
  }

  void on_read(beast::error_code ec, unsigned g) {
    if (g != generation_) return;  // a connection this client already ended
    if (ec) {
      if (ec == websocket::error::closed) {
        const auto& why = ws_->reason();
        t_.closed.push_back({index_, seconds(), static_cast<int>(why.code), std::string(why.reason.c_str())});
      } else {
        t_.closed.push_back({index_, seconds(), 0, ec.message()});
      }
      if (o_.reconnect || o_.churn_ms > 0) start();
      return;
    }
    const auto arrived = wall_seconds();
    const auto text = beast::buffers_to_string(buffer_->data());
    buffer_->consume(buffer_->size());
    ++t_.frames;
    ++t_.by_type[std::string(field(text, "\"type\":\"").empty() ? "?" : field(text, "\"type\":\""))];
    const auto wall = field(text, "\"wall_time\":");
    if (!wall.empty()) t_.latencies.push_back(arrived - std::strtod(std::string(wall).c_str(), nullptr));
    read();
  }

  // Ends this connection as a tab closing would (a close frame, or the TCP connection just
  // dropped) and opens the next.
  void churn() {
    ++t_.churned;
    ++generation_;
    timer_.cancel();
    if (t_.churned % 2 == 0) {
      ws_->async_close(websocket::close_code::normal, [](beast::error_code) {});
      // the close finishes on its own; this client moves on to a new connection at once
      auto old = std::move(ws_);
      keep_.push_back(std::move(old));
      if (keep_.size() > 4) keep_.erase(keep_.begin());
    } else {
      beast::error_code ignored;
      beast::get_lowest_layer(*ws_).socket().close(ignored);
    }
    start();
  }

  void fail() {
    ++t_.failures;
    timer_.expires_after(std::chrono::milliseconds(100));
    timer_.async_wait([self = shared_from_this()](beast::error_code e) {
      if (!e) self->start();
    });
  }

  double seconds() const { return std::chrono::duration<double>(Clock::now() - t_.start).count(); }

  net::io_context& ioc_;
  const Options& o_;
  Totals t_;
  int index_;
  std::unique_ptr<websocket::stream<beast::tcp_stream>> ws_;
  std::vector<std::unique_ptr<websocket::stream<beast::tcp_stream>>> keep_;  // closing on their own
  std::shared_ptr<beast::flat_buffer> buffer_;
  net::strand<net::io_context::executor_type> strand_{net::make_strand(ioc_)};
  net::steady_timer timer_{strand_};
  std::minstd_rand rng_;
  unsigned generation_ = 0;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "sanrl_ws_load: %s\nusage: sanrl_ws_load --port P [--agent A] [--clients N] [--seconds T] "
               "[--query Q] [--reconnect] [--churn MS] [--read-delay MS] [--threads N]\n",
               why);
  std::exit(2);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing the value of " + a).c_str());
      return argv[++i];
    };
    try {
      if (a == "--port") o.port = static_cast<unsigned short>(std::stoi(value()));
      else if (a == "--agent") o.agent = value();
      else if (a == "--clients") o.clients = std::stoi(value());
      else if (a == "--seconds") o.seconds = std::stod(value());
      else if (a == "--query") o.query = value();
      else if (a == "--reconnect") o.reconnect = true;
      else if (a == "--churn") o.churn_ms = std::stoi(value());
      else if (a == "--read-delay") o.read_delay_ms = std::stoi(value());
      else if (a == "--threads") o.threads = std::stoi(value());
      else usage(("unknown flag " + a).c_str());
    } catch (const std::logic_error&) {
      usage(("bad value for " + a).c_str());
    }
  }
  if (o.port == 0) usage("--port is required");
  if (o.clients < 1 || o.clients > 10000) usage("--clients: 1 to 10000");
  if (!(o.seconds > 0 && o.seconds <= 3600)) usage("--seconds: more than 0, at most 3600");
  if (o.threads < 1 || o.threads > 64) usage("--threads: 1 to 64");
  return o;
}

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) >= 0x20) out += c;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  net::io_context ioc;
  const auto start = Clock::now();
  std::vector<std::shared_ptr<Client>> all;
  for (int i = 0; i < o.clients; ++i) {
    all.push_back(std::make_shared<Client>(ioc, o, start, i));
    all.back()->start();
  }
  const auto run_for = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::duration<double>(o.seconds));
  std::vector<std::thread> threads;
  for (int i = 1; i < o.threads; ++i) threads.emplace_back([&] { ioc.run_for(run_for); });
  ioc.run_for(run_for);
  for (auto& th : threads) th.join();
  const double ran = std::chrono::duration<double>(Clock::now() - start).count();
  Totals t;
  for (const auto& c : all) {
    const auto& ct = c->totals();
    for (const auto& [type, n] : ct.by_type) t.by_type[type] += n;
    t.frames += ct.frames;
    t.connections += ct.connections;
    t.failures += ct.failures;
    t.churned += ct.churned;
    t.latencies.insert(t.latencies.end(), ct.latencies.begin(), ct.latencies.end());
    t.closed.insert(t.closed.end(), ct.closed.begin(), ct.closed.end());
  }
  std::sort(t.closed.begin(), t.closed.end(), [](const Closed& a, const Closed& b) { return a.at < b.at; });
  std::sort(t.latencies.begin(), t.latencies.end());
  auto pct = [&](double p) {
    return t.latencies.empty()
               ? 0.0
               : t.latencies[std::min(t.latencies.size() - 1, static_cast<std::size_t>(p * static_cast<double>(t.latencies.size())))];
  };
  std::string types;
  for (const auto& [type, n] : t.by_type) types += (types.empty() ? "" : ",") + ("\"" + type + "\":" + std::to_string(n));
  std::string closed;
  for (std::size_t i = 0; i < t.closed.size() && i < 20; ++i) {
    const auto& c = t.closed[i];
    char buf[96];
    std::snprintf(buf, sizeof buf, "{\"client\":%d,\"at\":%.3f,\"code\":%d,\"reason\":\"", c.client, c.at, c.code);
    closed += (closed.empty() ? "" : ",") + std::string(buf) + escape(c.reason) + "\"}";
  }
  std::printf("{\"clients\":%d,\"seconds\":%.2f,\"connections\":%zu,\"connect_failures\":%zu,\"churned\":%zu,"
              "\"frames\":%zu,\"frames_per_s\":%.0f,\"by_type\":{%s},"
              "\"latency_ms\":{\"p50\":%.3f,\"p99\":%.3f,\"max\":%.3f},\"closed_count\":%zu,\"closed\":[%s]}\n",
              o.clients, ran, t.connections, t.failures, t.churned, t.frames, static_cast<double>(t.frames) / ran,
              types.c_str(), 1000 * pct(0.5), 1000 * pct(0.99), t.latencies.empty() ? 0.0 : 1000 * t.latencies.back(),
              t.closed.size(), closed.c_str());
  return 0;
}
