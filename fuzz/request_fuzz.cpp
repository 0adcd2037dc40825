// The request path without a socket: api::handle_request over an AgentHost on a fresh
// in-memory SQLite store per input, as tests/api/router_test.cpp builds it. The input is up
// to four requests separated by a line "===", each written as HTTP is:
//
//   METHOD TARGET
//   Header: value        (Content-Type, Authorization, If-None-Match; others are ignored)
//
//   body
//
// An input whose first line is "token" runs with a bearer token ("s3cret-token") configured.
// Runs a request starts are run at once, on this thread. Every response has a valid status;
// an error is JSON {"error": {"code", "message", ...}}; no request is a 500, which would be
// a bug of the daemon's, not of the request.
//
// Runs are capped, so that an input takes milliseconds (a run of the size a user may ask for,
// 100,000 episodes of up to 10,000,000 ticks, would be a "hang"; the daemon tests run long
// ones): an input is rejected (not run, not kept) when it starts a run of more than 4
// episodes, or at a pace other than "max" (which sleeps in real time), or when it starts any
// run and one of its bodies has, anywhere, a "tick" under 0.05 s or a "time_limit" or
// "horizon" over 120 s (the built-in worlds' bounds: an episode stays within 2,400 ticks).
#include <algorithm>
#include <deque>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/agent_host.hpp"
#include "api/metrics.hpp"
#include "api/router.hpp"
#include "api/stream.hpp"
#include "fuzz/fuzz.hpp"
#include "storage/store.hpp"

namespace {

using nlohmann::json;
using namespace sanrl;

// Keeps posted jobs until drain() runs them on this thread (jobs may post more).
class QueuedExecutor final : public api::Executor {
 public:
  void post(std::function<void()> job) override { jobs_.push_back(std::move(job)); }
  void drain() {
    for (int ran = 0; !jobs_.empty() && ran < 1000; ++ran) {
      auto job = std::move(jobs_.front());
      jobs_.pop_front();
      job();
    }
  }

 private:
  std::deque<std::function<void()>> jobs_;
};

// No client: no frame is built beyond what the host always publishes.
class NullSink final : public api::FrameSink {
 public:
  [[nodiscard]] bool has_subscribers(std::int64_t /*agent*/) const override { return false; }
  [[nodiscard]] double wanted_rate(std::int64_t /*agent*/, api::FrameKind /*kind*/) const override { return 0; }
  void publish(std::int64_t /*agent*/, api::Frame /*frame*/) override {}
};

std::string_view next_line(std::string_view& text) {
  const auto end = text.find('\n');
  const auto line = text.substr(0, end);
  text = end == text.npos ? std::string_view{} : text.substr(end + 1);
  return line;
}

// "METHOD TARGET\nName: value\n...\n\nbody" into a Request.
api::Request split_request(std::string_view text) {
  api::Request r;
  const auto first = next_line(text);
  const auto space = first.find(' ');
  r.method = first.substr(0, space);
  if (space != first.npos) r.target = first.substr(space + 1);
  while (!text.empty()) {
    const auto line = next_line(text);
    if (line.empty()) break;
    const auto colon = line.find(": ");
    if (colon == line.npos) continue;
    const auto name = line.substr(0, colon);
    const std::string value(line.substr(colon + 2));
    if (name == "Content-Type") r.content_type = value;
    else if (name == "Authorization") r.authorization = value;
    else if (name == "If-None-Match") r.if_none_match = value;
  }
  r.body = text;
  return r;
}

bool starts_run(const api::Request& r) { return r.method == "POST" && r.target.find("runs") != std::string::npos; }

// A run the harness will not wait for (see the top of the file).
bool long_run(const api::Request& r) {
  if (!starts_run(r)) return false;
  const auto body = json::parse(r.body, nullptr, false);
  if (!body.is_object()) return false;
  if (auto e = body.find("episodes"); e != body.end() && e->is_number() && e->get<double>() > 4) return true;
  if (auto p = body.find("pace"); p != body.end() && *p != "max") return true;
  return false;
}

// A world whose episodes may be long, anywhere in a document (see the top of the file).
bool long_episodes(const json& j) {
  if (j.is_object()) {
    auto number = [&](const char* key, auto out_of_bounds) {
      auto it = j.find(key);
      return it != j.end() && it->is_number() && out_of_bounds(it->template get<double>());
    };
    if (number("tick", [](double t) { return t < 0.05; }) || number("time_limit", [](double t) { return t > 120; }) ||
        number("horizon", [](double t) { return t > 120; }))
      return true;
  }
  if (j.is_structured())
    for (const auto& item : j)
      if (long_episodes(item)) return true;
  return false;
}

void check_response(const api::Response& r) {
  fuzz::check(r.status >= 200 && r.status <= 599, "a valid status");
  fuzz::check(r.status != 500, "no request is a 500");
  if (r.status < 400) {
    if (r.content_type == "application/json" && !r.body.empty())
      fuzz::check(json::accept(r.body), "a JSON response is JSON");
    return;
  }
  fuzz::check(r.content_type == "application/json", "an error is JSON");
  const auto body = json::parse(r.body, nullptr, false);
  fuzz::check(body.is_object() && body.contains("error") && body["error"].is_object(), "an error has an error object");
  const auto& e = body["error"];
  fuzz::check(e.contains("code") && e["code"].is_string() && e.contains("message") && e["message"].is_string(),
              "an error has a code and a message");
}

}  // namespace

// Each input opens a store and seeds it: with ASan's defaults, filling each allocation and
// recycling a 256 MiB quarantine took half of the time of an input (and hung a loaded
// machine's input past -timeout=1). A 16 MiB quarantine still catches a use after free
// within an input.
extern "C" const char* __asan_default_options() { return "max_malloc_fill_size=0:quarantine_size_mb=16"; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto text = fuzz::as_text(data, size);
  api::RouterOptions options;
  options.version = "0.0.0-fuzz";
  if (text.starts_with("token\n")) {
    options.token = "s3cret-token";
    text.remove_prefix(6);
  }
  std::vector<api::Request> requests;
  while (requests.size() < 4) {
    const auto end = text.find("\n===\n");
    requests.push_back(split_request(text.substr(0, end)));
    if (long_run(requests.back())) return -1;
    if (end == text.npos) break;
    text.remove_prefix(end + 5);
  }
  if (std::any_of(requests.begin(), requests.end(), starts_run) &&
      std::any_of(requests.begin(), requests.end(),
                  [](const api::Request& r) { return long_episodes(json::parse(r.body, nullptr, false)); }))
    return -1;

  auto store = storage::open_store(":memory:");
  QueuedExecutor executor;
  NullSink sink;
  api::Metrics metrics;
  {
    api::AgentHost host(*store, executor, sink, metrics);
    host.start();
    for (const auto& r : requests) {
      check_response(api::handle_request(r, host, metrics, options));
      executor.drain();
    }
  }
  return 0;
}
