#pragma once
// The daemon's storage: networks, maps, agents, Q-tables, episodes and runs. The host and the
// tests see only this interface; storage/sqlite_store.hpp is the embedded implementation,
// storage/postgres_store.hpp the one for several daemons on one PostgreSQL database.
//
// What every implementation guarantees:
// - an episode's row, the Q-values it changed, the agent's episode count and its run's
//   progress are written in one transaction, so the stored Q-table is always the one after
//   the stored episodes, and a killed process loses no acknowledged episode;
// - every method may be called from any thread.
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace sanrl::storage {

// What a run does, how fast, and where it is; stored and shown as their names. Each has one
// to_string and one parser (nullopt for a name that is none of them).
enum class RunMode { train, test };
enum class Pace { max, realtime };  // as fast as the machine goes, or in the world's time
enum class RunStatus { queued, running, completed, cancelled, interrupted, failed };

[[nodiscard]] std::string_view to_string(RunMode mode);
[[nodiscard]] std::string_view to_string(Pace pace);
[[nodiscard]] std::string_view to_string(RunStatus status);
[[nodiscard]] std::optional<RunMode> run_mode_from_string(std::string_view name);
[[nodiscard]] std::optional<Pace> pace_from_string(std::string_view name);
[[nodiscard]] std::optional<RunStatus> run_status_from_string(std::string_view name);
// completed, cancelled, interrupted and failed: the run will not change again.
[[nodiscard]] bool is_final(RunStatus status);

struct NamedDocument {  // a network or a map
  std::string name;
  nlohmann::json document;
  bool builtin = false;
};

struct AgentRecord {
  std::int64_t id = 0;
  std::string name;
  std::string network;
  std::string learner;        // agent::to_string(LearnerKind)
  nlohmann::json world;       // {"kind":"sim","map":"paper"}, {"kind":"robot",...}, {"kind":"symbolic",...}
  nlohmann::json params;      // learner and SAN parameters as created
  std::uint64_t seed = 0;
  nlohmann::json priorities;  // {"goal": value}
  std::int64_t episodes = 0;  // episodes stored (the next episode's index)
  std::string created_at;
  // Counts the changes of its priorities and world: replicas apply another's change only when
  // it is newer than the one they have (messages of two changes may cross).
  std::int64_t revision = 0;
  // Not stored. create_agent: the network's document the agent was checked against; when
  // given, the agent is created only if the stored network still has it (NetworkChanged).
  std::optional<nlohmann::json> network_document;
};

struct QValueRecord {
  std::string state;   // JSON array of the true conditions: ["Enemy"]
  std::string module;
  double value = 0;
  std::string goal;    // the goal of a per-goal value Q_g (san-rl-vector); "" for Q itself
  // A linear value's weight (values: linear): the feature's name ("bias", "Enemy",
  // "Enemy*HealthLow"), with state "" and value the weight of module's w_x (goal's w_{g,x}).
  // "": a table row.
  std::string feature;
};

struct EpisodeRecord {
  std::int64_t agent_id = 0;
  std::int64_t index = 0;
  std::optional<std::int64_t> run_id;
  RunMode mode = RunMode::train;
  double reward = 0;
  nlohmann::json components;  // {"goal": value}
  std::string outcome;        // the world's (navigation: reached | dead | timeout | idle)
  double duration = 0;        // s of simulated time
  nlohmann::json priorities;  // the ones it ran under
  std::int64_t decisions = 0, wasted_decisions = 0, ticks = 0;
};

struct RunRecord {
  std::int64_t id = 0;
  std::int64_t agent_id = 0;
  RunMode mode = RunMode::train;
  Pace pace = Pace::max;
  std::int64_t episodes = 0;       // requested
  std::int64_t completed = 0;
  RunStatus status = RunStatus::queued;
  std::string error;
  std::string created_at, finished_at;
};

// create_run's refusal: the agent has an unfinished run already (perhaps started a moment ago
// through another daemon of the same database).
class RunConflict : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// The database cannot be reached now (PostgreSQL restarting, the network down): the request
// may be tried again later. The store reconnects by itself, with backoff.
class StoreUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// A run's write refused because this daemon no longer holds the run's lease (another replica
// took it over while this one could not reach the database): nothing was written.
class LeaseLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// An agent's creation refused because its network was replaced (PUT /v1/networks/{name})
// after the agent was checked against it: nothing was written.
class NetworkChanged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};
// A write about an agent that is gone (deleted a moment ago, perhaps through another daemon).
class NoSuchAgent : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Cluster;

