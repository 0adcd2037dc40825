#include "storage/postgres_store.hpp"

#include <poll.h>
#include <unistd.h>

#include <array>
#include <string_view>

namespace sanrl::storage {
namespace {

using nlohmann::json;

template <class T>
T parse_stored(std::optional<T> value, const char* column) {
  if (!value) throw std::runtime_error(std::string("storage: unexpected value in ") + column);
  return *value;
}

// The time as the SQLite store writes it: 2026-12-20T17:01:02.123Z.
#define SANRL_PG_NOW "to_char(now() AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"')"
// Leases are reckoned by the database's clock, the one clock every replica shares: seconds
// since the epoch.
#define SANRL_PG_EPOCH "extract(epoch from clock_timestamp())::double precision"
#define SANRL_PG_UNFINISHED "status IN ('queued', 'running')"

// Migration k brings the schema from version k to k + 1: the SQLite store's migrations in
// PostgreSQL's words (BIGINT for INTEGER, DOUBLE PRECISION for REAL, an identity column
// for the order SQLite keeps in rowid).
constexpr std::array<std::string_view, 6> k_migrations = {
    R"sql(
CREATE TABLE networks (
  name TEXT PRIMARY KEY,
  document TEXT NOT NULL,
  builtin INTEGER NOT NULL DEFAULT 0,
  seq BIGINT GENERATED ALWAYS AS IDENTITY,
  created_at TEXT NOT NULL DEFAULT )sql" SANRL_PG_NOW R"sql(
);
CREATE TABLE maps (
  name TEXT PRIMARY KEY,
  document TEXT NOT NULL,
  builtin INTEGER NOT NULL DEFAULT 0,
  seq BIGINT GENERATED ALWAYS AS IDENTITY,
  created_at TEXT NOT NULL DEFAULT )sql" SANRL_PG_NOW R"sql(
);
CREATE TABLE agents (
  id BIGINT PRIMARY KEY,
  name TEXT NOT NULL,
  network TEXT NOT NULL REFERENCES networks(name),
  learner TEXT NOT NULL,
  world TEXT NOT NULL,
  params TEXT NOT NULL,
  seed BIGINT NOT NULL,
  priorities TEXT NOT NULL,
  episodes BIGINT NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL DEFAULT )sql" SANRL_PG_NOW R"sql(
);
CREATE TABLE runs (
  id BIGINT PRIMARY KEY,
  agent_id BIGINT NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  mode TEXT NOT NULL,
  pace TEXT NOT NULL,
  episodes BIGINT NOT NULL,
  completed BIGINT NOT NULL DEFAULT 0,
  status TEXT NOT NULL,
  error TEXT NOT NULL DEFAULT '',
  created_at TEXT NOT NULL DEFAULT )sql" SANRL_PG_NOW R"sql(,
  finished_at TEXT NOT NULL DEFAULT ''
);
CREATE INDEX runs_by_agent ON runs(agent_id, id);
CREATE TABLE episodes (
  agent_id BIGINT NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  idx BIGINT NOT NULL,
  run_id BIGINT REFERENCES runs(id) ON DELETE SET NULL,
  mode TEXT NOT NULL,
  reward DOUBLE PRECISION NOT NULL,
  components TEXT NOT NULL,
  outcome TEXT NOT NULL,
  duration DOUBLE PRECISION NOT NULL,
  priorities TEXT NOT NULL,
  decisions BIGINT NOT NULL,
  wasted_decisions BIGINT NOT NULL,
  ticks BIGINT NOT NULL,
  PRIMARY KEY (agent_id, idx)
);
CREATE INDEX episodes_by_mode ON episodes(agent_id, mode, idx);
CREATE INDEX episodes_by_run ON episodes(run_id);
CREATE TABLE q_values (
  agent_id BIGINT NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  state TEXT NOT NULL,
  module TEXT NOT NULL,
  value DOUBLE PRECISION NOT NULL,
  PRIMARY KEY (agent_id, state, module)
);
)sql",
    // Per-goal values Q_g(s, x) (san-rl-vector): a goal column, '' for a learner's single Q.
    R"sql(
ALTER TABLE q_values ADD COLUMN goal TEXT NOT NULL DEFAULT '';
ALTER TABLE q_values DROP CONSTRAINT q_values_pkey;
ALTER TABLE q_values ADD PRIMARY KEY (agent_id, state, module, goal);
)sql",
    // Agent ids are never reused (as in the SQLite store: a deleted agent's id must not
    // address a newer agent).
    R"sql(
CREATE TABLE counters (
  name TEXT PRIMARY KEY,
  value BIGINT NOT NULL
);
INSERT INTO counters (name, value) VALUES ('agent_id', COALESCE((SELECT max(id) FROM agents), 0));
)sql",
    // Nor are run ids.
    R"sql(
INSERT INTO counters (name, value) VALUES ('run_id', COALESCE((SELECT max(id) FROM runs), 0));
)sql",
    // Runs leased by the replica executing them (owner, until lease_expires by the database's
    // clock), a cancel asked for through any replica, at most one unfinished run per agent
    // (held by the database, so two replicas cannot both start one), and the replicas with the
    // URL each serves at.
    R"sql(
