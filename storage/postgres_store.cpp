#include "storage/postgres_store.hpp"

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

// Migration k brings the schema from version k to k + 1: the SQLite store's migrations in
// PostgreSQL's words (BIGINT for INTEGER, DOUBLE PRECISION for REAL, an identity column
// for the order SQLite keeps in rowid).
constexpr std::array<std::string_view, 4> k_migrations = {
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
};

// Held for the length of a migration's transaction: replicas starting together take turns.
constexpr const char* k_migration_lock = "SELECT pg_advisory_xact_lock(7275847502)";
// Held by the daemon's store for as long as its session lasts.
constexpr const char* k_database_lock = "SELECT pg_try_advisory_lock(7275847501)";

}  // namespace

PostgresStore::PostgresStore(const std::string& uri, const std::string& password)
    : db_(uri, password), uri_(redacted_uri(uri)) {
  take_database();
  migrate();
}

// One daemon per database until replicas share runs through leases: a session advisory lock
// on the store's own connection, which the server drops with the session (a killed daemon's
// too). So a connection lost is the lock lost: ready() takes it again after reconnecting.
void PostgresStore::take_database() {
  if (db_.execute(k_database_lock).text(0, 0) != "t")
    throw PostgresError("55P03", "PostgreSQL at " + uri_ + ": the database is in use by another sanrld");
}

void PostgresStore::ready() {
  if (!lost_.empty()) throw PostgresError("55P03", lost_);
  if (!db_.reconnect_if_broken()) return;
  // Another daemon may have taken the database while this one was away: then this one must
  // not write to it again, ever.
  try {
    take_database();
  } catch (const PostgresError& e) {
    lost_ = std::string(e.what()) + " (it took the database while this one's connection was down; restart this one)";
    throw PostgresError("55P03", lost_);
  }
}

int PostgresStore::schema_version() {
  std::lock_guard lock(mutex_);
  ready();
  const auto r = db_.prepared("SELECT version FROM schema_version");
  return r.rows() ? static_cast<int>(r.int64(0, 0)) : 0;
}

void PostgresStore::migrate() {
  for (;;) {
    PgTransaction tx(db_);
    db_.execute(k_migration_lock);
    db_.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL)");
    const auto r = db_.execute("SELECT version FROM schema_version");
    if (r.rows() == 0) db_.execute("INSERT INTO schema_version (version) VALUES (0)");
    const auto version = r.rows() ? static_cast<std::size_t>(r.int64(0, 0)) : 0;
    if (version >= k_migrations.size()) {
      tx.commit();  // the version table, if this made it
      return;
    }
    db_.execute(k_migrations[version]);
    db_.execute("UPDATE schema_version SET version = " + std::to_string(version + 1));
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
    "SELECT id, name, network, learner, world, params, seed, priorities, episodes, created_at FROM agents";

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

bool PostgresStore::put_network(const NamedDocument& doc) {
  std::lock_guard lock(mutex_);
  ready();
  return put_document(db_, "networks", doc);
}
std::optional<NamedDocument> PostgresStore::network(const std::string& name) {
  std::lock_guard lock(mutex_);
  ready();
  auto d = documents(db_, "networks", &name);
  if (d.empty()) return std::nullopt;
  return d.front();
}
std::vector<NamedDocument> PostgresStore::networks() {
  std::lock_guard lock(mutex_);
  ready();
  return documents(db_, "networks", nullptr);
}
bool PostgresStore::put_map(const NamedDocument& doc) {
  std::lock_guard lock(mutex_);
  ready();
  return put_document(db_, "maps", doc);
}
std::optional<NamedDocument> PostgresStore::map(const std::string& name) {
  std::lock_guard lock(mutex_);
  ready();
  auto d = documents(db_, "maps", &name);
  if (d.empty()) return std::nullopt;
  return d.front();
}
std::vector<NamedDocument> PostgresStore::maps() {
  std::lock_guard lock(mutex_);
  ready();
  return documents(db_, "maps", nullptr);
}

AgentRecord PostgresStore::create_agent(AgentRecord a) {
  std::lock_guard lock(mutex_);
  ready();
  PgTransaction tx(db_);
  const auto next = db_.prepared("UPDATE counters SET value = value + 1 WHERE name = 'agent_id' RETURNING value");
  if (next.rows() != 1) throw PostgresError("", "storage: the agent id counter is missing");
  const auto id = next.int64(0, 0);
  const auto r = db_.prepared(
      "INSERT INTO agents (id, name, network, learner, world, params, seed, priorities) "
      "VALUES ($1, $2, $3, $4, $5, $6, $7, $8) RETURNING id, name, network, learner, world, params, seed, priorities, "
      "episodes, created_at",
      {id, a.name, a.network, a.learner, a.world.dump(), a.params.dump(), static_cast<std::int64_t>(a.seed),
       a.priorities.dump()});
  auto stored = read_agent(r, 0);
  tx.commit();
  return stored;
}

std::optional<AgentRecord> PostgresStore::agent(std::int64_t id) {
  std::lock_guard lock(mutex_);
  ready();
  const auto r = db_.prepared(std::string(k_agent_columns) + " WHERE id = $1", {id});
  if (r.rows() == 0) return std::nullopt;
  return read_agent(r, 0);
}

std::vector<AgentRecord> PostgresStore::agents() {
  std::lock_guard lock(mutex_);
  ready();
  const auto r = db_.prepared(std::string(k_agent_columns) + " ORDER BY id");
  std::vector<AgentRecord> out;
  out.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_agent(r, i));
  return out;
}

