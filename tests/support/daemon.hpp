#pragma once
// A real sanrld for API tests: started on a free port with a temporary database, talked
// to over HTTP and WebSocket with Beast's clients.
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <thread>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace sanrl::test {

struct HttpResult {
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
  [[nodiscard]] nlohmann::json json() const { return nlohmann::json::parse(body); }
};

class Daemon {
 public:
  // Starts sanrld --listen 127.0.0.1:0 --db <db> plus extra flags; waits until it listens.
  Daemon(const std::string& db, std::vector<std::string> extra = {});
  ~Daemon();  // SIGKILL if still running
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  [[nodiscard]] unsigned short port() const { return port_; }
  [[nodiscard]] const std::string& log_path() const { return log_; }
  [[nodiscard]] std::string log() const;

  HttpResult request(const std::string& method, const std::string& target, const std::string& body = "",
                     std::map<std::string, std::string> headers = {}) const;
  HttpResult get(const std::string& target) const { return request("GET", target); }
  HttpResult post(const std::string& target, const nlohmann::json& body) const {
    return request("POST", target, body.dump(), {{"Content-Type", "application/json"}});
  }
  HttpResult put(const std::string& target, const nlohmann::json& body) const {
    return request("PUT", target, body.dump(), {{"Content-Type", "application/json"}});
  }

  // Polls the run until it is neither queued nor running (or the timeout); returns it.
  [[nodiscard]] nlohmann::json wait_run(std::int64_t agent, std::int64_t run,
                                        std::chrono::milliseconds timeout = std::chrono::seconds(120)) const;

  // Sends a signal to the daemon, and does not wait.
  void signal(int sig) const;
  // Waits up to the timeout for the daemon to exit; returns its exit code (128 + the signal
  // that killed it), or -1 if it is still running.
  int wait(std::chrono::milliseconds timeout);
  [[nodiscard]] bool running() const;

 private:
  int pid_ = -1;
  unsigned short port_ = 0;
  std::string log_;
  mutable int exit_code_ = -1;
};

// /v1/agents/{id}
std::string agent_path(std::int64_t id);
// An agent's Q-table as a daemon serves it: "state module goal" -> value.
std::map<std::string, double> q_values(const Daemon& d, std::int64_t id);
// The episodes the daemon serves as stored for the agent; -1 while it answers anything but
// 200 (a replica that has not yet heard of the agent, a NOTIFY away), so that an
// `eventually` keeps asking.
std::int64_t stored_episodes(const Daemon& d, std::int64_t id);

// One keep-alive HTTP connection to a daemon, reopened when the daemon closes it: a client
// that sends many requests, as a dashboard or a script does.
class HttpClient {
 public:
  explicit HttpClient(unsigned short port);
  ~HttpClient();
  HttpClient(const HttpClient&) = delete;
  HttpClient& operator=(const HttpClient&) = delete;
  HttpResult request(const std::string& method, const std::string& target, const std::string& body = "",
                     const std::map<std::string, std::string>& headers = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// sanrl-simbot on 127.0.0.1 (port 0: a free one), for bridge tests.
class Simbot {
 public:
  Simbot(const std::string& log, std::vector<std::string> extra = {}, unsigned short port = 0);
  ~Simbot();  // SIGKILL
  Simbot(const Simbot&) = delete;
  Simbot& operator=(const Simbot&) = delete;
  [[nodiscard]] unsigned short port() const { return port_; }
  [[nodiscard]] std::string url() const { return "ws://127.0.0.1:" + std::to_string(port_); }
  void kill();  // SIGKILL, as a crashed robot
  [[nodiscard]] bool running() const;
  [[nodiscard]] std::string log() const;

 private:
  int pid_ = -1;
  unsigned short port_ = 0;
  std::string log_;
  mutable int exit_code_ = -1;
};

// A WebSocket client of /v1/agents/{id}/stream.
class StreamClient {
 public:
  // receive_buffer: the socket's SO_RCVBUF in bytes (0: the system's), to play a slow client.
  StreamClient(unsigned short port, const std::string& target, int receive_buffer = 0);
  ~StreamClient();
  // The next frame, or nullopt at a timeout or when the server closed the stream.
  std::optional<nlohmann::json> next(std::chrono::milliseconds timeout);
  // Reads frames until one satisfies pred (which keeps what it needs of the frames it is
  // shown), for at most the timeout in all. On failure (the timeout, or the server closed the
  // stream) the result says which and carries the last frames read, so that
  // ASSERT_TRUE(stream.until(...)) explains itself.
  testing::AssertionResult until(const std::function<bool(const nlohmann::json&)>& pred,
                                 std::chrono::milliseconds timeout);
  // Sends a text message to the server (which has nothing to hear from a client).
  void send(const std::string& text);
  // The last frames read (up to 8), for a failure message.
  [[nodiscard]] std::string recent() const;
  [[nodiscard]] bool closed() const { return closed_; }
  // When the server closed the stream with a close frame: its code and reason.
  [[nodiscard]] int close_code() const { return close_code_; }
  [[nodiscard]] const std::string& close_reason() const { return close_reason_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool closed_ = false;
  int close_code_ = 0;
  std::string close_reason_;
  std::vector<std::string> recent_;
};

// Polls until pred() or the timeout; returns pred()'s last value.
template <class Pred>
bool eventually(Pred pred, std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

}  // namespace sanrl::test