ALTER TABLE runs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN lease_expires DOUBLE PRECISION NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
ALTER TABLE agents ADD COLUMN revision BIGINT NOT NULL DEFAULT 0;
UPDATE runs SET status = 'interrupted', finished_at = )sql" SANRL_PG_NOW R"sql(
  WHERE status IN ('queued', 'running')
    AND id NOT IN (SELECT max(id) FROM runs WHERE status IN ('queued', 'running') GROUP BY agent_id);
CREATE UNIQUE INDEX runs_one_unfinished ON runs(agent_id) WHERE status IN ('queued', 'running');
CREATE TABLE replicas (
  name TEXT PRIMARY KEY,
  url TEXT NOT NULL,
  seen_at DOUBLE PRECISION NOT NULL,
  lease DOUBLE PRECISION NOT NULL DEFAULT 10
);
)sql",
    // Linear values' weights, as in the SQLite store; seq keeps the features' order.
    R"sql(
CREATE TABLE value_weights (
  agent_id BIGINT NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  module TEXT NOT NULL,
  goal TEXT NOT NULL DEFAULT '',
  feature TEXT NOT NULL,
  weight DOUBLE PRECISION NOT NULL,
  seq BIGSERIAL,
  PRIMARY KEY (agent_id, module, goal, feature)
);
)sql",
};

// Held for the length of a migration's transaction: replicas starting together take turns.
constexpr const char* k_migration_lock = "SELECT pg_advisory_xact_lock(7275847502)";

std::string default_replica_name() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "sanrld");
  return std::string(host).append("-").append(std::to_string(getpid()));
}

// A notification's payload is at most 8000 bytes; a longer message says only what changed.
constexpr std::size_t k_max_payload = 7900;

}  // namespace

PostgresStore::PostgresStore(const std::string& uri, const std::string& password, ClusterOptions cluster)
    : conninfo_(uri), password_(password), uri_(redacted_uri(uri)), options_(std::move(cluster)),
      main_(uri, password, reconnected_at_), lease_(uri, password, reconnected_at_) {
  if (options_.replica.empty()) options_.replica = default_replica_name();
  if (!(options_.lease_seconds > 0)) options_.lease_seconds = 10;
  migrate();
}

PostgresStore::~PostgresStore() { stop_listening(); }

void PostgresStore::Link::ready() {
  if (!db.broken()) return;
  const auto now = std::chrono::steady_clock::now();
  const auto now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count();
  if (now < next_try && reconnected_at.load() <= failed_at) throw StoreUnavailable(last_error);
  try {
    db.reconnect_if_broken();
    backoff = std::chrono::milliseconds(50);
    reconnected_at.store(now_ns);
  } catch (const StoreUnavailable& e) {
    failed_at = now_ns;
    last_error = e.what();
    next_try = now + backoff;
    backoff = std::min(backoff * 2, std::chrono::milliseconds(2000));
    throw;
  }
}

template <class F>
auto PostgresStore::read(F&& f) {
  std::lock_guard lock(main_.mutex);
  for (int attempt = 0;; ++attempt) {
    main_.ready();
    try {
      return f(main_.db);
    } catch (const StoreUnavailable&) {
      if (attempt > 0 || !main_.db.broken()) throw;  // once more, on a new connection
    }
  }
}

template <class F>
auto PostgresStore::write(F&& f) {
  std::lock_guard lock(main_.mutex);
  for (int attempt = 0;; ++attempt) {
    main_.ready();
    const auto before = main_.db.succeeded();
    try {
      return f(main_.db);
    } catch (const StoreUnavailable&) {
      // Its first statement found the connection gone (the server dropped this session while
      // it was idle): nothing of the write reached the server, so it is tried once more on a
      // new connection. Once a statement has succeeded, whether the commit landed is unknown.
      if (attempt > 0 || !main_.db.broken() || main_.db.succeeded() != before) throw;
    }
  }
}

int PostgresStore::schema_version() {
  return read([](PgConnection& db) {
    const auto r = db.prepared("SELECT version FROM schema_version");
    return r.rows() ? static_cast<int>(r.int64(0, 0)) : 0;
  });
}

void PostgresStore::migrate() {
  auto& db = main_.db;
  for (;;) {
    PgTransaction tx(db);
    db.execute(k_migration_lock);
    db.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
    const auto r = db.execute("SELECT version FROM schema_version");
    if (r.rows() == 0) db.execute("INSERT INTO schema_version (version) VALUES (0)");
    const auto version = r.rows() ? static_cast<std::size_t>(r.int64(0, 0)) : 0;
    if (version >= k_migrations.size()) {
      tx.commit();  // the version table, if this made it
      return;
    }
    db.execute(k_migrations[version]);
    db.execute("UPDATE schema_version SET version = " + std::to_string(version + 1));
    tx.commit();
  }
}

