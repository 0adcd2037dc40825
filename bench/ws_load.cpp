// Stream load: N WebSocket clients of one agent's stream for T seconds. Prints, as one JSON
// object, the seconds it actually ran, the frames received per type, the latency from a frame
// leaving the host (its wall_time) to its arrival, and every client the server closed (when,
// with which code and reason).
//
//   sanrl_ws_load --port P [--agent A] [--clients N] [--seconds T] [--query 'episode_hz=10']
//                 [--reconnect] [--churn MS] [--read-delay MS] [--threads N] [--warmup S]
//
// --reconnect: a client the server closes connects again at once.
// --churn MS:  each connection ends itself after a random 0..MS ms (half of them with a close
//              frame, half by dropping the TCP connection) and connects again: client churn.
// --read-delay MS: each client waits this long before each read (a slow client).
// --threads N: the clients' I/O threads (1 by default).
// --warmup S:  the latency is of the frames that arrive after the first S seconds (0 by
//              default): while 500 clients connect, the daemon answers their handshakes
//              and each is first sent the latest tick and decision, however old.
//
// A client costs about what the daemon does per frame, and shares its cores: it reads its
// socket itself (the opening handshake, then the server's frames, which are never masked),
// one read per arrival, where a websocket::stream read twice per frame (the second finding
// nothing). The threads share one io_context, so that a thread the machine preempts holds
// back none of its clients. A frame's arrival is when the read that completed it returned.
#include <algorithm>
#include <charconv>
#include <limits>
#include <optional>
#include <sys/resource.h>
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
  double warmup = 0;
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

// A message from the server, read from the bytes at the front of a buffer: its opcode, its
// payload and the bytes it took; none while it is incomplete. Server frames are never masked.
struct Message {
  int opcode = 0;
  bool fin = false;
  std::string_view payload;
  std::size_t size = 0;
};

std::optional<Message> parse(std::string_view b) {
  if (b.size() < 2) return std::nullopt;
  Message m;
  m.fin = (static_cast<unsigned char>(b[0]) & 0x80U) != 0;
  m.opcode = static_cast<unsigned char>(b[0]) & 0x0F;
  std::uint64_t len = static_cast<unsigned char>(b[1]) & 0x7FU;
  std::size_t at = 2;
  const std::size_t extra = len == 126 ? 2 : len == 127 ? 8 : 0;
  if (extra > 0) {
    if (b.size() < at + extra) return std::nullopt;
    len = 0;
    for (std::size_t i = 0; i < extra; ++i) len = len << 8U | static_cast<unsigned char>(b[at++]);
  }
  if (b.size() - at < len) return std::nullopt;
  m.payload = b.substr(at, len);
  m.size = at + len;
  return m;
}

