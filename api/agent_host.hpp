#pragma once
// The agent host: the agents the daemon keeps, their runs on a worker pool, and the
// operations of the REST contract on them. It orchestrates; the pieces are apart:
// - api/requests: the request bodies, parsed and checked;
// - api/worlds: the kinds of world and their runs (a robot's is registered from outside);
// - api/frames: the stream frames; api/values: the values as stored and read back;
// - storage::Store: where everything is kept.
// It knows no HTTP and no socket: the server gives it an Executor for runs and a FrameSink
// for streams. The run loop is agent_host_run.cpp.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/errors.hpp"
#include "api/metrics.hpp"
#include "api/stream.hpp"
#include "api/worlds.hpp"
#include "storage/store.hpp"

namespace sanrl::agent {
class SpreadingNetwork;
}

namespace sanrl::api {

class AgentHost {
 public:
  using json = nlohmann::json;

  // worlds: the kinds of world agents may name (the built-in ones unless given more); it must
  // outlive the host.
  AgentHost(storage::Store& store, Executor& executor, FrameSink& frames, Metrics& metrics,
            const WorldKinds& worlds = builtin_world_kinds());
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
  // The designer's tools. PUT /v1/networks/{name}: replaced while no agent uses it (409 then).
  // POST /v1/networks/validate: checked as POST /v1/networks checks it, storing nothing.
  // POST /v1/networks/spread: `sanrl spread`'s answer. POST /v1/networks/policy: the module
  // chosen from rest in each state (the first 1,024).
  Expected<json> replace_network(const std::string& name, const json& body);
  Expected<json> validate_network(const json& body);
  Expected<std::string> spread(const json& body);
  Expected<json> network_policy(const json& body);
  json list_maps();
  Expected<json> get_map(const std::string& name);
  Expected<json> create_map(const json& body);

  // The page [offset, offset + limit) of the agents by id, with the total: already
  // serialised, each agent from its cache (a page costs O(limit), not O(agents)).
  std::string list_agents(std::int64_t offset, std::int64_t limit);
  Expected<json> create_agent(const json& body);
  // The agent as JSON text, serialised once until it changes.
  Expected<std::shared_ptr<const std::string>> get_agent(std::int64_t id);
  Expected<json> delete_agent(std::int64_t id);
  Expected<json> get_priorities(std::int64_t id);
  Expected<json> put_priorities(std::int64_t id, const json& body);
  Expected<json> put_world(std::int64_t id, const json& body);
  Expected<json> start_run(std::int64_t id, const json& body);
  Expected<json> get_run(std::int64_t id, std::int64_t run);
  Expected<json> list_runs(std::int64_t id, std::int64_t offset, std::int64_t limit);
  Expected<json> cancel_run(std::int64_t id, std::int64_t run);
  Expected<json> episodes(std::int64_t id, std::optional<storage::RunMode> mode, std::int64_t offset,
                          std::int64_t limit);
  Expected<json> q_table(std::int64_t id);
  Expected<json> policy(std::int64_t id);
  [[nodiscard]] bool has_agent(std::int64_t id);

  // Where the host's log lines go (robot links coming and going, refused frames).
  using Logger = std::function<void(std::string_view level, const std::string& line)>;
  void set_logger(Logger logger) { logger_ = std::move(logger); }

  // How a test run at pace max in a world that can be built more than once is split over
  // the workers (docs/runs.md): at most `workers` slices of it at once (each with its own
  // world and its own copy of the learner's values), each a job of the executor that ends
  // after `slice` or `slice_episodes` episodes and is posted again, so that other runs get
  // their turn. workers: 0 for the machine's cores (at most 8); the executor's own threads
  // bound how many run at once. Set before runs start.
  struct SplitOptions {
    unsigned workers = 0;
    std::chrono::milliseconds slice{20};
    std::int64_t slice_episodes = 1'000'000;
    // At most this many episodes dispatched and not yet stored (the storing is one thread at
    // a time, and slower than an episode on the paper map): a worker then stores, or waits
    // off the pool until the first of them has ended.
    std::int64_t backlog = 1024;
  };
  void set_split_options(SplitOptions options) { split_ = options; }

  // On a database several daemons share (docs/cluster.md): the URL the other replicas reach
  // this one at (they relay its streams from there), and the relay that brings theirs here.
  // Set before start().
  void set_cluster_url(std::string url) { cluster_url_ = std::move(url); }
  void set_stream_relay(StreamRelay* relay) { relay_ = relay; }

 private:
  struct Hosted;
  class RunObserver;
  struct SplitRun;
  struct EpisodeOutcome;