namespace {
bool put_document(PgConnection& db, const char* table, const NamedDocument& doc) {
  // ON CONFLICT DO NOTHING: a name another replica put a moment ago is taken, not an error.
  const auto r = db.prepared(std::string("INSERT INTO ") + table +
                                 " (name, document, builtin) VALUES ($1, $2, $3) ON CONFLICT (name) DO NOTHING",
                             {doc.name, doc.document.dump(), std::int64_t{doc.builtin ? 1 : 0}});
  return r.affected() == 1;
}

std::vector<NamedDocument> documents(PgConnection& db, const char* table, const std::string* name) {
  const std::string sql = std::string("SELECT name, document, builtin FROM ") + table +
                          (name ? " WHERE name = $1" : " ORDER BY builtin DESC, seq");  // built-ins first, then as added
  const auto r = name ? db.prepared(sql, {*name}) : db.prepared(sql);
  std::vector<NamedDocument> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back({r.text(i, 0), json::parse(r.text(i, 1)), r.int64(i, 2) != 0});
  return out;
}

constexpr const char* k_agent_columns =
    "SELECT id, name, network, learner, world, params, seed, priorities, episodes, created_at, revision FROM agents";

AgentRecord read_agent(const PgResult& r, int i) {
  AgentRecord a;
  a.id = r.int64(i, 0);
  a.name = r.text(i, 1);
  a.network = r.text(i, 2);
  a.learner = r.text(i, 3);
  a.world = json::parse(r.text(i, 4));
  a.params = json::parse(r.text(i, 5));
  a.seed = static_cast<std::uint64_t>(r.int64(i, 6));
  a.priorities = json::parse(r.text(i, 7));
  a.episodes = r.int64(i, 8);
  a.created_at = r.text(i, 9);
  a.revision = r.int64(i, 10);
  return a;
}

EpisodeRecord read_episode(const PgResult& r, int i) {
  EpisodeRecord e;
  e.agent_id = r.int64(i, 0);
  e.index = r.int64(i, 1);
  if (!r.is_null(i, 2)) e.run_id = r.int64(i, 2);
  e.mode = parse_stored(run_mode_from_string(r.text(i, 3)), "episodes.mode");
  e.reward = r.real(i, 4);
  e.components = json::parse(r.text(i, 5));
  e.outcome = r.text(i, 6);
  e.duration = r.real(i, 7);
  e.priorities = json::parse(r.text(i, 8));
  e.decisions = r.int64(i, 9);
  e.wasted_decisions = r.int64(i, 10);
  e.ticks = r.int64(i, 11);
  return e;
}

constexpr const char* k_run_columns =
    "SELECT id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at FROM runs";

RunRecord read_run(const PgResult& r, int i) {
  RunRecord run;
  run.id = r.int64(i, 0);
  run.agent_id = r.int64(i, 1);
  run.mode = parse_stored(run_mode_from_string(r.text(i, 2)), "runs.mode");
  run.pace = parse_stored(pace_from_string(r.text(i, 3)), "runs.pace");
  run.episodes = r.int64(i, 4);
  run.completed = r.int64(i, 5);
  run.status = parse_stored(run_status_from_string(r.text(i, 6)), "runs.status");
  run.error = r.text(i, 7);
  run.created_at = r.text(i, 8);
  run.finished_at = r.text(i, 9);
  return run;
}
}  // namespace

namespace {
constexpr const char* k_notify = "SELECT pg_notify('sanrl', $1)";

std::string agent_message(const std::string& from, std::int64_t id) {
  return json{{"kind", "agent"}, {"from", from}, {"id", id}}.dump();
}
}  // namespace

bool PostgresStore::put_network(const NamedDocument& doc) {
  return write([&](PgConnection& db) { return put_document(db, "networks", doc); });
}
std::optional<NamedDocument> PostgresStore::network(const std::string& name) {
  return read([&](PgConnection& db) -> std::optional<NamedDocument> {
    auto d = documents(db, "networks", &name);
    if (d.empty()) return std::nullopt;
    return d.front();
  });
}
Store::Replaced PostgresStore::replace_network(const NamedDocument& doc) {
  return write([&](PgConnection& db) -> Replaced {
    PgTransaction tx(db);
    // The network's row locked first: an agent another replica is creating on it (whose
    // foreign key holds a share lock on the row) is committed, and seen below, before this
    // goes on; one created after waits for this commit.
    const auto found = db.prepared("SELECT builtin FROM networks WHERE name = $1 FOR UPDATE", {doc.name});
    if (found.rows() == 0) return {};
    if (found.int64(0, 0) != 0) return {Replaced::Outcome::builtin, 0};
    const auto user = db.prepared("SELECT id FROM agents WHERE network = $1 ORDER BY id LIMIT 1", {doc.name});
    if (user.rows() > 0) return {Replaced::Outcome::in_use, user.int64(0, 0)};
    db.prepared("UPDATE networks SET document = $1 WHERE name = $2", {doc.document.dump(), doc.name});
    // Every replica forgets the document it read (AgentHost::on_cluster_message).
    db.prepared(k_notify, {json{{"kind", "network"}, {"from", options_.replica}, {"name", doc.name}}.dump()});
    tx.commit();
    return {Replaced::Outcome::replaced, 0};
  });
}
std::vector<NamedDocument> PostgresStore::networks() {
  return read([](PgConnection& db) { return documents(db, "networks", nullptr); });
}
bool PostgresStore::put_map(const NamedDocument& doc) {
  return write([&](PgConnection& db) { return put_document(db, "maps", doc); });
}
std::optional<NamedDocument> PostgresStore::map(const std::string& name) {
  return read([&](PgConnection& db) -> std::optional<NamedDocument> {
    auto d = documents(db, "maps", &name);
    if (d.empty()) return std::nullopt;
    return d.front();
  });
}
std::vector<NamedDocument> PostgresStore::maps() {
  return read([](PgConnection& db) { return documents(db, "maps", nullptr); });
}

