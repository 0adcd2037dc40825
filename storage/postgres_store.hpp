#pragma once
// The store on a PostgreSQL server (15), for daemons past one machine. The same schema as the
// SQLite store, in PostgreSQL's words, and the same numbered migrations: migration k is
// applied in the transaction that records version k + 1 in schema_version, under an advisory
// lock, so replicas starting together apply each once. Commits are PostgreSQL's own
// (synchronous_commit as the server sets it; it fsyncs by default).
//
// Thread safety: every method takes the store's mutex; one connection; its statements are
// prepared once and reused under that mutex.
#include <mutex>
#include <string>
#include <vector>

#include "storage/group_commit.hpp"
#include "storage/postgres.hpp"
#include "storage/store.hpp"

namespace sanrl::storage {

class PostgresStore final : public Store {
 public:
  // Connects to the database of this URI (postgresql://...) and brings its schema up to date.
  // The password, if any, from `password` or where libpq looks (PGPASSWORD, ~/.pgpass).
  explicit PostgresStore(const std::string& uri, const std::string& password = "");

  [[nodiscard]] int schema_version() override;

  bool put_network(const NamedDocument& doc) override;
  std::optional<NamedDocument> network(const std::string& name) override;
  std::vector<NamedDocument> networks() override;
  bool put_map(const NamedDocument& doc) override;
  std::optional<NamedDocument> map(const std::string& name) override;
  std::vector<NamedDocument> maps() override;

  AgentRecord create_agent(AgentRecord agent) override;
  std::optional<AgentRecord> agent(std::int64_t id) override;
  std::vector<AgentRecord> agents() override;
  bool delete_agent(std::int64_t id) override;
  void set_priorities(std::int64_t agent_id, const nlohmann::json& priorities) override;
  void set_world(std::int64_t agent_id, const nlohmann::json& world) override;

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

  std::string integrity_check() override;

 private:
  void migrate();
  void take_database();
  // Before each use of the connection, under mutex_: reconnected (and the database taken
  // again) if the server dropped it.
  void ready();
  // One episode's writes, inside the caller's transaction and under its lock.
  void write_episode(const EpisodeRecord& episode, const std::vector<QValueRecord>& changed);

  std::mutex mutex_;
  PgConnection db_;
  std::string uri_;   // redacted, for messages
  std::string lost_;  // why this store may no longer write, once another daemon took the database

  // Concurrent priority changes, committed in groups (storage/group_commit.hpp).
  struct PriorityChange {
    std::int64_t agent = 0;
    std::string text;
  };
  GroupCommit<PriorityChange> priority_commits_;
};

}  // namespace sanrl::storage