bool PostgresStore::delete_agent(std::int64_t id) {
  std::lock_guard lock(mutex_);
  ready();
  return db_.prepared("DELETE FROM agents WHERE id = $1", {id}).affected() > 0;
}

void PostgresStore::set_priorities(std::int64_t agent_id, const json& priorities) {
  priority_commits_.commit({agent_id, priorities.dump()}, [&](const std::vector<const PriorityChange*>& batch) {
    std::lock_guard lock(mutex_);
    ready();
    PgTransaction tx(db_);
    for (const auto* p : batch) db_.prepared("UPDATE agents SET priorities = $1 WHERE id = $2", {p->text, p->agent});
    tx.commit();
  });
}

void PostgresStore::set_world(std::int64_t agent_id, const json& world) {
  std::lock_guard lock(mutex_);
  ready();
  db_.prepared("UPDATE agents SET world = $1 WHERE id = $2", {world.dump(), agent_id});
}

std::vector<QValueRecord> PostgresStore::q_values(std::int64_t agent_id) {
  std::lock_guard lock(mutex_);
  ready();
  // COLLATE "C": the order SQLite's byte comparison gives, whatever the database's locale.
  const auto r = db_.prepared(
      "SELECT state, module, value, goal FROM q_values WHERE agent_id = $1 "
      "ORDER BY state COLLATE \"C\", module COLLATE \"C\", goal COLLATE \"C\"",
      {agent_id});
  std::vector<QValueRecord> out;
  out.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) out.push_back({r.text(i, 0), r.text(i, 1), r.real(i, 2), r.text(i, 3)});
  return out;
}

void PostgresStore::record_episode(const EpisodeRecord& e, const std::vector<QValueRecord>& changed) {
  std::lock_guard lock(mutex_);
  ready();
  PgTransaction tx(db_);
  write_episode(e, changed);
  tx.commit();
}

void PostgresStore::record_episodes(std::span<const EpisodeWrite> episodes) {
  std::lock_guard lock(mutex_);
  ready();
  PgTransaction tx(db_);
  for (const auto& w : episodes) write_episode(w.episode, w.changed);
  tx.commit();
}

void PostgresStore::write_episode(const EpisodeRecord& e, const std::vector<QValueRecord>& changed) {
  db_.prepared(
      "INSERT INTO episodes (agent_id, idx, run_id, mode, reward, components, outcome, duration, priorities, "
      "decisions, wasted_decisions, ticks) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12)",
      {e.agent_id, e.index, e.run_id ? PgParam(*e.run_id) : PgParam(std::nullopt), to_string(e.mode), e.reward,
       e.components.dump(), e.outcome, e.duration, e.priorities.dump(), e.decisions, e.wasted_decisions, e.ticks});
  for (const auto& q : changed)
    db_.prepared(
        "INSERT INTO q_values (agent_id, state, module, goal, value) VALUES ($1, $2, $3, $4, $5) "
        "ON CONFLICT (agent_id, state, module, goal) DO UPDATE SET value = excluded.value",
        {e.agent_id, q.state, q.module, q.goal, q.value});
  db_.prepared("UPDATE agents SET episodes = $1 WHERE id = $2", {e.index + 1, e.agent_id});
  if (e.run_id) db_.prepared("UPDATE runs SET completed = completed + 1 WHERE id = $1", {*e.run_id});
}

std::vector<EpisodeRecord> PostgresStore::episodes(std::int64_t agent_id, std::optional<RunMode> mode,
                                                   std::int64_t offset, std::int64_t limit) {
  std::lock_guard lock(mutex_);
  ready();
  const std::string columns =
      "SELECT agent_id, idx, run_id, mode, reward, components, outcome, duration, priorities, decisions, "
      "wasted_decisions, ticks FROM episodes WHERE agent_id = $1";
  // A negative limit is SQLite's "no limit"; PostgreSQL's is NULL.
  const PgParam lim = limit < 0 ? PgParam(std::nullopt) : PgParam(limit);
  const auto r = mode ? db_.prepared(columns + " AND mode = $2 ORDER BY idx LIMIT $3 OFFSET $4",
                                     {agent_id, to_string(*mode), lim, offset})
                      : db_.prepared(columns + " ORDER BY idx LIMIT $2 OFFSET $3", {agent_id, lim, offset});
  std::vector<EpisodeRecord> out;
  out.reserve(static_cast<std::size_t>(r.rows()));
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_episode(r, i));
  return out;
}

