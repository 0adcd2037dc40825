#include "api/metrics.hpp"

#include <cstdio>

namespace sanrl::api {
namespace {
std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
}  // namespace

void Histogram::observe(double seconds) {
  for (std::size_t i = 0; i < k_bounds.size(); ++i)
    if (seconds <= k_bounds[i]) ++buckets_[i];
  ++count_;
  sum_ += seconds;
}

void Histogram::render(std::string& out, const std::string& name, const std::string& labels) const {
  const std::string sep = labels.empty() ? "" : ",";
  for (std::size_t i = 0; i < k_bounds.size(); ++i)
    out += name + "_bucket{" + labels + sep + "le=\"" + number(k_bounds[i]) + "\"} " + std::to_string(buckets_[i]) + "\n";
  out += name + "_bucket{" + labels + sep + "le=\"+Inf\"} " + std::to_string(count_) + "\n";
  const std::string braces = labels.empty() ? "" : "{" + labels + "}";
  out += name + "_sum" + braces + " " + number(sum_) + "\n";
  out += name + "_count" + braces + " " + std::to_string(count_) + "\n";
}

void Metrics::http_request(const std::string& route, int status, double seconds) {
  std::lock_guard lock(mutex_);
  ++requests_[{route, status}];
  latency_[route].observe(seconds);
}

void Metrics::episode(std::int64_t agent, const std::string& mode) {
  std::lock_guard lock(mutex_);
  ++episodes_[{agent, mode}];
}

void Metrics::db_write(double seconds) {
  std::lock_guard lock(mutex_);
  db_write_.observe(seconds);
}

void Metrics::stream_frame(std::string_view type) {
  for (std::size_t i = 0; i < k_stream_types.size(); ++i)
    if (k_stream_types[i] == type) {
      stream_frames_[i].fetch_add(1, std::memory_order_relaxed);
      return;
    }
}

void Metrics::stream_client_closed(std::string_view reason) {
  (reason == "stalled" ? closed_stalled_ : closed_slow_).fetch_add(1, std::memory_order_relaxed);
}

void Metrics::bridge_fault(std::int64_t agent, std::string_view kind) {
  std::lock_guard lock(mutex_);
  ++bridge_faults_[{agent, std::string(kind)}];
}

void Metrics::bridge_latency(double seconds) {
  std::lock_guard lock(mutex_);
  bridge_latency_.observe(seconds);
}

void Metrics::bridge_connect(std::int64_t agent) {
  std::lock_guard lock(mutex_);
  ++bridge_connects_[agent];
}

std::string Metrics::render() const {
  std::lock_guard lock(mutex_);
  std::string out;
  out += "# HELP sanrl_http_requests_total HTTP requests by route and status.\n";
  out += "# TYPE sanrl_http_requests_total counter\n";
  for (const auto& [key, n] : requests_)
    out += "sanrl_http_requests_total{route=\"" + key.first + "\",status=\"" + std::to_string(key.second) + "\"} " +
           std::to_string(n) + "\n";
  out += "# HELP sanrl_http_request_duration_seconds Time to handle a request, by route.\n";
  out += "# TYPE sanrl_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) h.render(out, "sanrl_http_request_duration_seconds", "route=\"" + route + "\"");
  out += "# HELP sanrl_episodes_total Episodes run, by agent and mode.\n";
  out += "# TYPE sanrl_episodes_total counter\n";
  for (const auto& [key, n] : episodes_)
    out += "sanrl_episodes_total{agent=\"" + std::to_string(key.first) + "\",mode=\"" + key.second + "\"} " +
           std::to_string(n) + "\n";
  out += "# HELP sanrl_websocket_clients Stream clients connected now.\n";
  out += "# TYPE sanrl_websocket_clients gauge\n";
  out += "sanrl_websocket_clients " + std::to_string(ws_clients_.load()) + "\n";
  out += "# HELP sanrl_stream_frames_total Frames written to stream clients, by type (episodes: a batch).\n";
  out += "# TYPE sanrl_stream_frames_total counter\n";
  for (std::size_t i = 0; i < k_stream_types.size(); ++i)
    out += "sanrl_stream_frames_total{type=\"" + std::string(k_stream_types[i]) + "\"} " +
           std::to_string(stream_frames_[i].load(std::memory_order_relaxed)) + "\n";
  out += "# HELP sanrl_stream_clients_closed_total Stream clients closed because they could not keep up, by reason.\n";
  out += "# TYPE sanrl_stream_clients_closed_total counter\n";
  out += "sanrl_stream_clients_closed_total{reason=\"slow\"} " + std::to_string(closed_slow_.load()) + "\n";
  out += "sanrl_stream_clients_closed_total{reason=\"stalled\"} " + std::to_string(closed_stalled_.load()) + "\n";
  out += "# HELP sanrl_db_write_duration_seconds Time of one episode's database transaction.\n";
  out += "# TYPE sanrl_db_write_duration_seconds histogram\n";
  db_write_.render(out, "sanrl_db_write_duration_seconds", "");
  out += "# HELP sanrl_bridge_frames_refused_total Frames from robots the bridge refused, by agent and kind.\n";
  out += "# TYPE sanrl_bridge_frames_refused_total counter\n";
  for (const auto& [key, n] : bridge_faults_)
    out += "sanrl_bridge_frames_refused_total{agent=\"" + std::to_string(key.first) + "\",kind=\"" + key.second + "\"} " +
           std::to_string(n) + "\n";
  out += "# HELP sanrl_bridge_connects_total Connections made to robots, by agent.\n";
  out += "# TYPE sanrl_bridge_connects_total counter\n";
  for (const auto& [agent, n] : bridge_connects_)
    out += "sanrl_bridge_connects_total{agent=\"" + std::to_string(agent) + "\"} " + std::to_string(n) + "\n";
  out += "# HELP sanrl_bridge_command_latency_seconds From an odometry message arriving to the command it led to leaving.\n";
  out += "# TYPE sanrl_bridge_command_latency_seconds histogram\n";
  bridge_latency_.render(out, "sanrl_bridge_command_latency_seconds", "");
  out += "# HELP sanrl_cluster_runs_moved_total Runs this replica claimed, handed back or lost, by event.\n";
  out += "# TYPE sanrl_cluster_runs_moved_total counter\n";
  constexpr std::array<std::string_view, 3> k_moves = {"claimed", "handed_back", "lease_lost"};
  for (std::size_t i = 0; i < k_moves.size(); ++i)
    out += std::string("sanrl_cluster_runs_moved_total{event=\"").append(k_moves[i]).append("\"} ") +
           std::to_string(run_moves_[i].load()) + "\n";
  return out;
}

}  // namespace sanrl::api
