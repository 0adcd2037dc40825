#pragma once
// The daemon's metrics in Prometheus text format (exposition 0.0.4). Counters and
// histograms keyed by their label values; updates take one mutex, rendering copies.
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>

namespace sanrl::api {

class Histogram {
 public:
  static constexpr std::array<double, 12> k_bounds = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                      0.05,   0.1,   0.25,   0.5,   1.0,  2.5};
  void observe(double seconds);
  void render(std::string& out, const std::string& name, const std::string& labels) const;

 private:
  std::array<std::uint64_t, k_bounds.size()> buckets_{};
  std::uint64_t count_ = 0;
  double sum_ = 0;
};

class Metrics {
 public:
  void http_request(const std::string& route, int status, double seconds);
  void episode(std::int64_t agent, const std::string& mode);
  void db_write(double seconds);
  void websocket_clients(int delta) { ws_clients_ += delta; }
  // A frame written to a stream client, by its type (`episodes` for a batch).
  void stream_frame(std::string_view type);
  // A stream client closed because it could not keep up: `slow` (its run, priorities and
  // link frames waited too long or grew too large) or `stalled` (a write took no data).
  void stream_client_closed(std::string_view reason);
  // A frame a robot link refused (malformed_frame, unknown_op, bad_message, ...).
  void bridge_fault(std::int64_t agent, std::string_view kind);
  // From an odometry message arriving to the command it led to leaving the bridge.
  void bridge_latency(double seconds);
  void bridge_connect(std::int64_t agent);
  // Among replicas: a run this replica claimed (its lease had ended), handed back (a graceful
  // stop), or lost (another replica took it over while this one could not renew its lease).
  enum class RunMove { claimed, handed_back, lease_lost };
  void run_moved(RunMove move) { ++run_moves_.at(static_cast<std::size_t>(move)); }

  [[nodiscard]] std::string render() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::pair<std::string, int>, std::uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  std::map<std::pair<std::int64_t, std::string>, std::uint64_t> episodes_;
  std::map<std::pair<std::int64_t, std::string>, std::uint64_t> bridge_faults_;
  std::map<std::int64_t, std::uint64_t> bridge_connects_;
  Histogram bridge_latency_;
  Histogram db_write_;
  std::atomic<int> ws_clients_{0};
  static constexpr std::array<std::string_view, 7> k_stream_types = {"tick",     "decision", "episode", "episodes",
                                                                     "priorities", "run",    "link"};
  std::array<std::atomic<std::uint64_t>, k_stream_types.size()> stream_frames_{};
  std::atomic<std::uint64_t> closed_slow_{0}, closed_stalled_{0};
  std::array<std::atomic<std::uint64_t>, 3> run_moves_{};
};

}  // namespace sanrl::api