std::int64_t PostgresStore::episode_count(std::int64_t agent_id, std::optional<RunMode> mode) {
  std::lock_guard lock(mutex_);
  ready();
  const auto r = mode ? db_.prepared("SELECT COUNT(*) FROM episodes WHERE agent_id = $1 AND mode = $2",
                                     {agent_id, to_string(*mode)})
                      : db_.prepared("SELECT COUNT(*) FROM episodes WHERE agent_id = $1", {agent_id});
  return r.int64(0, 0);
}

RunRecord PostgresStore::create_run(RunRecord run) {
  std::lock_guard lock(mutex_);
  ready();
  PgTransaction tx(db_);
  const auto next = db_.prepared("UPDATE counters SET value = value + 1 WHERE name = 'run_id' RETURNING value");
  if (next.rows() != 1) throw PostgresError("", "storage: the run id counter is missing");
  const auto id = next.int64(0, 0);
  const auto r = db_.prepared(
      "INSERT INTO runs (id, agent_id, mode, pace, episodes, status) VALUES ($1, $2, $3, $4, $5, $6) "
      "RETURNING id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at",
      {id, run.agent_id, to_string(run.mode), to_string(run.pace), run.episodes, to_string(run.status)});
  auto stored = read_run(r, 0);
  tx.commit();
  return stored;
}

std::optional<RunRecord> PostgresStore::run(std::int64_t agent_id, std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  ready();
  const auto r = db_.prepared(std::string(k_run_columns) + " WHERE id = $1 AND agent_id = $2", {run_id, agent_id});
  if (r.rows() == 0) return std::nullopt;
  return read_run(r, 0);
}

std::vector<RunRecord> PostgresStore::runs(std::int64_t agent_id, std::int64_t offset, std::int64_t limit) {
  std::lock_guard lock(mutex_);
  ready();
  const PgParam lim = limit < 0 ? PgParam(std::nullopt) : PgParam(limit);
  const auto r = db_.prepared(std::string(k_run_columns) + " WHERE agent_id = $1 ORDER BY id DESC LIMIT $2 OFFSET $3",
                              {agent_id, lim, offset});
  std::vector<RunRecord> out;
  for (int i = 0; i < r.rows(); ++i) out.push_back(read_run(r, i));
  return out;
}

std::int64_t PostgresStore::run_count(std::int64_t agent_id) {
  std::lock_guard lock(mutex_);
  ready();
  return db_.prepared("SELECT COUNT(*) FROM runs WHERE agent_id = $1", {agent_id}).int64(0, 0);
}

void PostgresStore::set_run_status(std::int64_t run_id, RunStatus status, const std::string& error) {
  std::lock_guard lock(mutex_);
  ready();
  if (is_final(status)) {
    db_.prepared("UPDATE runs SET status = $1, error = $2, finished_at = " SANRL_PG_NOW " WHERE id = $3",
                 {to_string(status), error, run_id});
  } else {
    db_.prepared("UPDATE runs SET status = $1, error = $2 WHERE id = $3", {to_string(status), error, run_id});
  }
}

int PostgresStore::interrupt_unfinished_runs() {
  std::lock_guard lock(mutex_);
  ready();
  const auto r = db_.prepared("UPDATE runs SET status = 'interrupted', finished_at = " SANRL_PG_NOW
                              " WHERE status IN ('queued', 'running')");
  return static_cast<int>(r.affected());
}

std::string PostgresStore::integrity_check() {
  // PostgreSQL checks its own pages (and has no PRAGMA integrity_check). What is checked here
  // is what the store relies on: the schema at the version this build knows, and the counters
  // ahead of every id handed out.
  std::lock_guard lock(mutex_);
  ready();
  const auto v = db_.prepared("SELECT version FROM schema_version");
  if (v.rows() != 1 || v.int64(0, 0) != static_cast<std::int64_t>(k_migrations.size()))
    return "schema version is not " + std::to_string(k_migrations.size());
  const auto c = db_.prepared(
      "SELECT (SELECT value FROM counters WHERE name = 'agent_id') >= COALESCE((SELECT max(id) FROM agents), 0) AND "
      "(SELECT value FROM counters WHERE name = 'run_id') >= COALESCE((SELECT max(id) FROM runs), 0)");
  if (c.rows() != 1 || c.text(0, 0) != "t") return "an id counter is behind the ids stored";
  return "ok";
}

}  // namespace sanrl::storage
