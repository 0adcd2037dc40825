#include "tests/support/daemon.hpp"

#include <optional>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast.hpp>

extern char** environ;

namespace sanrl::test {
namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

// Starts argv with stdout and stderr into log; returns the pid.
int spawn_logged(std::vector<std::string> argv, const std::string& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  int pid = -1;
  const int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + argv[0]);
  return pid;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// Waits until the log shows marker followed by a port number.
template <class Running>
unsigned short wait_for_port(const std::string& log, const std::string& marker, Running running, const char* what) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    const auto text = read_text(log);
    if (auto at = text.find(marker); at != std::string::npos)
      return static_cast<unsigned short>(std::stoi(text.substr(at + marker.size())));
    if (!running()) throw std::runtime_error(std::string(what) + " exited at start: " + text);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  throw std::runtime_error(std::string(what) + " did not start listening: " + read_text(log));
}

// A sanitizer's report in a child's log fails the test that ran it: a daemon or simbot built
// with ASan, UBSan or TSan reports on its stderr, which no assertion of the test reads.
void expect_no_sanitizer_report(const std::string& log, const char* what) {
  const auto text = read_text(log);
  for (const char* marker : {"WARNING: ThreadSanitizer:", "ERROR: AddressSanitizer:", "ERROR: LeakSanitizer:",
                             "runtime error: "}) {
    if (const auto at = text.find(marker); at != std::string::npos) {
      ADD_FAILURE() << what << " reported a sanitizer finding in " << log << ":\n"
                    << text.substr(at > 200 ? at - 200 : 0, 6000);
      return;
    }
  }
}

int poll_exit(int pid, int& exit_code) {
  if (exit_code >= 0) return exit_code;
  int status = 0;
  if (::waitpid(pid, &status, WNOHANG) == pid) exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return exit_code;
}

}  // namespace

Daemon::Daemon(const std::string& db, std::vector<std::string> extra) {
  // Beside a SQLite file; a PostgreSQL database's daemon logs into the temp directory.
  const std::string log_base = db.starts_with("postgres") ? (std::filesystem::temp_directory_path() / "sanrld-pg").string() : db;
  log_ = log_base + ".log." + std::to_string(::getpid()) + "." + std::to_string(reinterpret_cast<std::uintptr_t>(this));
  std::vector<std::string> argv = {SANRLD, "--listen", "127.0.0.1:0", "--db", db, "--log-level", "debug"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  pid_ = spawn_logged(argv, log_);
  port_ = wait_for_port(log_, "listening on 127.0.0.1:", [this] { return running(); }, "sanrld");
}

Daemon::~Daemon() {
  if (running()) {
    ::kill(pid_, SIGKILL);
    wait(std::chrono::seconds(5));
  }
  expect_no_sanitizer_report(log_, "sanrld");
  // A SQLite daemon's log goes with its temporary directory; a PostgreSQL one's is removed here.
  if (log_.starts_with((std::filesystem::temp_directory_path() / "sanrld-pg.log.").string())) {
    std::error_code ignored;
    std::filesystem::remove(log_, ignored);
  }
}

std::string Daemon::log() const { return read_text(log_); }

bool Daemon::running() const { return poll_exit(pid_, exit_code_) < 0; }

void Daemon::signal(int sig) const { ::kill(pid_, sig); }

int Daemon::wait(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (running() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return running() ? -1 : exit_code_;
}

#ifdef SANRL_SIMBOT
Simbot::Simbot(const std::string& log, std::vector<std::string> extra, unsigned short port) : log_(log) {
  std::vector<std::string> argv = {SANRL_SIMBOT, "--port", std::to_string(port), "--verbose"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  pid_ = spawn_logged(argv, log_);
  port_ = wait_for_port(log_, "robot on ws://127.0.0.1:", [this] { return running(); }, "sanrl-simbot");
}

Simbot::~Simbot() {
  kill();
  expect_no_sanitizer_report(log_, "sanrl-simbot");
}

void Simbot::kill() {
  if (!running()) return;
  ::kill(pid_, SIGKILL);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (running() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

bool Simbot::running() const { return poll_exit(pid_, exit_code_) < 0; }

std::string Simbot::log() const { return read_text(log_); }
#endif

HttpResult Daemon::request(const std::string& method, const std::string& target, const std::string& body,
                           std::map<std::string, std::string> headers) const {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port_));
  stream.expires_after(std::chrono::seconds(30));
  http::request<http::string_body> req{http::string_to_verb(method), target, 11};
  req.set(http::field::host, "127.0.0.1");
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  req.prepare_payload();
  beast::error_code write_error;
  http::write(stream, req, write_error);  // a server may answer (413, 431) before the body is sent
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(64 * 1024 * 1024);
  if (method == "HEAD") parser.skip(true);  // the answer's Content-Length is the GET's, with no body
  beast::error_code read_error;
  http::read(stream, buffer, parser, read_error);
  if (read_error) throw beast::system_error(write_error ? write_error : read_error);
  auto res = parser.release();
  HttpResult out;
  out.status = static_cast<int>(res.result_int());
  for (const auto& f : res) out.headers[std::string(f.name_string())] = std::string(f.value());
  out.body = res.body();
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return out;
}

std::string agent_path(std::int64_t id) { return "/v1/agents/" + std::to_string(id); }

std::map<std::string, double> q_values(const Daemon& d, std::int64_t id) {
  std::map<std::string, double> out;
  const auto table = d.get(agent_path(id) + "/qtable").json();
  for (const auto& e : table["entries"])
    out[e["state"].dump() + " " + e["module"].get<std::string>() + " " + e.value("goal", "")] = e["value"].get<double>();
  return out;
}

std::int64_t stored_episodes(const Daemon& d, std::int64_t id) {
  const auto page = d.get(agent_path(id) + "/episodes?limit=1");
  return page.status == 200 ? page.json()["total"].get<std::int64_t>() : -1;
}

nlohmann::json Daemon::wait_run(std::int64_t agent, std::int64_t run, std::chrono::milliseconds timeout) const {
  const auto target = "/v1/agents/" + std::to_string(agent) + "/runs/" + std::to_string(run);
  nlohmann::json r;
  eventually(
      [&] {
        r = get(target).json();
        return r["status"] != "queued" && r["status"] != "running";
      },
      timeout);
  return r;
}

struct HttpClient::Impl {
  unsigned short port = 0;
  net::io_context ioc;
  std::optional<beast::tcp_stream> stream;
  beast::flat_buffer buffer;
};

HttpClient::HttpClient(unsigned short port) : impl_(std::make_unique<Impl>()) { impl_->port = port; }

HttpClient::~HttpClient() = default;

HttpResult HttpClient::request(const std::string& method, const std::string& target, const std::string& body,
                               const std::map<std::string, std::string>& headers) {
  auto& impl = *impl_;
  for (int attempt = 0;; ++attempt) {
    try {
      if (!impl.stream) {
        impl.stream.emplace(impl.ioc);
        impl.stream->connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), impl.port));
        impl.buffer.clear();
      }
      impl.stream->expires_after(std::chrono::seconds(30));
      http::request<http::string_body> req{http::string_to_verb(method), target, 11};
      req.set(http::field::host, "127.0.0.1");
      req.keep_alive(true);
      for (const auto& [k, v] : headers) req.set(k, v);
      req.body() = body;
      req.prepare_payload();
      http::write(*impl.stream, req);
      http::response<http::string_body> res;
      http::read(*impl.stream, impl.buffer, res);
      HttpResult out;
      out.status = static_cast<int>(res.result_int());
      for (const auto& f : res) out.headers[std::string(f.name_string())] = std::string(f.value());
      out.body = res.body();
      if (!res.keep_alive()) impl.stream.reset();
      return out;
    } catch (const beast::system_error&) {
      impl.stream.reset();  // the daemon closed an idle connection: once more on a new one
      if (attempt > 0) throw;
    }
  }
}

