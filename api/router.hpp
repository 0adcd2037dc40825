#pragma once
// Request routing as a pure function (the Beast `handle_request` shape): a request in, a
// response out, testable with no socket. Only the router's source knows the host's insides:
// the server includes this header without Eigen or storage.
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include <variant>

#include "api/errors.hpp"
#include "api/metrics.hpp"
#include "api/stream.hpp"

namespace sanrl::api {

class AgentHost;

struct Request {
  std::string method;  // "GET", "PUT", ...
  std::string target;  // "/v1/agents/3?x=1"
  std::string content_type;
  std::string authorization;
  std::string if_none_match;
  std::string body;
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::map<std::string, std::string> headers;
};

// A file of the browser dashboard (`index.html`, `app.js`, `app.css`), served at `/`.
struct WebFile {
  std::string content_type;
  std::string body;
};
using WebFiles = std::function<std::optional<WebFile>(std::string_view name)>;

struct RouterOptions {
  std::optional<std::string> token;  // with a token, every request that changes state needs it
  std::string version;
  WebFiles web;  // the dashboard's files; none when empty
};

inline constexpr std::size_t k_max_body = 1 << 20;  // 1 MiB

Response handle_request(const Request& request, AgentHost& host, Metrics& metrics, const RouterOptions& options);

// Whether a request's work grows with its agent's network rather than with the request: GET
// /v1/agents/{id}/policy makes a decision in every state, up to 1,000 spreading cycles each. The
// server runs these off its network threads, so that a large network cannot hold up health
// probes, streams and every other request.
[[nodiscard]] bool is_computed(const Request& request);

// The agent a WebSocket upgrade to /v1/agents/{id}/stream is for, and what the client asked
// for in its query (types, tick_hz, decision_hz, episode_hz); an error response naming the
// parameter when the target is not such a stream.
struct StreamTarget {
  std::int64_t agent = 0;
  Subscription subscription;
};
std::variant<StreamTarget, Response> stream_target(const std::string& target, AgentHost& host);

Response error_response(const ApiError& e);

// Constant-time comparison of a presented bearer token with the configured one.
bool token_matches(const std::string& authorization, const std::string& token);

}  // namespace sanrl::api
