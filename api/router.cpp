#include "api/router.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <chrono>
#include <vector>

#include <boost/url/parse.hpp>
#include <boost/url/url_view.hpp>

#include "agent/json_document.hpp"
#include "api/agent_host.hpp"

namespace sanrl::api {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

Response json_response(int status, const json& body) {
  Response r;
  r.status = status;
  // A message may quote the request (a path segment, a parser's "last read"), which need not
  // be UTF-8: such bytes are replaced, not thrown as a 500.
  r.body = body.is_null() && status == 204 ? "" : body.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

// A JSON body already serialised (an agent, a page of agents).
Response text_response(std::string body) {
  Response r;
  r.body = std::move(body);
  return r;
}

ApiError error(int status, std::string code, std::string message) { return {status, std::move(code), std::move(message), ""}; }

template <class T>
Response reply(Expected<T> result, int status = 200) {
  if (!result.ok()) return error_response(result.error());
  return json_response(status, result.value());
}

// A dashboard file, revalidated on every load (ETag) so that a new daemon's page is never
// mixed with an old cached bundle; the page may load nothing but the daemon's own files.
Response web_response(WebFile file, const std::string& if_none_match) {
  std::uint64_t hash = 1469598103934665603ULL;  // FNV-1a
  for (char c : file.body) hash = (hash ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
  char etag[20];
  std::snprintf(etag, sizeof etag, "\"%016llx\"", static_cast<unsigned long long>(hash));
  Response r;
  r.headers["ETag"] = etag;
  r.headers["Cache-Control"] = "no-cache";
  r.headers["X-Content-Type-Options"] = "nosniff";
  r.headers["Content-Security-Policy"] =
      "default-src 'self'; connect-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; "
      "frame-ancestors 'none'; base-uri 'none'; form-action 'none'";
  r.headers["Referrer-Policy"] = "no-referrer";
  if (!if_none_match.empty() && (if_none_match == etag || if_none_match == "*")) {
    r.status = 304;
    r.content_type.clear();
    return r;
  }
  r.content_type = std::move(file.content_type);
  r.body = std::move(file.body);
  return r;
}

std::optional<std::int64_t> parse_id(const std::string& text) {
  std::int64_t v = 0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || v < 1) return std::nullopt;
  return v;
}

bool is_json_content(const std::string& content_type) {
  const auto semicolon = content_type.find(';');
  std::string mime = content_type.substr(0, semicolon);
  while (!mime.empty() && mime.back() == ' ') mime.pop_back();
  for (auto& c : mime) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return mime == "application/json";
}

// Parses a request body as the document loaders do (agent/json_document): NaN, numbers JSON
// cannot hold, a key given twice and nesting past 256 levels are refused, with where.
Expected<json> parse_body(const Request& req) {
  if (!is_json_content(req.content_type))
    return error(415, "unsupported_media_type", "send the body as application/json");
  auto body = agent::parse_json_document(req.body);
  if (!body) return ApiError{400, "invalid_json", "the body: " + body.error().message, body.error().path};
  return std::move(body).value();
}

struct Route {
  std::string name;  // for metrics: "/v1/agents/{id}"
  std::vector<std::string> params;
};

// Matches "/v1/agents/3/runs/7" against patterns with {x} segments, walking the pattern in
// place (it runs for every route tried, on every request).
std::optional<Route> match(const std::vector<std::string>& segments, const char* pattern) {
  const std::string_view p = pattern;
  std::size_t start = 1, i = 0;
  for (; start <= p.size(); ++i) {
    const auto end = std::min(p.find('/', start), p.size());
    const auto part = p.substr(start, end - start);
    if (i >= segments.size()) return std::nullopt;
    if (part.front() != '{' && part != segments[i]) return std::nullopt;
    start = end + 1;
  }
  if (i != segments.size()) return std::nullopt;
  Route r{pattern, {}};
  start = 1;
  for (i = 0; start <= p.size(); ++i) {
    const auto end = std::min(p.find('/', start), p.size());
    if (p[start] == '{') r.params.push_back(segments[i]);
    start = end + 1;
  }
  return r;
}

std::optional<std::string> query(const boost::urls::url_view& url, const char* key) {
  auto params = url.params();
  auto it = params.find(key);
  if (it == params.end()) return std::nullopt;
  return std::string((*it).value);
}

Response route(const Request& req, AgentHost& host, Metrics& metrics, const RouterOptions& opts, std::string& route_name) {
  auto parsed = boost::urls::parse_origin_form(req.target);
  if (!parsed) return error_response(error(400, "bad_request", "the request target is not a valid path"));
  const auto url = *parsed;
  std::vector<std::string> segments;
  for (auto seg : url.segments()) segments.push_back(seg);
  if (!segments.empty() && segments.back().empty()) segments.pop_back();  // a trailing slash

  const bool mutating = req.method == "POST" || req.method == "PUT" || req.method == "DELETE" || req.method == "PATCH";
  auto authorize = [&]() -> std::optional<Response> {
    if (mutating && opts.token && !token_matches(req.authorization, *opts.token)) {
      auto r = error_response(error(401, "unauthorized", "this request needs Authorization: Bearer <token>"));
      r.headers["WWW-Authenticate"] = "Bearer";
      return r;
    }
    return std::nullopt;
  };
  auto method_not_allowed = [&](const char* allowed) {
    auto r = error_response(error(405, "method_not_allowed", req.method + " is not allowed here (allowed: " + allowed + ")"));
    r.headers["Allow"] = allowed;
    return r;
  };
  auto with_body = [&](auto&& fn) -> Response {
    if (auto denied = authorize()) return *denied;
    auto body = parse_body(req);
    if (!body.ok()) return error_response(body.error());
    return fn(body.value());
  };

  std::optional<Route> r;
  auto is = [&](const char* pattern) {
    r = match(segments, pattern);
    if (r) route_name = pattern;
    return r.has_value();
  };
  // The contract refuses what it does not define, in the query as in a body: a parameter the
  // route does not take, or one given twice, is 400 naming it.
  auto bad_query = [&](std::initializer_list<std::string_view> allowed) -> std::optional<Response> {
    std::vector<std::string> seen;
    for (auto param : url.params()) {
      const std::string key = param.key;
      if (key.empty() && !param.has_value) continue;  // "?", a trailing "&"
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string names;
        for (auto k : allowed) names += std::string(names.empty() ? "" : ", ") + std::string(k);
        return error_response(bad_request(key, names.empty() ? "unknown query parameter (this resource takes none)"
                                                              : "unknown query parameter (expected " + names + ")"));
      }
      if (std::find(seen.begin(), seen.end(), key) != seen.end())
        return error_response(bad_request(key, "given more than once"));
      seen.push_back(key);
    }
    return std::nullopt;
  };

  // ?offset=&limit= of a list: the offset from 0, a page of 1 to 1000 (100 by default).
  auto page = [&](std::int64_t& offset, std::int64_t& limit) -> std::optional<Response> {
    offset = 0;
    limit = 100;
    for (auto [key, out, lo, hi] : {std::tuple{"offset", &offset, std::int64_t{0}, std::int64_t{1} << 40},
                                    std::tuple{"limit", &limit, std::int64_t{1}, std::int64_t{1000}}}) {
      if (auto v = query(url, key)) {
        std::int64_t n = 0;
        auto [p, ec] = std::from_chars(v->data(), v->data() + v->size(), n);
        if (ec != std::errc() || p != v->data() + v->size() || n < lo || n > hi)
          return error_response({400, "bad_request",
                                 "expected an integer from " + std::to_string(lo) + " to " + std::to_string(hi), key});
        *out = n;
      }
    }
    return std::nullopt;
  };
  if (is("/metrics")) {
    if (req.method != "GET") return method_not_allowed("GET");
    Response resp;
    resp.content_type = "text/plain; version=0.0.4; charset=utf-8";
    resp.body = metrics.render();
    return resp;
  }
  if (is("/v1/health")) {
    if (auto bad = bad_query({})) return *bad;
    if (req.method != "GET") return method_not_allowed("GET");
    auto h = host.health();
    h["version"] = opts.version;
    return json_response(200, h);
  }
  // Liveness: the process serves HTTP, whatever the database does (an outage must not have
  // every replica restarted). Readiness: it can serve requests that need the database.
  if (is("/v1/health/live")) {
    if (auto bad = bad_query({})) return *bad;
    if (req.method != "GET") return method_not_allowed("GET");
    return json_response(200, json{{"status", "ok"}});
  }
  if (is("/v1/health/ready")) {
    if (auto bad = bad_query({})) return *bad;
    if (req.method != "GET") return method_not_allowed("GET");
    auto h = host.health();
    if (h["status"] == "stopping") return error_response(unavailable("the daemon is shutting down"));
    if (h["database"] != "ok") return error_response(unavailable("the database is unreachable"));
    return json_response(200, json{{"status", "ready"}, {"database", "ok"}});
  }
  // The designer's tools, before /v1/networks/{name} (no network may take these names).
  for (const char* tool : {"/v1/networks/validate", "/v1/networks/spread", "/v1/networks/policy"}) {
    if (!is(tool)) continue;
    if (auto bad = bad_query({})) return *bad;
    // A network stored under one of these names before they were taken is still read here.
    if (req.method == "GET") return reply(host.get_network(segments[2]));
    if (req.method != "POST") return method_not_allowed("GET, POST");
    // Nothing is stored, so a read-only daemon's token is not asked for.
    auto body = parse_body(req);
    if (!body.ok()) return error_response(body.error());
    const std::string_view name = tool;
    if (name.ends_with("validate")) return reply(host.validate_network(body.value()));
    if (name.ends_with("policy")) return reply(host.network_policy(body.value()));
    auto text = host.spread(body.value());
    if (!text.ok()) return error_response(text.error());
    return text_response(std::move(text).value());
  }
  for (const char* kind : {"networks", "maps"}) {
    const bool networks = std::string(kind) == "networks";
    if (is(networks ? "/v1/networks" : "/v1/maps")) {
      if (auto bad = bad_query({})) return *bad;
      if (req.method == "GET") return json_response(200, networks ? host.list_networks() : host.list_maps());
      if (req.method == "POST")
        return with_body([&](const json& b) { return reply(networks ? host.create_network(b) : host.create_map(b), 201); });
      return method_not_allowed("GET, POST");
    }
    if (is(networks ? "/v1/networks/{name}" : "/v1/maps/{name}")) {
      if (auto bad = bad_query({})) return *bad;
      if (networks && req.method == "PUT")
        return with_body([&](const json& b) { return reply(host.replace_network(r->params[0], b)); });
      if (req.method != "GET") return method_not_allowed(networks ? "GET, PUT" : "GET");
      return reply(networks ? host.get_network(r->params[0]) : host.get_map(r->params[0]));
    }
  }
  if (is("/v1/agents")) {
    if (auto bad = bad_query({"offset", "limit"})) return *bad;
    if (req.method == "GET") {
      std::int64_t offset = 0, limit = 0;
      if (auto bad = page(offset, limit)) return *bad;
      return text_response(host.list_agents(offset, limit));
    }
    if (req.method == "POST") return with_body([&](const json& b) { return reply(host.create_agent(b), 201); });
    return method_not_allowed("GET, POST");
  }
  // Everything under /v1/agents/{id}.
  if (segments.size() >= 3 && segments[0] == "v1" && segments[1] == "agents") {
    const auto id = parse_id(segments[2]);
    if (!id) {
      route_name = "/v1/agents/{id}";
      return error_response(error(404, "not_found", "no agent \"" + segments[2] + "\""));
    }
    if (is("/v1/agents/{id}")) {
      if (auto bad = bad_query({})) return *bad;
      if (req.method == "GET") {
        auto text = host.get_agent(*id);
        if (!text.ok()) return error_response(text.error());
        return text_response(*text.value());
      }
      if (req.method == "DELETE") {
        if (auto denied = authorize()) return *denied;
        auto res = host.delete_agent(*id);
        if (!res.ok()) return error_response(res.error());
        return json_response(204, nullptr);
      }
      return method_not_allowed("GET, DELETE");
    }
    if (is("/v1/agents/{id}/priorities")) {
      if (auto bad = bad_query({})) return *bad;
      if (req.method == "GET") return reply(host.get_priorities(*id));
      if (req.method == "PUT") return with_body([&](const json& b) { return reply(host.put_priorities(*id, b)); });
      return method_not_allowed("GET, PUT");
    }
    if (is("/v1/agents/{id}/world")) {
      if (auto bad = bad_query({})) return *bad;
      if (req.method == "PUT") return with_body([&](const json& b) { return reply(host.put_world(*id, b)); });
      return method_not_allowed("PUT");
    }
    if (is("/v1/agents/{id}/runs")) {
      if (auto bad = bad_query({"offset", "limit"})) return *bad;
      if (req.method == "POST") return with_body([&](const json& b) { return reply(host.start_run(*id, b), 202); });
      if (req.method == "GET") {
        std::int64_t offset = 0, limit = 0;
        if (auto bad = page(offset, limit)) return *bad;
        return reply(host.list_runs(*id, offset, limit));
      }
      return method_not_allowed("GET, POST");
    }
    if (is("/v1/agents/{id}/runs/{run}")) {
      if (auto bad = bad_query({})) return *bad;
      const auto run = parse_id(r->params[1]);
      if (!run) return error_response(error(404, "not_found", "no run \"" + r->params[1] + "\""));
      if (req.method == "GET") return reply(host.get_run(*id, *run));
      if (req.method == "DELETE") {
        if (auto denied = authorize()) return *denied;
        return reply(host.cancel_run(*id, *run), 202);
      }
      return method_not_allowed("GET, DELETE");
    }
    if (is("/v1/agents/{id}/episodes")) {
      if (auto bad = bad_query({"mode", "offset", "limit"})) return *bad;
      if (req.method != "GET") return method_not_allowed("GET");
      std::optional<storage::RunMode> mode;
      if (auto name = query(url, "mode")) {
        mode = storage::run_mode_from_string(*name);
        if (!mode) return error_response(bad_request("mode", "expected \"train\" or \"test\""));
      }
      std::int64_t offset = 0, limit = 0;
      if (auto bad = page(offset, limit)) return *bad;
      return reply(host.episodes(*id, mode, offset, limit));
    }
    if (is("/v1/agents/{id}/qtable")) {
      if (auto bad = bad_query({})) return *bad;
      if (req.method != "GET") return method_not_allowed("GET");
      return reply(host.q_table(*id));
    }
    if (is("/v1/agents/{id}/policy")) {
      if (auto bad = bad_query({})) return *bad;
      if (req.method != "GET") return method_not_allowed("GET");
      return reply(host.policy(*id));
    }
    if (is("/v1/agents/{id}/stream")) {
      if (req.method != "GET") return method_not_allowed("GET");
      return error_response(error(426, "upgrade_required", "the stream is a WebSocket: send an Upgrade request"));
    }
  }
  // The dashboard: the page at `/` (and at `/designer`, the network designer's own address),
  // its two bundles beside it.
  if (opts.web && segments.size() <= 1) {
    const std::string name = segments.empty() ? "index.html" : segments[0];
    if (name == "index.html" || name == "designer" || name == "app.js" || name == "app.css") {
      route_name = "/" + (segments.empty() ? std::string() : name);
      if (req.method != "GET" && req.method != "HEAD") return method_not_allowed("GET, HEAD");
      if (auto file = opts.web(name == "designer" ? "index.html" : name))
        return web_response(std::move(*file), req.if_none_match);
    }
  }
  route_name = "unmatched";
  return error_response(error(404, "not_found", "no such resource: " + std::string(url.path())));
}

}  // namespace