struct StreamClient::Impl {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buffer;
  bool reading = false;                 // a read is pending
  std::optional<nlohmann::json> frame;  // what the last completed read got
};

StreamClient::StreamClient(unsigned short port, const std::string& target, int receive_buffer)
    : impl_(std::make_unique<Impl>()) {
  auto& tcp_layer = beast::get_lowest_layer(impl_->ws);
  if (receive_buffer > 0) {
    tcp_layer.socket().open(tcp::v4());
    tcp_layer.socket().set_option(net::socket_base::receive_buffer_size(receive_buffer));
  }
  tcp_layer.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  impl_->ws.handshake("127.0.0.1:" + std::to_string(port), target);  // throws on a refused upgrade
}

StreamClient::~StreamClient() {
  beast::error_code ec;
  beast::get_lowest_layer(impl_->ws).socket().close(ec);
}

std::optional<nlohmann::json> StreamClient::next(std::chrono::milliseconds timeout) {
  if (closed_) return std::nullopt;
  auto& impl = *impl_;
  // A read that times out stays pending for the next call: cancelling it would leave the
  // WebSocket stream failed, and a slow moment (a loaded machine) would end the stream.
  if (!impl.reading) {
    impl.reading = true;
    impl.buffer.consume(impl.buffer.size());
    impl.ws.async_read(impl.buffer, [this](beast::error_code ec, std::size_t) {
      impl_->reading = false;
      if (ec) {
        closed_ = true;
        if (ec == websocket::error::closed) {
          close_code_ = static_cast<int>(impl_->ws.reason().code);
          close_reason_ = std::string(impl_->ws.reason().reason.c_str());
        }
        return;
      }
      auto text = beast::buffers_to_string(impl_->buffer.data());
      impl_->frame = nlohmann::json::parse(text);
      if (text.size() > 300) text = text.substr(0, 300) + "...";
      recent_.push_back(std::move(text));
      if (recent_.size() > 8) recent_.erase(recent_.begin());
    });
  }
  impl.ioc.restart();
  impl.ioc.run_for(timeout);
  if (impl.reading) return std::nullopt;
  return std::exchange(impl.frame, std::nullopt);
}

testing::AssertionResult StreamClient::until(const std::function<bool(const nlohmann::json&)>& pred,
                                             std::chrono::milliseconds timeout) {
  const auto start = std::chrono::steady_clock::now(), end = start + timeout;
  int read = 0;
  while (!closed_ && std::chrono::steady_clock::now() < end) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
    auto f = next(std::max(left, std::chrono::milliseconds(1)));
    if (!f) continue;
    ++read;
    if (pred(*f)) return testing::AssertionSuccess();
  }
  const auto waited = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start);
  return testing::AssertionFailure() << "no frame matched " << (closed_ ? "before the stream closed" : "within the timeout")
                                     << " (" << read << " frames read in " << waited.count()
                                     << " ms); the last ones:\n" << recent();
}

void StreamClient::send(const std::string& text) {
  beast::error_code ec;
  impl_->ws.write(net::buffer(text), ec);
}

std::string StreamClient::recent() const {
  std::string out = closed_ ? "(closed: " + std::to_string(close_code_) + " " + close_reason_ + ")\n" : "";
  for (const auto& f : recent_) out += f + "\n";
  return out.empty() ? "(no frames)" : out;
}

}  // namespace sanrl::test