class Store {
 public:
  virtual ~Store() = default;

  [[nodiscard]] virtual int schema_version() = 0;

  // Networks and maps by name; put fails (returns false) when the name exists.
  virtual bool put_network(const NamedDocument& doc) = 0;
  virtual std::optional<NamedDocument> network(const std::string& name) = 0;
  virtual std::vector<NamedDocument> networks() = 0;
  // PUT /v1/networks/{name}: a stored network's document replaced, in one transaction with the
  // checks, so that no agent can come to hold the network between them. An agent holds its
  // network's document from its creation on, so a network some agent uses stays as it is.
  struct Replaced {
    enum class Outcome { replaced, missing, builtin, in_use } outcome = Outcome::missing;
    std::int64_t agent = 0;  // in_use: an agent that uses it
  };
  virtual Replaced replace_network(const NamedDocument& doc) = 0;
  virtual bool put_map(const NamedDocument& doc) = 0;
  virtual std::optional<NamedDocument> map(const std::string& name) = 0;
  virtual std::vector<NamedDocument> maps() = 0;

  virtual AgentRecord create_agent(AgentRecord agent) = 0;  // assigns id and created_at
  virtual std::optional<AgentRecord> agent(std::int64_t id) = 0;
  virtual std::vector<AgentRecord> agents() = 0;
  // With its episodes, Q-values and runs; RunConflict while it has an unfinished run (which
  // another daemon may have started a moment ago).
  virtual bool delete_agent(std::int64_t id) = 0;
  // Merges these goals' priorities into the agent's stored ones, in one step of the database
  // (two daemons changing different goals at once both hold), and returns them all as stored.
  struct StoredPriorities {
    nlohmann::json priorities;
    std::int64_t revision = 0;  // the agent's, after this change
  };
  virtual StoredPriorities set_priorities(std::int64_t agent_id, const nlohmann::json& changed) = 0;
  virtual std::int64_t set_world(std::int64_t agent_id, const nlohmann::json& world) = 0;  // the revision after it

  virtual std::vector<QValueRecord> q_values(std::int64_t agent_id) = 0;

  // One transaction: the episode row, the changed Q-values, the agent's episode count and
  // its run's progress.
  virtual void record_episode(const EpisodeRecord& episode, const std::vector<QValueRecord>& changed) = 0;
  // Episodes one after another, as record_episode each, in one transaction: a split test
  // run's finished episodes, stored in index order at one commit, not one each.
  struct EpisodeWrite {
    EpisodeRecord episode;
    std::vector<QValueRecord> changed;
  };
  virtual void record_episodes(std::span<const EpisodeWrite> episodes) = 0;
  virtual std::vector<EpisodeRecord> episodes(std::int64_t agent_id, std::optional<RunMode> mode, std::int64_t offset,
                                              std::int64_t limit) = 0;
  virtual std::int64_t episode_count(std::int64_t agent_id, std::optional<RunMode> mode) = 0;

  virtual RunRecord create_run(RunRecord run) = 0;
  virtual std::optional<RunRecord> run(std::int64_t agent_id, std::int64_t run_id) = 0;
  // An agent's runs, newest first, and how many it has.
  virtual std::vector<RunRecord> runs(std::int64_t agent_id, std::int64_t offset, std::int64_t limit) = 0;
  virtual std::int64_t run_count(std::int64_t agent_id) = 0;
  // finished_at is set when the status is a final one.
  virtual void set_run_status(std::int64_t run_id, RunStatus status, const std::string& error = "") = 0;
  // At start-up: runs left queued or running by a crash become interrupted; returns how many.
  // On a database shared by replicas, only the runs whose lease this store holds or whose
  // lease has expired.
  virtual int interrupt_unfinished_runs() = 0;
  // Marks the run to be cancelled (by whichever replica executes it, or claims it next).
  virtual void request_cancel(std::int64_t run_id) = 0;

  // "ok" when the store is sound: SQLite's PRAGMA integrity_check; on PostgreSQL, the schema
  // version and the id counters.
  virtual std::string integrity_check() = 0;

