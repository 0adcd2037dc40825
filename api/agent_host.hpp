#pragma once
// The agent host: the agents the daemon keeps, their runs on a worker pool, and the
// operations of the REST contract on them. It knows the algorithm and the storage, not
// HTTP or sockets: the server gives it an Executor for runs and a FrameSink for streams.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include <nlohmann/json.hpp>

#include "agent/learner.hpp"
#include "agent/spreading.hpp"
#include "api/metrics.hpp"
#include "api/stream.hpp"
#include "robot_bridge/robot_link.hpp"
#include "storage/store.hpp"

namespace sanrl::api {

using nlohmann::json;

// A failed request: its HTTP status, a stable code and a message (and the JSON path).
struct ApiError {
  int status = 400;
  std::string code;
  std::string message;
  std::string path;
};

template <class T>
class Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}        // NOLINT: implicit, like std::expected
  Expected(ApiError error) : v_(std::move(error)) {}  // NOLINT
  [[nodiscard]] bool ok() const { return v_.index() == 0; }
  [[nodiscard]] T& value() { return std::get<0>(v_); }
  [[nodiscard]] const ApiError& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, ApiError> v_;
};

class AgentHost {
 public:
  AgentHost(storage::Store& store, Executor& executor, FrameSink& frames, Metrics& metrics);
  ~AgentHost();
  AgentHost(const AgentHost&) = delete;
  AgentHost& operator=(const AgentHost&) = delete;

  // Seeds the built-in network and maps, marks runs a crash left unfinished as
  // interrupted, and loads every agent with its Q-table.
  void start();
  // Cancels every run at once (the running episode is discarded) and waits for them.
  void shutdown();

  json health();

  json list_networks();
  Expected<json> get_network(const std::string& name);
  Expected<json> create_network(const json& body);
  json list_maps();
  Expected<json> get_map(const std::string& name);
  Expected<json> create_map(const json& body);

  json list_agents();
  Expected<json> create_agent(const json& body);
  Expected<json> get_agent(std::int64_t id);
  Expected<json> delete_agent(std::int64_t id);
  Expected<json> get_priorities(std::int64_t id);
  Expected<json> put_priorities(std::int64_t id, const json& body);
  Expected<json> put_world(std::int64_t id, const json& body);
  Expected<json> start_run(std::int64_t id, const json& body);
  Expected<json> get_run(std::int64_t id, std::int64_t run);
  Expected<json> list_runs(std::int64_t id, std::int64_t offset, std::int64_t limit);
  Expected<json> cancel_run(std::int64_t id, std::int64_t run);
  Expected<json> episodes(std::int64_t id, const std::optional<std::string>& mode, std::int64_t offset,
                          std::int64_t limit);
  Expected<json> q_table(std::int64_t id);
  Expected<json> policy(std::int64_t id);
  [[nodiscard]] bool has_agent(std::int64_t id);

  // Where the host's log lines go (robot links coming and going, refused frames).
  using Logger = std::function<void(std::string_view level, const std::string& line)>;
  void set_logger(Logger logger) { logger_ = std::move(logger); }

 private:
  struct Hosted;
  class RunObserver;

  std::shared_ptr<Hosted> find(std::int64_t id);
  json agent_json(const Hosted& h);  // caller holds mutex_
  void execute_run(std::shared_ptr<Hosted> hosted, storage::RunRecord run);
  // Stamps the frame with the wall clock and hands it to the sink; a run frame whose status
  // changed is a barrier (episodes go to the sink as their numbers).
  void publish(std::int64_t agent, FrameKind kind, const json& frame, bool barrier = false);
  Expected<std::shared_ptr<Hosted>> build(storage::AgentRecord record);
  // The robot link of an agent whose world is a robot (nullptr for the simulator).
  std::shared_ptr<robot_bridge::RobotLink> connect(std::int64_t agent, const json& world);

  storage::Store& store_;
  Executor& executor_;
  FrameSink& frames_;
  Metrics& metrics_;
  Logger logger_;

  std::mutex mutex_;
  std::condition_variable runs_done_;
  std::map<std::int64_t, std::shared_ptr<Hosted>> agents_;
  int active_runs_ = 0;
  bool stopping_ = false;
};

// A state as the list of its true conditions, the same way everywhere.
json state_json(const agent::Network& network, const agent::State& s);

}  // namespace sanrl::api