AgentRecord PostgresStore::create_agent(AgentRecord a) {
  return write([&](PgConnection& db) {
    PgTransaction tx(db);
    if (a.network_document) {
      // Shared-locked: a replace (FOR UPDATE) waits for this commit, and then sees the agent.
      const auto doc = db.prepared("SELECT document FROM networks WHERE name = $1 FOR SHARE", {a.network});
      if (doc.rows() == 1 && json::parse(doc.text(0, 0)) != *a.network_document)
        throw NetworkChanged("network \"" + a.network + "\" was replaced while the agent was being created");
    }
    const auto next = db.prepared("UPDATE counters SET value = value + 1 WHERE name = 'agent_id' RETURNING value");
    if (next.rows() != 1) throw PostgresError("", "storage: the agent id counter is missing");
    const auto id = next.int64(0, 0);
    const auto r = db.prepared(
        "INSERT INTO agents (id, name, network, learner, world, params, seed, priorities) "
        "VALUES ($1, $2, $3, $4, $5, $6, $7, $8) RETURNING id, name, network, learner, world, params, seed, "
        "priorities, episodes, created_at, revision",
        {id, a.name, a.network, a.learner, a.world.dump(), a.params.dump(), static_cast<std::int64_t>(a.seed),
         a.priorities.dump()});
    auto stored = read_agent(r, 0);
    db.prepared(k_notify, {agent_message(options_.replica, id)});
    tx.commit();
    return stored;
  });
}

std::optional<AgentRecord> PostgresStore::agent(std::int64_t id) {
  return read([&](PgConnection& db) -> std::optional<AgentRecord> {
    const auto r = db.prepared(std::string(k_agent_columns) + " WHERE id = $1", {id});
    if (r.rows() == 0) return std::nullopt;
    return read_agent(r, 0);
  });
}

std::vector<AgentRecord> PostgresStore::agents() {
  return read([](PgConnection& db) {
    const auto r = db.prepared(std::string(k_agent_columns) + " ORDER BY id");
    std::vector<AgentRecord> out;
    out.reserve(static_cast<std::size_t>(r.rows()));
    for (int i = 0; i < r.rows(); ++i) out.push_back(read_agent(r, i));
    return out;
  });
}

bool PostgresStore::delete_agent(std::int64_t id) {
  return write([&](PgConnection& db) {
    PgTransaction tx(db);
    // The agent's row locked first: a run another replica is creating for it (whose foreign
    // key holds a share lock on the row) is committed, and seen below, before this goes on.
    if (db.prepared("SELECT 1 FROM agents WHERE id = $1 FOR UPDATE", {id}).rows() == 0) return false;
    if (db.prepared("SELECT 1 FROM runs WHERE agent_id = $1 AND " SANRL_PG_UNFINISHED, {id}).rows() > 0)
      throw RunConflict("agent " + std::to_string(id) + " has an unfinished run");
    const bool deleted = db.prepared("DELETE FROM agents WHERE id = $1", {id}).affected() > 0;
    if (deleted) db.prepared(k_notify, {agent_message(options_.replica, id)});
    tx.commit();
    return deleted;
  });
}

Store::StoredPriorities PostgresStore::set_priorities(std::int64_t agent_id, const json& changed) {
  StoredPriorities merged;
  priority_commits_.commit({agent_id, changed.dump(), &merged}, [&](const std::vector<const PriorityChange*>& batch) {
    write([&](PgConnection& db) {
      PgTransaction tx(db);
      for (const auto* p : batch) {
        // Merged by the database: two replicas changing different goals at once both hold.
        const auto r = db.prepared(
            "UPDATE agents SET priorities = (priorities::jsonb || $1::jsonb)::text, revision = revision + 1 "
            "WHERE id = $2 RETURNING priorities, revision",
            {p->text, p->agent});
        *p->merged = r.rows() ? StoredPriorities{json::parse(r.text(0, 0)), r.int64(0, 1)} : StoredPriorities{};
        // The priorities themselves travel with the message, so the replica running the agent
        // needs no read before its next decision uses them.
        json message = {{"kind", "agent"}, {"from", options_.replica}, {"id", p->agent}, {"revision", p->merged->revision}};
        message["priorities"] = p->merged->priorities;
        auto text = message.dump();
        if (text.size() > k_max_payload) text = agent_message(options_.replica, p->agent);
        db.prepared(k_notify, {text});
      }
      tx.commit();
    });
  });
  return merged;
}

