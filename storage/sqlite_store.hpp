#pragma once
// The embedded store: one SQLite file. WAL, synchronous=NORMAL by default (a committed episode
// survives the process being killed, not a power cut; FULL on request), foreign keys on; numbered
// migrations, each applied in the transaction that bumps PRAGMA user_version.
//
// Thread safety: every method takes the store's mutex; one connection, one writer; its
// statements are prepared once and reused under that mutex.
#include <mutex>
#include <string>
#include <vector>

#include "storage/group_commit.hpp"
#include "storage/sqlite.hpp"
#include "storage/store.hpp"

namespace sanrl::storage {

class SqliteStore final : public Store {
 public:
  // Opens or creates the database file (or ":memory:") and brings its schema up to date.
  explicit SqliteStore(const std::string& path, Durability durability = Durability::normal);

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

 private:
  void migrate();
  // One episode's writes, inside the caller's transaction and under its lock.
  void write_episode(const EpisodeRecord& episode, const std::vector<QValueRecord>& changed);
  AgentRecord read_agent(Statement& s);

  std::mutex mutex_;
  Database db_;

  // Concurrent priority changes, committed in groups (storage/group_commit.hpp).
  struct PriorityChange {
    std::int64_t agent = 0;
    std::string text;                  // the goals changed
    StoredPriorities* merged = nullptr;  // where the batch puts the stored result
  };
  GroupCommit<PriorityChange> priority_commits_;
};

}  // namespace sanrl::storage