Response error_response(const ApiError& e) {
  json err = {{"code", e.code}, {"message", e.message}};
  if (!e.path.empty()) err["path"] = e.path;
  return json_response(e.status, {{"error", err}});
}

bool token_matches(const std::string& authorization, const std::string& token) {
  // The scheme is case-insensitive (RFC 9110 §11.1): "bearer", "BEARER" are Bearer too.
  constexpr std::string_view scheme = "bearer ";
  const bool has_scheme =
      authorization.size() >= scheme.size() &&
      std::equal(scheme.begin(), scheme.end(), authorization.begin(),
                 [](char a, char b) { return a == std::tolower(static_cast<unsigned char>(b)); });
  const std::string presented = has_scheme ? authorization.substr(scheme.size()) : "";
  // Constant time in the token's length: every byte is compared whatever differs first.
  unsigned diff = presented.size() == token.size() ? 0U : 1U;
  for (std::size_t i = 0; i < token.size(); ++i) {
    const char p = i < presented.size() ? presented[i] : '\0';
    diff |= static_cast<unsigned>(static_cast<unsigned char>(p) ^ static_cast<unsigned char>(token[i]));
  }
  return diff == 0 && !token.empty();
}

Response handle_request(const Request& req, AgentHost& host, Metrics& metrics, const RouterOptions& options) {
  const auto start = Clock::now();
  std::string route_name = "unmatched";
  Response resp;
  try {
    resp = route(req, host, metrics, options, route_name);
  } catch (const storage::StoreUnavailable& e) {
    // The database is away (the store reconnects by itself): try again later.
    resp = error_response(unavailable(std::string("the database is unreachable: ") + e.what()));
    resp.headers["Retry-After"] = "1";
  } catch (const storage::LeaseLost& e) {
    resp = error_response(unavailable(e.what()));
  } catch (const std::exception& e) {
    resp = error_response(error(500, "internal", std::string("internal error: ") + e.what()));
  }
  metrics.http_request(route_name, resp.status, std::chrono::duration<double>(Clock::now() - start).count());
  return resp;
}