std::int64_t PostgresStore::set_world(std::int64_t agent_id, const json& world) {
  return write([&](PgConnection& db) {
    PgTransaction tx(db);
    const auto r = db.prepared("UPDATE agents SET world = $1, revision = revision + 1 WHERE id = $2 RETURNING revision",
                               {world.dump(), agent_id});
    db.prepared(k_notify, {agent_message(options_.replica, agent_id)});
    tx.commit();
    return r.rows() ? r.int64(0, 0) : std::int64_t{0};
  });
}

std::vector<QValueRecord> PostgresStore::q_values(std::int64_t agent_id) {
  return read([&](PgConnection& db) {
    // COLLATE "C": the order SQLite's byte comparison gives, whatever the database's locale.
    // One statement, so that the values and the weights are of the same episode (another
    // replica may commit one between two); the weights after the values, in features' order.
    const auto r = db.prepared(
        "SELECT state, module, value, goal, feature FROM ("
        "SELECT state, module, value, goal, '' AS feature, 0 AS part, 0::BIGINT AS seq FROM q_values WHERE agent_id = $1 "
        "UNION ALL SELECT '', module, weight, goal, feature, 1, seq FROM value_weights WHERE agent_id = $1) AS v "
        "ORDER BY part, state COLLATE \"C\", module COLLATE \"C\", goal COLLATE \"C\", seq",
        {agent_id});
    std::vector<QValueRecord> out;
    out.reserve(static_cast<std::size_t>(r.rows()));
    for (int i = 0; i < r.rows(); ++i) out.push_back({r.text(i, 0), r.text(i, 1), r.real(i, 2), r.text(i, 3), r.text(i, 4)});
    return out;
  });
}

void PostgresStore::record_episode(const EpisodeRecord& e, const std::vector<QValueRecord>& changed) {
  write([&](PgConnection& db) {
    PgTransaction tx(db);
    write_episode(e, changed);
    tx.commit();
  });
}

void PostgresStore::record_episodes(std::span<const EpisodeWrite> episodes) {
  write([&](PgConnection& db) {
    PgTransaction tx(db);
    for (const auto& w : episodes) write_episode(w.episode, w.changed);
    tx.commit();
  });
}

void PostgresStore::write_episode(const EpisodeRecord& e, const std::vector<QValueRecord>& changed) {
  auto& db = main_.db;
  // The run's progress first: it is the lease's check, and a replica that lost the lease
  // writes nothing of the episode.
  if (e.run_id &&
      db.prepared("UPDATE runs SET completed = completed + 1 WHERE id = $1 AND owner = $2", {*e.run_id, options_.replica})
              .affected() != 1)
    throw LeaseLost("run " + std::to_string(*e.run_id) + " is no longer this replica's (" + options_.replica +
                    "): another one took it over");
  db.prepared(
      "INSERT INTO episodes (agent_id, idx, run_id, mode, reward, components, outcome, duration, priorities, "
      "decisions, wasted_decisions, ticks) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12)",
      {e.agent_id, e.index, e.run_id ? PgParam(*e.run_id) : PgParam(std::nullopt), to_string(e.mode), e.reward,
       e.components.dump(), e.outcome, e.duration, e.priorities.dump(), e.decisions, e.wasted_decisions, e.ticks});
  for (const auto& q : changed) {
    if (q.feature.empty())
      db.prepared(
          "INSERT INTO q_values (agent_id, state, module, goal, value) VALUES ($1, $2, $3, $4, $5) "
          "ON CONFLICT (agent_id, state, module, goal) DO UPDATE SET value = excluded.value",
          {e.agent_id, q.state, q.module, q.goal, q.value});
    else
      db.prepared(
          "INSERT INTO value_weights (agent_id, module, goal, feature, weight) VALUES ($1, $2, $3, $4, $5) "
          "ON CONFLICT (agent_id, module, goal, feature) DO UPDATE SET weight = excluded.weight",
          {e.agent_id, q.module, q.goal, q.feature, q.value});
  }
  db.prepared("UPDATE agents SET episodes = $1 WHERE id = $2", {e.index + 1, e.agent_id});
}

std::vector<EpisodeRecord> PostgresStore::episodes(std::int64_t agent_id, std::optional<RunMode> mode,
                                                   std::int64_t offset, std::int64_t limit) {
  return read([&](PgConnection& db) {
    const std::string columns =
        "SELECT agent_id, idx, run_id, mode, reward, components, outcome, duration, priorities, decisions, "
        "wasted_decisions, ticks FROM episodes WHERE agent_id = $1";
    // A negative limit is SQLite's "no limit"; PostgreSQL's is NULL.
    const PgParam lim = limit < 0 ? PgParam(std::nullopt) : PgParam(limit);
    const auto r = mode ? db.prepared(columns + " AND mode = $2 ORDER BY idx LIMIT $3 OFFSET $4",
                                      {agent_id, to_string(*mode), lim, offset})
                        : db.prepared(columns + " ORDER BY idx LIMIT $2 OFFSET $3", {agent_id, lim, offset});
    std::vector<EpisodeRecord> out;
    out.reserve(static_cast<std::size_t>(r.rows()));
    for (int i = 0; i < r.rows(); ++i) out.push_back(read_episode(r, i));
    return out;
  });
}

