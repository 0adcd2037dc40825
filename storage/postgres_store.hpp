#pragma once
// The store on a PostgreSQL server (15), for daemons past one machine. The same schema as the
// SQLite store, in PostgreSQL's words, and the same numbered migrations: migration k is
// applied in the transaction that records version k + 1 in schema_version, under an advisory
// lock, so replicas starting together apply each once. Commits are PostgreSQL's own
// (synchronous_commit as the server sets it; it fsyncs by default).
//
// Several daemons (replicas) share one database: the store is also the Cluster (storage/
// store.hpp): runs leased by the replica executing them, and LISTEN/NOTIFY on channel
// `sanrl` for what the others must hear. Every change of an agent or a run notifies, inside
// the transaction that makes it, so the messages arrive in the order of the commits.
//
// Thread safety: three connections, each used under its own mutex: the store's (every
// Store method), the lease one (heartbeat, claims, messages, readiness) and the listener's
// (its own thread). Statements are prepared once per connection and reused.
#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "storage/group_commit.hpp"
#include "storage/postgres.hpp"
#include "storage/store.hpp"

namespace sanrl::storage {

class PostgresStore final : public Store, public Cluster {
 public:
  // Connects to the database of this URI (postgresql://...) and brings its schema up to date.
  // The password, if any, from `password` or where libpq looks (PGPASSWORD, ~/.pgpass).
  // cluster: this daemon's replica name (default <hostname>-<pid>) and lease time.
  PostgresStore(const std::string& uri, const std::string& password = "", ClusterOptions cluster = {});
  ~PostgresStore() override;

  [[nodiscard]] int schema_version() override;

  bool put_network(const NamedDocument& doc) override;
  std::optional<NamedDocument> network(const std::string& name) override;
  Replaced replace_network(const NamedDocument& doc) override;
  std::vector<NamedDocument> networks() override;
  bool put_map(const NamedDocument& doc) override;
  std::optional<NamedDocument> map(const std::string& name) override;
  std::vector<NamedDocument> maps() override;

  AgentRecord create_agent(AgentRecord agent) override;
  std::optional<AgentRecord> agent(std::int64_t id) override;
  std::vector<AgentRecord> agents() override;
  bool delete_agent(std::int64_t id) override;
  StoredPriorities set_priorities(std::int64_t agent_id, const nlohmann::json& changed) override;
  std::int64_t set_world(std::int64_t agent_id, const nlohmann::json& world) override;

  std::vector<QValueRecord> q_values(std::int64_t agent_id) override;

  void record_episode(const EpisodeRecord& episode, const std::vector<QValueRecord>& changed) override;
  void record_episodes(std::span<const EpisodeWrite> episodes) override;
  std::vector<EpisodeRecord> episodes(std::int64_t agent_id, std::optional<RunMode> mode, std::int64_t offset,
                                      std::int64_t limit) override;
  std::int64_t episode_count(std::int64_t agent_id, std::optional<RunMode> mode) override;

  RunRecord create_run(RunRecord run) override;
  std::optional<RunRecord> run(std::int64_t agent_id, std::int64_t run_id) override;
  std::vector<RunRecord> runs(std::int64_t agent_id, std::int64_t offset, std::int64_t limit) override;
  std::int64_t run_count(std::int64_t agent_id) override;
  void set_run_status(std::int64_t run_id, RunStatus status, const std::string& error = "") override;
  int interrupt_unfinished_runs() override;
  void request_cancel(std::int64_t run_id) override;

  std::string integrity_check() override;
  Cluster* cluster() override { return this; }

  // Cluster
  [[nodiscard]] const std::string& replica() const override { return options_.replica; }
  [[nodiscard]] double lease_seconds() const override { return options_.lease_seconds; }
  std::vector<std::int64_t> renew(const std::string& url) override;
  std::vector<Claimed> claim_runs(int limit) override;
  void release_runs(const std::vector<std::int64_t>& run_ids) override;
  void release_own_runs() override;
  void leave() override;
  std::optional<Owner> owner_of(std::int64_t run_id) override;
  std::vector<std::pair<RunRecord, std::string>> unfinished_runs() override;
  void notify(const std::string& payload) override;
  void listen(std::function<void(const std::string&)> on_message, std::function<void()> on_resync) override;
  void stop_listening() override;
  bool holds(std::int64_t run_id) override;
  bool reachable() override;

 private:
  // A connection with its lock and its reconnecting: before each use, one the server dropped
  // is connected again, trying no more often than a backoff that doubles from 50 ms to 2 s
  // while the server stays away (the callers meanwhile get StoreUnavailable at once).
  // When another of the store's connections got through since this one last failed, the
  // server is back: it tries at once, whatever the backoff (so a replica that says it is
  // ready serves at once).
  struct Link {
    Link(const std::string& uri, const std::string& password, std::atomic<std::int64_t>& reconnected)
        : db(uri, password), reconnected_at(reconnected) {}
    std::mutex mutex;
    PgConnection db;
    std::atomic<std::int64_t>& reconnected_at;  // the store's, steady clock ns
    std::chrono::steady_clock::time_point next_try{};
    std::int64_t failed_at = 0;  // steady clock ns
    std::chrono::milliseconds backoff{50};
    std::string last_error;
    void ready();  // caller holds mutex
  };
  // f(db) under the main connection's lock. A read that finds the connection broken is tried
  // once more on a new one; a write is not (whether its commit landed is for the caller to see).
  template <class F>
  auto read(F&& f);
  template <class F>
  auto write(F&& f);
  // f(db) on the lease connection, under its lock (one try: the cluster loop tries again).
  template <class F>
  auto on_lease(F&& f) {
    std::lock_guard lock(lease_.mutex);
    lease_.ready();
    return f(lease_.db);
  }

  void migrate();
  // One episode's writes, inside the caller's transaction and under its lock.
  void write_episode(const EpisodeRecord& episode, const std::vector<QValueRecord>& changed);
  // The message of a run's change, sent inside the transaction that makes it.
  void notify_run(PgConnection& db, std::int64_t run_id);

  std::string conninfo_, password_;  // to open the listener's connection
  std::string uri_;                  // redacted, for messages
  ClusterOptions options_;
  std::atomic<std::int64_t> reconnected_at_{0};
  Link main_;
  Link lease_;  // the heartbeat, claims and messages: never behind an episode's commit

  // Concurrent priority changes, committed in groups (storage/group_commit.hpp).
  struct PriorityChange {
    std::int64_t agent = 0;
    std::string text;                  // the goals changed
    StoredPriorities* merged = nullptr;  // where the batch puts the stored result
  };
  GroupCommit<PriorityChange> priority_commits_;

  std::atomic<bool> stop_listening_{false};
  std::thread listener_;
};

}  // namespace sanrl::storage