  // The replicas' side of the store when several daemons share the database (PostgreSQL);
  // nullptr for a store only one daemon uses (SQLite).
  virtual Cluster* cluster() { return nullptr; }
};

// Several daemons ("replicas") on one database. A run is executed by the one replica that
// holds its lease: create_run gives the creating replica the lease; the replica renews it
// (a heartbeat) while the run goes on, and every episode write checks it still holds it (or
// throws LeaseLost). A lease not renewed expires, and any replica may then claim the run
// (FOR UPDATE SKIP LOCKED: each run by exactly one) and resume it from its last committed
// episode. Replicas hear of each other's changes through notify/listen (PostgreSQL's
// LISTEN/NOTIFY), so what each keeps in memory stays true.
class Cluster {
 public:
  virtual ~Cluster() = default;
  [[nodiscard]] virtual const std::string& replica() const = 0;
  [[nodiscard]] virtual double lease_seconds() const = 0;
  // The heartbeat: renews the leases this replica holds and its entry among the replicas
  // (with the URL the others reach it at). Returns the ids of the runs whose lease it holds.
  virtual std::vector<std::int64_t> renew(const std::string& url) = 0;
  // Claims up to `limit` unfinished runs whose lease has expired or was handed back; each is
  // this replica's from now on. A claimed run asked to be cancelled comes back as one, to be
  // finished, not resumed.
  struct Claimed {
    RunRecord run;
    bool cancel_requested = false;
  };
  virtual std::vector<Claimed> claim_runs(int limit) = 0;
  // Hands runs back at once (a graceful stop): queued, with no owner, for another replica to
  // claim now rather than when the lease would have expired. At start-up, the runs a former
  // process of this replica's name held are handed back the same way.
  virtual void release_runs(const std::vector<std::int64_t>& run_ids) = 0;
  // At start-up. A replica of this name whose heartbeat is live is waited for (a restart of
  // the same name comes within a lease of the crash), for up to two leases; if it beats on,
  // this throws: two live replicas must not share a name.
  virtual void release_own_runs() = 0;
  // A replica stopping: its entry among the replicas removed (a restart of its name waits for nothing).
  virtual void leave() = 0;
  // The replica holding the run's lease, and the URL it serves at, if it is another one and
  // its lease is live.
  struct Owner {
    std::string replica, url;
  };
  virtual std::optional<Owner> owner_of(std::int64_t run_id) = 0;
  // Every unfinished run, with the replica holding it ("" when none does).
  virtual std::vector<std::pair<RunRecord, std::string>> unfinished_runs() = 0;
  // A message to every other replica (delivered after the change it reports is committed),
  // and this replica's listening for them: on_message on the listener's thread, in the order
  // sent; on_resync after the listener's connection was made again (messages may have been
  // missed while it was down: whatever is cached must be read again).
  virtual void notify(const std::string& payload) = 0;
  virtual void listen(std::function<void(const std::string&)> on_message, std::function<void()> on_resync) = 0;
  virtual void stop_listening() = 0;
  // Whether this replica holds the run's lease now.
  virtual bool holds(std::int64_t run_id) = 0;
  // Whether the database answers now (for readiness).
  virtual bool reachable() = 0;
};

// How a daemon takes part in a cluster (PostgreSQL only): its name in leases and how long a
// lease lasts without a heartbeat.
struct ClusterOptions {
  std::string replica;
  double lease_seconds = 10;
};

// How a commit is made durable. `normal` (SQLite's synchronous=NORMAL in WAL mode): a commit
// survives the process being killed, not the machine losing power (the last commits before
// a power cut may be lost; the file stays sound). `full` (synchronous=FULL): it survives a
// power cut too, at an fsync per commit.
enum class Durability { normal, full };

// Opens or creates the store at a location and brings its schema up to date: a PostgreSQL
// database for a postgresql:// or postgres:// URI (storage/postgres_store.hpp; `password`,
// when not empty, is its password; durability is then the server's), otherwise a SQLite file
// path (or ":memory:"). Throws std::runtime_error with the reason when it cannot.
std::unique_ptr<Store> open_store(const std::string& location, Durability durability = Durability::normal,
                                  const std::string& password = "", const ClusterOptions& cluster = {});

}  // namespace sanrl::storage