std::int64_t PostgresStore::episode_count(std::int64_t agent_id, std::optional<RunMode> mode) {
  return read([&](PgConnection& db) {
    const auto r = mode ? db.prepared("SELECT COUNT(*) FROM episodes WHERE agent_id = $1 AND mode = $2",
                                      {agent_id, to_string(*mode)})
                        : db.prepared("SELECT COUNT(*) FROM episodes WHERE agent_id = $1", {agent_id});
    return r.int64(0, 0);
  });
}

void PostgresStore::notify_run(PgConnection& db, std::int64_t run_id) {
  // Built by the database from the row as this transaction leaves it.
  db.prepared(
      "SELECT pg_notify('sanrl', json_build_object('kind', 'run', 'from', $2::text, 'owner', owner, "
      "'agent_episodes', (SELECT episodes FROM agents WHERE agents.id = runs.agent_id), "
      "'run', json_build_object('id', id, 'agent_id', agent_id, 'mode', mode, 'pace', pace, 'episodes', episodes, "
      "'completed', completed, 'status', status, 'error', left(error, 2000), 'created_at', created_at, "
      "'finished_at', finished_at))::text) FROM runs WHERE id = $1",
      {run_id, options_.replica});
}

RunRecord PostgresStore::create_run(RunRecord run) {
  return write([&](PgConnection& db) {
    PgTransaction tx(db);
    const auto next = db.prepared("UPDATE counters SET value = value + 1 WHERE name = 'run_id' RETURNING value");
    if (next.rows() != 1) throw PostgresError("", "storage: the run id counter is missing");
    const auto id = next.int64(0, 0);
    try {
      const auto r = db.prepared(
          "INSERT INTO runs (id, agent_id, mode, pace, episodes, status, owner, lease_expires) "
          "VALUES ($1, $2, $3, $4, $5, $6, $7, " SANRL_PG_EPOCH " + $8) "
          "RETURNING id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at",
          {id, run.agent_id, to_string(run.mode), to_string(run.pace), run.episodes, to_string(run.status),
           options_.replica, options_.lease_seconds});
      auto stored = read_run(r, 0);
      notify_run(db, id);
      tx.commit();
      return stored;
    } catch (const PostgresError& e) {
      if (e.sqlstate() == "23505")
        throw RunConflict("agent " + std::to_string(run.agent_id) + " has an unfinished run");
      if (e.sqlstate() == "23503") throw NoSuchAgent("no agent " + std::to_string(run.agent_id));
      throw;
    }
  });
}

std::optional<RunRecord> PostgresStore::run(std::int64_t agent_id, std::int64_t run_id) {
  return read([&](PgConnection& db) -> std::optional<RunRecord> {
    const auto r = db.prepared(std::string(k_run_columns) + " WHERE id = $1 AND agent_id = $2", {run_id, agent_id});
    if (r.rows() == 0) return std::nullopt;
    return read_run(r, 0);
  });
}

std::vector<RunRecord> PostgresStore::runs(std::int64_t agent_id, std::int64_t offset, std::int64_t limit) {
  return read([&](PgConnection& db) {
    const PgParam lim = limit < 0 ? PgParam(std::nullopt) : PgParam(limit);
    const auto r = db.prepared(std::string(k_run_columns) + " WHERE agent_id = $1 ORDER BY id DESC LIMIT $2 OFFSET $3",
                               {agent_id, lim, offset});
    std::vector<RunRecord> out;
    for (int i = 0; i < r.rows(); ++i) out.push_back(read_run(r, i));
    return out;
  });
}

std::int64_t PostgresStore::run_count(std::int64_t agent_id) {
  return read([&](PgConnection& db) {
    return db.prepared("SELECT COUNT(*) FROM runs WHERE agent_id = $1", {agent_id}).int64(0, 0);
  });
}

void PostgresStore::set_run_status(std::int64_t run_id, RunStatus status, const std::string& error) {
  write([&](PgConnection& db) {
    PgTransaction tx(db);
    // Only by the replica holding the lease.
    const auto r = is_final(status)
                       ? db.prepared("UPDATE runs SET status = $1, error = $2, finished_at = " SANRL_PG_NOW
                                     " WHERE id = $3 AND owner = $4",
                                     {to_string(status), error, run_id, options_.replica})
                       : db.prepared("UPDATE runs SET status = $1, error = $2 WHERE id = $3 AND owner = $4",
                                     {to_string(status), error, run_id, options_.replica});
    if (r.affected() != 1)
      throw LeaseLost("run " + std::to_string(run_id) + " is no longer this replica's (" + options_.replica + ")");
    notify_run(db, run_id);
    tx.commit();
  });
}

