#pragma once
// The daemon's storage (ARCHITECTURE.md, "Storage"): networks, maps, agents, Q-tables,
// episodes and runs in one SQLite file. WAL, synchronous=NORMAL, foreign keys on; numbered
// migrations, each applied in the transaction that bumps PRAGMA user_version.
//
// An episode's row and the Q-values it changed are written in one transaction, so the
// stored Q-table is always the one after the stored episodes.
//
// Thread safety: every method takes the store's mutex; one connection, one writer.
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "storage/sqlite.hpp"

namespace sanrl::storage {

struct NamedDocument {  // a network or a map
  std::string name;
  nlohmann::json document;
  bool builtin = false;
};

struct AgentRecord {
  std::int64_t id = 0;
  std::string name;
  std::string network;
  std::string learner;        // "san-rl" | "san-rl-vector" | "q-learning"
  nlohmann::json world;       // {"kind":"sim","map":"paper"} | {"kind":"robot",...}
  nlohmann::json params;      // learner and SAN parameters as created
  std::uint64_t seed = 0;
  nlohmann::json priorities;  // {"goal": value}
  std::int64_t episodes = 0;  // episodes stored (the next episode's index)
  std::string created_at;
};

struct QValueRecord {
  std::string state;   // JSON array of the true conditions: ["Enemy"]
  std::string module;
  double value = 0;
  std::string goal;    // the goal of a per-goal value Q_g (san-rl-vector); "" for Q itself
};

struct EpisodeRecord {
  std::int64_t agent_id = 0;
  std::int64_t index = 0;
  std::optional<std::int64_t> run_id;
  std::string mode;     // "train" | "test"
  double reward = 0;
  nlohmann::json components;  // {"goal": value}
  std::string outcome;        // reached | dead | timeout
  double duration = 0;        // s of simulated time
  nlohmann::json priorities;  // the ones it ran under
  std::int64_t decisions = 0, wasted_decisions = 0, ticks = 0;
};

struct RunRecord {
  std::int64_t id = 0;
  std::int64_t agent_id = 0;
  std::string mode, pace;
  std::int64_t episodes = 0;       // requested
  std::int64_t completed = 0;
  std::string status;              // queued | running | completed | cancelled | interrupted | failed
  std::string error;
  std::string created_at, finished_at;
};

class Store {
 public:
  // Opens or creates the database and brings its schema up to date.
  explicit Store(const std::string& path);

  [[nodiscard]] int schema_version();

  // Networks and maps by name; put fails (returns false) when the name exists.
  bool put_network(const NamedDocument& doc);
  std::optional<NamedDocument> network(const std::string& name);
  std::vector<NamedDocument> networks();
  bool put_map(const NamedDocument& doc);
  std::optional<NamedDocument> map(const std::string& name);
  std::vector<NamedDocument> maps();

  AgentRecord create_agent(AgentRecord agent);  // assigns id and created_at
  std::optional<AgentRecord> agent(std::int64_t id);
  std::vector<AgentRecord> agents();
  bool delete_agent(std::int64_t id);  // with its episodes, Q-values and runs
  void set_priorities(std::int64_t agent_id, const nlohmann::json& priorities);
  void set_world(std::int64_t agent_id, const nlohmann::json& world);

  std::vector<QValueRecord> q_values(std::int64_t agent_id);

  // One transaction: the episode row, the changed Q-values, the agent's episode count and
  // its run's progress.
  void record_episode(const EpisodeRecord& episode, const std::vector<QValueRecord>& changed);
  std::vector<EpisodeRecord> episodes(std::int64_t agent_id, const std::optional<std::string>& mode,
                                      std::int64_t offset, std::int64_t limit);
  std::int64_t episode_count(std::int64_t agent_id, const std::optional<std::string>& mode);

  RunRecord create_run(RunRecord run);
  std::optional<RunRecord> run(std::int64_t agent_id, std::int64_t run_id);
  // An agent's runs, newest first, and how many it has.
  std::vector<RunRecord> runs(std::int64_t agent_id, std::int64_t offset, std::int64_t limit);
  std::int64_t run_count(std::int64_t agent_id);
  void set_run_status(std::int64_t run_id, const std::string& status, const std::string& error = "");
  // At start-up: runs left queued or running by a crash become interrupted; returns how many.
  int interrupt_unfinished_runs();

  // PRAGMA integrity_check: "ok" when the file is sound.
  std::string integrity_check();

 private:
  void migrate();
  AgentRecord read_agent(Statement& s);

  std::mutex mutex_;
  Database db_;
};

}  // namespace sanrl::storage