  std::shared_ptr<Hosted> find(std::int64_t id);
  static void insert_by_id(std::vector<std::shared_ptr<Hosted>>& by_id, std::shared_ptr<Hosted> h);
  json agent_json(const Hosted& h);  // caller holds mutex_
  // agent_json as text, from the agent's cache when nothing it shows has changed; caller holds mutex_.
  std::shared_ptr<const std::string> agent_text(Hosted& h);
  void execute_run(std::shared_ptr<Hosted> hosted, storage::RunRecord run);
  // A run's end: its final status stored, the agent freed, the run frame sent.
  void finish_run(Hosted& h, storage::RunRecord run, storage::RunStatus status, const std::string& error);
  // An ended episode stored, counted and streamed (by whichever thread has the run's turn).
  void store_episode(Hosted& h, storage::RunRecord& run, const EpisodeOutcome& e,
                     std::chrono::steady_clock::time_point& last_progress);
  // Its row as stored; and, once stored, its counting and streaming.
  storage::EpisodeRecord episode_record(const Hosted& h, const storage::RunRecord& run, const EpisodeOutcome& e) const;
  void episode_stored(Hosted& h, storage::RunRecord& run, const EpisodeOutcome& o, const storage::EpisodeRecord& e,
                      std::chrono::steady_clock::time_point& last_progress);
  // A split test run: one job's slice of its episodes, and the storing of those ended, in order.
  void run_slice(const std::shared_ptr<SplitRun>& split);
  // Stores the ended episodes at the head of a split run in index order, until none is there
  // or `until` has passed; with another thread storing, goes on at once unless `wait`.
  void commit_ended(const std::shared_ptr<SplitRun>& split, std::optional<std::chrono::steady_clock::time_point> until,
                    bool wait = false);
  // Stamps the frame with the wall clock and hands it to the sink; a run frame whose status
  // changed is a barrier (episodes go to the sink as their numbers).
  void publish(std::int64_t agent, FrameKind kind, const json& frame, bool barrier = false);
  Expected<std::shared_ptr<Hosted>> build(storage::AgentRecord record);
  // A stored network with an agent's spreading parameters, compiled: one for every agent of
  // the same network and parameters, as it never changes. Stored networks never change
  // either, so their documents are read once (the pointer stays valid).
  Expected<std::shared_ptr<const agent::SpreadingNetwork>> compiled_network(const std::string& name,
                                                                            const json& spreading);
  const json* network_document_locked(const std::string& name);  // caller holds networks_mutex_
  // A replaced network's document read again on next use (here, and by another replica's
  // message); with unless_cached_is, only if the cached document is not that one.
  void forget_network(const std::string& name, const json* unless_cached_is = nullptr);
  // A request's "network": a stored network's name, or a document checked as POST /v1/networks does.
  Expected<agent::Network> network_of(const json& ref);
  // The link an agent's world keeps open (a robot's), or nullptr.
  std::shared_ptr<WorldLink> connect(std::int64_t agent, const json& world);

  // ---- replicas (agent_host_cluster.cpp) ----
  // The heartbeat, the claiming of runs whose lease expired, and the streams to relay.
  void cluster_loop();
  // A message of another replica (storage::Cluster::listen), and everything read again after
  // the listener was away.
  void on_cluster_message(const std::string& payload);
  void resync();
  // The agent as stored, hosted (or dropped when it is gone).
  void reconcile_agent(const storage::AgentRecord& record);
  void drop_agent(std::int64_t id);
  // Priorities another replica stored, swapped in (the next decision of a run here uses them).
  void apply_priorities_from(std::int64_t id, const json& priorities, std::int64_t revision);
  // A run as another replica reports it.
  void mirror_run(const storage::RunRecord& run, const std::string& owner, std::int64_t agent_episodes);
  // A run this replica claimed: resumed from its last committed episode (or, asked to be
  // cancelled, finished as cancelled).
  void adopt(storage::Cluster::Claimed claimed);
  // Local runs the heartbeat found held by another replica now: stopped, writing nothing.
  void lease_lost(std::int64_t agent, std::int64_t run);
  // The stream of each agent that has clients here and a run elsewhere, relayed.
  void follow_streams();
  // The heartbeat, the listening and the relays ended, and this replica's entry removed.
  void stop_cluster();
  // A write of a run's episodes while the database is away: tried again, with backoff, until it
  // is committed (or seen to have been), the run is cancelled, or its lease is lost.
  void write_retrying(Hosted& h, std::int64_t run_id, std::int64_t first_index, const std::function<void()>& write);

  storage::Store& store_;
  storage::Cluster* cluster_ = nullptr;
  std::string cluster_url_;
  StreamRelay* relay_ = nullptr;
  std::thread cluster_thread_;
  std::condition_variable cluster_wake_;  // with mutex_
  bool claim_now_ = false;                // guarded by mutex_
  struct Relayed {
    std::string url;
    std::chrono::steady_clock::time_point idle_since{};  // no run elsewhere or no client since
  };
  std::map<std::int64_t, Relayed> relayed_;  // the cluster thread's
  bool left_ = false;                        // stop_cluster has removed this replica's entry
  Executor& executor_;
  FrameSink& frames_;
  Metrics& metrics_;
  const WorldKinds& worlds_;
  Logger logger_;

  std::mutex networks_mutex_;  // guards the two below, taken alone
  std::map<std::string, json> network_documents_;
  std::map<std::string, std::weak_ptr<const agent::SpreadingNetwork>> compiled_;

  std::mutex mutex_;
  std::condition_variable runs_done_;
  std::map<std::int64_t, std::shared_ptr<Hosted>> agents_;
  // The same agents in id order, for a page by offset without walking the ones before it.
  std::vector<std::shared_ptr<Hosted>> by_id_;
  int active_runs_ = 0;
  bool stopping_ = false;
  SplitOptions split_;
};

}  // namespace sanrl::api