int PostgresStore::interrupt_unfinished_runs() {
  return write([&](PgConnection& db) {
    PgTransaction tx(db);
    const auto r = db.prepared("UPDATE runs SET status = 'interrupted', finished_at = " SANRL_PG_NOW
                               " WHERE " SANRL_PG_UNFINISHED " AND (owner = $1 OR lease_expires < " SANRL_PG_EPOCH
                               ") RETURNING id",
                               {options_.replica});
    for (int i = 0; i < r.rows(); ++i) notify_run(db, r.int64(i, 0));
    tx.commit();
    return r.rows();
  });
}

void PostgresStore::request_cancel(std::int64_t run_id) {
  write([&](PgConnection& db) {
    PgTransaction tx(db);
    const auto r = db.prepared("UPDATE runs SET cancel_requested = 1 WHERE id = $1 AND " SANRL_PG_UNFINISHED
                               " RETURNING agent_id",
                               {run_id});
    if (r.rows() == 1)
      db.prepared(k_notify,
                  {json{{"kind", "cancel"}, {"from", options_.replica}, {"agent", r.int64(0, 0)}, {"run", run_id}}.dump()});
    tx.commit();
  });
}

std::string PostgresStore::integrity_check() {
  // PostgreSQL checks its own pages (and has no PRAGMA integrity_check). What is checked here
  // is what the store relies on: the schema at the version this build knows, and the counters
  // ahead of every id handed out.
  return read([](PgConnection& db) -> std::string {
    const auto v = db.prepared("SELECT version FROM schema_version");
    if (v.rows() != 1 || v.int64(0, 0) != static_cast<std::int64_t>(k_migrations.size()))
      return "schema version is not " + std::to_string(k_migrations.size());
    const auto c = db.prepared(
        "SELECT (SELECT value FROM counters WHERE name = 'agent_id') >= COALESCE((SELECT max(id) FROM agents), 0) AND "
        "(SELECT value FROM counters WHERE name = 'run_id') >= COALESCE((SELECT max(id) FROM runs), 0)");
    if (c.rows() != 1 || c.text(0, 0) != "t") return "an id counter is behind the ids stored";
    return "ok";
  });
}

// ---- the cluster: on the lease connection ----

std::vector<std::int64_t> PostgresStore::renew(const std::string& url) {
  return on_lease([&](PgConnection& db) {
    db.prepared("INSERT INTO replicas (name, url, seen_at, lease) VALUES ($1, $2, " SANRL_PG_EPOCH
                ", $3) ON CONFLICT (name) DO UPDATE SET url = excluded.url, seen_at = excluded.seen_at, lease = excluded.lease",
                {options_.replica, url, options_.lease_seconds});
    const auto r = db.prepared("UPDATE runs SET lease_expires = " SANRL_PG_EPOCH " + $2 WHERE owner = $1 AND "
                               SANRL_PG_UNFINISHED " RETURNING id",
                               {options_.replica, options_.lease_seconds});
    std::vector<std::int64_t> held;
    for (int i = 0; i < r.rows(); ++i) held.push_back(r.int64(i, 0));
    return held;
  });
}

std::vector<Cluster::Claimed> PostgresStore::claim_runs(int limit) {
  return on_lease([&](PgConnection& db) {
    PgTransaction tx(db);
    // SKIP LOCKED: replicas claiming at once each get other runs, none waits for another.
    const auto r = db.prepared(
        "UPDATE runs SET owner = $1, lease_expires = " SANRL_PG_EPOCH " + $2 WHERE id IN (SELECT id FROM runs WHERE "
        SANRL_PG_UNFINISHED " AND lease_expires < " SANRL_PG_EPOCH " AND owner <> $1 ORDER BY id LIMIT $3 FOR UPDATE SKIP LOCKED) "
        "RETURNING id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at, "
        "cancel_requested",
        {options_.replica, options_.lease_seconds, std::int64_t{limit}});
    std::vector<Claimed> out;
    for (int i = 0; i < r.rows(); ++i) {
      out.push_back({read_run(r, i), r.int64(i, 10) != 0});
      notify_run(db, out.back().run.id);
    }
    tx.commit();
    return out;
  });
}

void PostgresStore::release_runs(const std::vector<std::int64_t>& run_ids) {
  if (run_ids.empty()) return;
  on_lease([&](PgConnection& db) {
    PgTransaction tx(db);
    for (const auto id : run_ids) {
      if (db.prepared("UPDATE runs SET status = 'queued', owner = '', lease_expires = 0 WHERE id = $1 AND owner = $2 "
                      "AND " SANRL_PG_UNFINISHED,
                      {id, options_.replica})
              .affected() == 1)
        notify_run(db, id);
    }
    tx.commit();
  });
}