bool is_computed(const Request& req) {
  // The path as the router reads it (decoded, a trailing slash dropped), so that no spelling
  // of a computed route runs on a network thread.
  auto parsed = boost::urls::parse_origin_form(req.target);
  if (!parsed) return false;
  std::vector<std::string> segments;
  for (auto seg : parsed->segments()) segments.push_back(seg);
  if (!segments.empty() && segments.back().empty()) segments.pop_back();
  // The designer's tools: up to a million activations, a decision in each of 1,024 states,
  // or a large document checked.
  if (req.method == "POST")
    return segments.size() == 3 && segments[0] == "v1" && segments[1] == "networks" &&
           (segments[2] == "spread" || segments[2] == "policy" || segments[2] == "validate");
  // An agent's policy: a decision in every state.
  return req.method == "GET" && segments.size() == 4 && segments[0] == "v1" && segments[1] == "agents" &&
         !segments[2].empty() && segments[3] == "policy";
}

std::variant<StreamTarget, Response> stream_target(const std::string& target, AgentHost& host) {
  auto parsed = boost::urls::parse_origin_form(target);
  if (!parsed) return error_response(error(400, "bad_request", "the request target is not a valid path"));
  std::vector<std::string> segments;
  for (auto seg : parsed->segments()) segments.push_back(seg);
  if (segments.size() != 4 || segments[0] != "v1" || segments[1] != "agents" || segments[3] != "stream")
    return error_response(error(404, "not_found", "WebSocket streams are at /v1/agents/{id}/stream"));
  const auto id = parse_id(segments[2]);
  if (!id || !host.has_agent(*id)) return error_response(error(404, "not_found", "no agent \"" + segments[2] + "\""));
  StreamTarget t{*id, {}};
  auto bad = [](const std::string& key, std::string message) {
    return error_response({400, "bad_request", std::move(message), key});
  };
  std::vector<std::string> seen;
  for (auto param : parsed->params()) {
    const std::string key = param.key, value = param.has_value ? std::string(param.value) : std::string();
    if (key.empty() && value.empty()) continue;  // "?", a trailing "&
    if (std::find(seen.begin(), seen.end(), key) != seen.end()) return bad(key, "given more than once");
    seen.push_back(key);
    if (key == "decision_hz" && value == "all") {
      t.subscription.every_decision = true;
    } else if (key == "tick_hz" || key == "decision_hz" || key == "episode_hz") {
      double v = 0;
      auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), v);
      // 0 is none; a positive rate below 0.01 (a frame in 100 s) is refused rather than read as
      // a period too long to keep.
      if (ec != std::errc() || p != value.data() + value.size() || !(v >= 0 && v <= Subscription::k_max_hz) ||
          (v > 0 && v < Subscription::k_min_hz))
        return bad(key, key == "decision_hz" ? "expected 0 (none), a rate from 0.01 to 60 (per second), or all"
                                             : "expected 0 (none) or a rate from 0.01 to 60 (per second)");
      (key == "tick_hz" ? t.subscription.tick_hz : key == "decision_hz" ? t.subscription.decision_hz
                                                                         : t.subscription.episode_hz) = v;
    } else if (key == "types") {
      unsigned types = 0;
      std::size_t start = 0;
      while (start <= value.size()) {
        const auto comma = std::min(value.find(',', start), value.size());
        const auto name = value.substr(start, comma - start);
        const auto kind = frame_kind_from_string(name);
        if (!kind)
          return bad(key, "unknown frame type \"" + name +
                              "\" (expected a comma-separated list of tick, decision, episode, priorities, run, link)");
        types |= 1U << static_cast<unsigned>(*kind);
        start = comma + 1;
      }
      t.subscription.types = types;
    } else {
      return bad(key, "unknown query parameter (expected tick_hz, decision_hz, episode_hz or types)");
    }
  }
  return t;
}

}  // namespace sanrl::api