// A client frame (masked, with a zero key: the payload as is).
std::string client_frame(int opcode, std::string_view payload) {
  std::string f;
  f += static_cast<char>(0x80 | opcode);
  f += static_cast<char>(0x80 | static_cast<int>(std::min<std::size_t>(payload.size(), 125)));
  f.append(4, '\0');
  f.append(payload.substr(0, 125));
  return f;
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
    socket_ = std::make_shared<tcp::socket>(strand_);
    head_.clear();
    in_ = std::make_shared<std::vector<char>>();  // each connection its own: an old read may still land
    have_ = 0;
    message_.clear();
    open_ = false;
    ++generation_;
    connect_timer_.expires_after(std::chrono::seconds(10));
    connect_timer_.async_wait([s = socket_](beast::error_code e) {
      if (!e) s->close(e);  // no answer in 10 s
    });
    socket_->async_connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), o_.port),
                           [self = shared_from_this(), g = generation_](beast::error_code ec) { self->on_connect(ec, g); });
  }

 private:
  void on_connect(beast::error_code ec, unsigned g) {
    if (g != generation_) return;
    if (ec) return fail();
    beast::error_code ignored;
    socket_->set_option(tcp::no_delay(true), ignored);
    const std::string target = "/v1/agents/" + o_.agent + "/stream" + (o_.query.empty() ? "" : "?" + o_.query);
    request_ = "GET " + target +
               " HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    net::async_write(*socket_, net::buffer(request_), [self = shared_from_this(), g](beast::error_code e, std::size_t) {
      if (g != self->generation_) return;
      if (e) return self->fail();
      self->read_handshake();
    });
  }

  void read_handshake() {
    net::async_read_until(*socket_, net::dynamic_buffer(head_), "\r\n\r\n",
                          [self = shared_from_this(), g = generation_](beast::error_code e, std::size_t n) {
                            if (g != self->generation_) return;
                            if (e || self->head_.compare(0, 12, "HTTP/1.1 101") != 0) return self->fail();
                            self->append(std::string_view(self->head_).substr(n));  // what follows the answer: frames
                            self->on_handshake();
                          });
  }

  void on_handshake() {
    connect_timer_.cancel();
    socket_->non_blocking(true);
    open_ = true;
    ++t_.connections;
    if (o_.churn_ms > 0) {
      std::uniform_int_distribution<int> life(0, o_.churn_ms);
      timer_.expires_after(std::chrono::milliseconds(life(rng_)));
      timer_.async_wait([self = shared_from_this(), g = generation_](beast::error_code e) {
        if (!e && g == self->generation_) self->churn();
      });
    }
    if (o_.read_delay_ms > 0) return delayed_read();
    handle_messages(wall_seconds());  // frames that came with the answer
    if (open_) wait_readable();
  }

  // Every frame as it comes. A read that leaves the socket empty (fewer bytes than it asked
  // for) has asio wait for the socket's next bytes before the next read, rather than trying it
  // at once, so that each arrival costs one read.
  void wait_readable() {
    socket_->async_read_some(space(), [self = shared_from_this(), g = generation_, b = in_](beast::error_code ec, std::size_t n) {
      if (g != self->generation_) return;
      self->have_ += n;
      if (ec) return self->lost(ec);
      self->handle_messages(wall_seconds());
      if (self->open_) self->wait_readable();
    });
  }

  // The free end of the buffer (grown when full).
  net::mutable_buffer space() {
    auto& in = *in_;
    if (in.size() - have_ < 16384) in.resize(std::max<std::size_t>(65536, 2 * in.size()));
    return net::buffer(in.data() + have_, in.size() - have_);
  }

  void append(std::string_view bytes) {
    while (in_->size() - have_ < bytes.size()) space();
    std::copy(bytes.begin(), bytes.end(), in_->begin() + static_cast<std::ptrdiff_t>(have_));
    have_ += bytes.size();
  }

  // --read-delay: a slow client, which waits before each message it reads.
  void delayed_read() {
    timer_.expires_after(std::chrono::milliseconds(o_.read_delay_ms));
    timer_.async_wait([self = shared_from_this(), g = generation_](beast::error_code e) {
      if (!e && g == self->generation_) self->read_one();
    });
  }

  void read_one() {
    if (handle_messages(wall_seconds(), 1) > 0) {
      if (open_) delayed_read();
      return;
    }
    socket_->async_read_some(space(), [self = shared_from_this(), g = generation_, b = in_](beast::error_code ec, std::size_t n) {
                               if (g != self->generation_) return;
                               self->have_ += n;
                               if (ec) return self->lost(ec);
                               self->read_one();
                             });
  }

  // Handles the whole messages at the front of the buffer (at most `most`); how many.
  int handle_messages(double arrived, int most = std::numeric_limits<int>::max()) {
    int handled = 0;
    std::size_t used = 0;
    while (open_ && handled < most) {
      auto m = parse(std::string_view(in_->data() + used, have_ - used));
      if (!m) break;
      used += m->size;
      if (m->opcode == 8) {
        closed_by_server(m->payload);
        break;
      }
      if (m->opcode == 9) {
        send(client_frame(10, m->payload));  // pong
        continue;
      }
      if (m->opcode == 10) continue;
      if (!m->fin || (m->opcode == 0 && !message_.empty())) {  // a fragment
        message_.append(m->payload);
        if (!m->fin) continue;
        message(message_, arrived);
        message_.clear();
      } else {
        message(m->payload, arrived);
      }
      ++handled;
    }
    if (open_ && used > 0) {
      auto& in = *in_;
      std::copy(in.begin() + static_cast<std::ptrdiff_t>(used), in.begin() + static_cast<std::ptrdiff_t>(have_), in.begin());
      have_ -= used;
    }
    return handled;
  }

  void message(std::string_view text, double arrived) {
    ++t_.frames;
    const auto type = field(text, "\"type\":\"");
    ++t_.by_type[std::string(type.empty() ? "?" : type)];
    const auto wall = field(text, "\"wall_time\":");
    double at = 0;
    if (!wall.empty() && seconds() >= o_.warmup && std::from_chars(wall.data(), wall.data() + wall.size(), at).ec == std::errc{})
      t_.latencies.push_back(arrived - at);
  }

  void closed_by_server(std::string_view payload) {
    const int code = payload.size() >= 2 ? static_cast<unsigned char>(payload[0]) << 8 | static_cast<unsigned char>(payload[1]) : 1005;
    t_.closed.push_back({index_, seconds(), code, std::string(payload.size() > 2 ? payload.substr(2) : "")});
    send(client_frame(8, payload.substr(0, 2)));  // the closing handshake's answer
    end_connection();
    if (o_.reconnect || o_.churn_ms > 0) start();
  }

  void lost(beast::error_code ec) {
    if (!open_) return;
    t_.closed.push_back({index_, seconds(), 0, ec == net::error::eof ? std::string("stream truncated") : ec.message()});
    end_connection();
    if (o_.reconnect || o_.churn_ms > 0) start();
  }

  void send(const std::string& frame) {
    beast::error_code ignored;
    socket_->write_some(net::buffer(frame), ignored);  // a few bytes: the socket takes them
  }

  void end_connection() {
    open_ = false;
    ++generation_;
    timer_.cancel();
    beast::error_code ignored;
    socket_->close(ignored);
  }

  // Ends this connection as a tab closing would (a close frame, or the TCP connection just
  // dropped) and opens the next.
  void churn() {
    ++t_.churned;
    if (t_.churned % 2 == 0) {
      send(client_frame(8, std::string_view("\x03\xe8", 2)));  // 1000; the server's answer is not waited for
      keep_.push_back(socket_);  // closing on their own
      if (keep_.size() > 4) keep_.erase(keep_.begin());
      open_ = false;
      ++generation_;
      timer_.cancel();
    } else {
      end_connection();
    }
    start();
  }

  void fail() {
    ++t_.failures;
    open_ = false;
    ++generation_;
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
  std::shared_ptr<tcp::socket> socket_;
  std::vector<std::shared_ptr<tcp::socket>> keep_;
  std::string request_, head_, message_;
  std::shared_ptr<std::vector<char>> in_;  // what was read and not handled: the first have_ bytes
  std::size_t have_ = 0;
  net::strand<net::io_context::executor_type> strand_{net::make_strand(ioc_)};
  net::steady_timer timer_{strand_}, connect_timer_{strand_};
  std::minstd_rand rng_;
  unsigned generation_ = 0;
  bool open_ = false;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr,
               "sanrl_ws_load: %s\nusage: sanrl_ws_load --port P [--agent A] [--clients N] [--seconds T] "
               "[--query Q] [--reconnect] [--churn MS] [--read-delay MS] [--threads N] [--warmup S]\n",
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
      else if (a == "--warmup") o.warmup = std::stod(value());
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
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double cpu = static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
                     1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
  std::printf("{\"clients\":%d,\"seconds\":%.2f,\"cpu_s\":%.3f,\"connections\":%zu,\"connect_failures\":%zu,\"churned\":%zu,"
              "\"frames\":%zu,\"frames_per_s\":%.0f,\"by_type\":{%s},"
              "\"latency_ms\":{\"p50\":%.3f,\"p99\":%.3f,\"max\":%.3f},\"closed_count\":%zu,\"closed\":[%s]}\n",
              o.clients, ran, cpu, t.connections, t.failures, t.churned, t.frames, static_cast<double>(t.frames) / ran,
              types.c_str(), 1000 * pct(0.5), 1000 * pct(0.99), t.latencies.empty() ? 0.0 : 1000 * t.latencies.back(),
              t.closed.size(), closed.c_str());
  return 0;
}