void PostgresStore::release_own_runs() {
  const auto started = std::chrono::steady_clock::now();
  const auto lease = std::chrono::duration<double>(options_.lease_seconds);
  for (;;) {
    std::optional<double> age;
    double its_lease = 0;  // the live one's own: it renews three times in it
    on_lease([&](PgConnection& db) {
      const auto r = db.prepared("SELECT " SANRL_PG_EPOCH " - seen_at, lease FROM replicas WHERE name = $1",
                                 {options_.replica});
      if (r.rows() == 1) {
        age = r.real(0, 0);
        its_lease = r.real(0, 1);
      }
    });
    if (!age || *age > its_lease) break;
    if (std::chrono::steady_clock::now() - started > 2 * std::max(lease, std::chrono::duration<double>(its_lease)))
      throw PostgresError("55P03", "--replica " + options_.replica +
                                       ": a live replica has this name (its last heartbeat was " + std::to_string(*age) +
                                       " s ago); give each replica its own");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  on_lease([&](PgConnection& db) {
    PgTransaction tx(db);
    const auto r = db.prepared("UPDATE runs SET status = 'queued', owner = '', lease_expires = 0 WHERE owner = $1 AND "
                               SANRL_PG_UNFINISHED " RETURNING id",
                               {options_.replica});
    for (int i = 0; i < r.rows(); ++i) notify_run(db, r.int64(i, 0));
    tx.commit();
  });
}

void PostgresStore::leave() {
  on_lease([&](PgConnection& db) { db.prepared("DELETE FROM replicas WHERE name = $1", {options_.replica}); });
}

std::optional<Cluster::Owner> PostgresStore::owner_of(std::int64_t run_id) {
  return on_lease([&](PgConnection& db) -> std::optional<Owner> {
    const auto r = db.prepared(
        "SELECT r.owner, p.url FROM runs r JOIN replicas p ON p.name = r.owner WHERE r.id = $1 AND r.owner <> $2 AND "
        "r.lease_expires > " SANRL_PG_EPOCH " AND r." SANRL_PG_UNFINISHED,
        {run_id, options_.replica});
    if (r.rows() == 0) return std::nullopt;
    return Owner{r.text(0, 0), r.text(0, 1)};
  });
}

std::vector<std::pair<RunRecord, std::string>> PostgresStore::unfinished_runs() {
  return on_lease([&](PgConnection& db) {
    const auto r = db.prepared(
        "SELECT id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at, owner FROM runs "
        "WHERE " SANRL_PG_UNFINISHED " ORDER BY id");
    std::vector<std::pair<RunRecord, std::string>> out;
    for (int i = 0; i < r.rows(); ++i) out.emplace_back(read_run(r, i), r.text(i, 10));
    return out;
  });
}

void PostgresStore::notify(const std::string& payload) {
  on_lease([&](PgConnection& db) { db.prepared(k_notify, {payload}); });
}

bool PostgresStore::holds(std::int64_t run_id) {
  return on_lease([&](PgConnection& db) {
    return db.prepared("SELECT 1 FROM runs WHERE id = $1 AND owner = $2", {run_id, options_.replica}).rows() == 1;
  });
}

bool PostgresStore::reachable() {
  std::lock_guard lock(lease_.mutex);
  // Twice: a session the server ended while it was idle is found broken by the first try, and
  // a new one made by the second.
  for (int attempt = 0; attempt < 2; ++attempt) {
    try {
      lease_.ready();
      lease_.db.prepared("SELECT 1");
      return true;
    } catch (const std::exception&) {
      if (!lease_.db.broken()) return false;
    }
  }
  return false;
}

void PostgresStore::listen(std::function<void(const std::string&)> on_message, std::function<void()> on_resync) {
  stop_listening_ = false;
  // The first LISTEN before this returns: what the caller reads next cannot miss a change
  // committed after it (a failure here is the thread's to retry, and it then asks for a resync).
  std::unique_ptr<PgConnection> first;
  try {
    first = std::make_unique<PgConnection>(conninfo_, password_);
    first->execute("LISTEN sanrl");
  } catch (const std::exception&) {
    first.reset();
  }
  listener_ = std::thread([this, conn = std::move(first), on_message = std::move(on_message),
                           on_resync = std::move(on_resync)]() mutable {
    auto backoff = std::chrono::milliseconds(50);
    bool missed = !conn;  // the listener was down since the host started listening
    while (!stop_listening_) {
      try {
        if (!conn) {
          conn = std::make_unique<PgConnection>(conninfo_, password_);
          conn->execute("LISTEN sanrl");
          backoff = std::chrono::milliseconds(50);
          // Messages sent while it was away are lost: the host reads again what it keeps.
          if (std::exchange(missed, false)) on_resync();
        }
        pollfd p{conn->socket(), POLLIN, 0};
        (void)::poll(&p, 1, 100);  // wakes at least 10 times a second to see a stop
        const bool alive = conn->consume_input();
        for (const auto& n : conn->notifications()) {
          try {
            on_message(n);
          } catch (const std::exception&) {  // one message the host could not act on: the next ones still
          }
        }
        if (!alive) {
          conn.reset();
          missed = true;
        }
      } catch (const std::exception&) {
        conn.reset();
        missed = true;
        for (auto waited = std::chrono::milliseconds(0); waited < backoff && !stop_listening_;
             waited += std::chrono::milliseconds(50))
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        backoff = std::min(backoff * 2, std::chrono::milliseconds(2000));
      }
    }
  });
}

void PostgresStore::stop_listening() {
  stop_listening_ = true;
  if (listener_.joinable()) listener_.join();
}

}  // namespace sanrl::storage
