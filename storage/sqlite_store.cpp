#include "storage/sqlite_store.hpp"

#include <array>
#include <stdexcept>
#include <string_view>

namespace sanrl::storage {
namespace {

using nlohmann::json;

// A stored name read back: the schema only ever holds names to_string wrote.
template <class T>
T parse_stored(std::optional<T> value, const char* column) {
  if (!value) throw std::runtime_error(std::string("storage: unexpected value in ") + column);
  return *value;
}

// Migration k brings user_version from k to k + 1.
constexpr std::array<std::string_view, 6> k_migrations = {
    R"sql(
CREATE TABLE networks (
  name TEXT PRIMARY KEY,
  document TEXT NOT NULL,
  builtin INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE maps (
  name TEXT PRIMARY KEY,
  document TEXT NOT NULL,
  builtin INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE agents (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL,
  network TEXT NOT NULL REFERENCES networks(name),
  learner TEXT NOT NULL,
  world TEXT NOT NULL,
  params TEXT NOT NULL,
  seed INTEGER NOT NULL,
  priorities TEXT NOT NULL,
  episodes INTEGER NOT NULL DEFAULT 0,
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE TABLE runs (
  id INTEGER PRIMARY KEY,
  agent_id INTEGER NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  mode TEXT NOT NULL,
  pace TEXT NOT NULL,
  episodes INTEGER NOT NULL,
  completed INTEGER NOT NULL DEFAULT 0,
  status TEXT NOT NULL,
  error TEXT NOT NULL DEFAULT '',
  created_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  finished_at TEXT NOT NULL DEFAULT ''
);
CREATE TABLE episodes (
  agent_id INTEGER NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  idx INTEGER NOT NULL,
  run_id INTEGER REFERENCES runs(id) ON DELETE SET NULL,
  mode TEXT NOT NULL,
  reward REAL NOT NULL,
  components TEXT NOT NULL,
  outcome TEXT NOT NULL,
  duration REAL NOT NULL,
  priorities TEXT NOT NULL,
  decisions INTEGER NOT NULL,
  wasted_decisions INTEGER NOT NULL,
  ticks INTEGER NOT NULL,
  PRIMARY KEY (agent_id, idx)
);
CREATE INDEX episodes_by_mode ON episodes(agent_id, mode, idx);
CREATE TABLE q_values (
  agent_id INTEGER NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  state TEXT NOT NULL,
  module TEXT NOT NULL,
  value REAL NOT NULL,
  PRIMARY KEY (agent_id, state, module)
);
)sql",
    // Per-goal values Q_g(s, x) (san-rl-vector): a goal column, '' for a learner's single Q.
    R"sql(
CREATE TABLE q_values_by_goal (
  agent_id INTEGER NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  state TEXT NOT NULL,
  module TEXT NOT NULL,
  goal TEXT NOT NULL DEFAULT '',
  value REAL NOT NULL,
  PRIMARY KEY (agent_id, state, module, goal)
);
INSERT INTO q_values_by_goal (agent_id, state, module, value) SELECT agent_id, state, module, value FROM q_values;
DROP TABLE q_values;
ALTER TABLE q_values_by_goal RENAME TO q_values;
)sql",
    // Agent ids are never reused: an id a deleted agent had (in an old dashboard tab, in a
    // script) must not address a newer agent. The last id handed out is kept here, because
    // a rowid table gives max(id) + 1, which is a deleted agent's id again.
    R"sql(
CREATE TABLE counters (
  name TEXT PRIMARY KEY,
  value INTEGER NOT NULL
);
INSERT INTO counters (name, value) VALUES ('agent_id', COALESCE((SELECT max(id) FROM agents), 0));
)sql",
    // Nor are run ids: a deleted agent's runs go with it, and a rowid table would hand their
    // ids out again to a newer run (an old stream's or script's run id then names another).
    R"sql(
INSERT INTO counters (name, value) VALUES ('run_id', COALESCE((SELECT max(id) FROM runs), 0));
)sql",
    // Runs are leased by the daemon executing them (used where several share a PostgreSQL
    // database; here they stay at their defaults), and an agent has at most one unfinished run,
    // which the database itself now holds to (an older unfinished one, which no daemon could
    // have left, is interrupted first). replicas: the daemons sharing the database.
    R"sql(
ALTER TABLE runs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN lease_expires REAL NOT NULL DEFAULT 0;
ALTER TABLE runs ADD COLUMN cancel_requested INTEGER NOT NULL DEFAULT 0;
ALTER TABLE agents ADD COLUMN revision INTEGER NOT NULL DEFAULT 0;
UPDATE runs SET status = 'interrupted', finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
  WHERE status IN ('queued', 'running')
    AND id NOT IN (SELECT max(id) FROM runs WHERE status IN ('queued', 'running') GROUP BY agent_id);
CREATE UNIQUE INDEX runs_one_unfinished ON runs(agent_id) WHERE status IN ('queued', 'running');
CREATE TABLE replicas (
  name TEXT PRIMARY KEY,
  url TEXT NOT NULL,
  seen_at REAL NOT NULL,
  lease REAL NOT NULL DEFAULT 10
);
)sql",
    // Linear values (values: linear): a weight per (module, goal, feature), goal as in
    // q_values ('' for a learner's single value).
    R"sql(
CREATE TABLE value_weights (
  agent_id INTEGER NOT NULL REFERENCES agents(id) ON DELETE CASCADE,
  module TEXT NOT NULL,
  goal TEXT NOT NULL DEFAULT '',
  feature TEXT NOT NULL,
  weight REAL NOT NULL,
  PRIMARY KEY (agent_id, module, goal, feature)
);
)sql",
};

}  // namespace

SqliteStore::SqliteStore(const std::string& path, Durability durability) : db_(path) {
  // busy_timeout first, so the pragmas below wait for a lock instead of failing.
  db_.execute("PRAGMA busy_timeout = 5000");
  db_.execute("PRAGMA journal_mode = WAL");
  db_.execute(durability == Durability::full ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL");
  db_.execute("PRAGMA foreign_keys = ON");
  migrate();
}

int SqliteStore::schema_version() {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared("PRAGMA user_version");
  auto& s = *s_use;
  s.step();
  return static_cast<int>(s.column_int(0));
}

void SqliteStore::migrate() {
  for (;;) {
    Transaction tx(db_);
    auto s_use = db_.prepared("PRAGMA user_version");
    auto& s = *s_use;
    s.step();
    const auto version = static_cast<std::size_t>(s.column_int(0));
    s.reset();
    if (version >= k_migrations.size()) return;  // the transaction rolls back: nothing to do
    db_.execute(k_migrations[version]);
    db_.execute("PRAGMA user_version = " + std::to_string(version + 1));
    tx.commit();
  }
}

namespace {
bool put_document(Database& db, const char* table, const NamedDocument& doc) {
  Transaction tx(db);
  auto exists_use = db.prepared(std::string("SELECT 1 FROM ") + table + " WHERE name = ?");
  auto& exists = *exists_use;
  exists.bind(1, doc.name);
  if (exists.step()) return false;
  auto insert_use = db.prepared(std::string("INSERT INTO ") + table + " (name, document, builtin) VALUES (?, ?, ?)");
  auto& insert = *insert_use;
  insert.bind(1, doc.name).bind(2, doc.document.dump()).bind(3, std::int64_t{doc.builtin ? 1 : 0});
  insert.run();
  tx.commit();
  return true;
}

std::vector<NamedDocument> documents(Database& db, const char* table, const std::string* name) {
  auto s_use = db.prepared(std::string("SELECT name, document, builtin FROM ") + table +
                      (name ? " WHERE name = ?" : " ORDER BY builtin DESC, rowid"));
  auto& s = *s_use;  // built-ins first, then as added
  if (name) s.bind(1, *name);
  std::vector<NamedDocument> out;
  while (s.step()) out.push_back({s.column_text(0), json::parse(s.column_text(1)), s.column_int(2) != 0});
  return out;
}
}  // namespace

bool SqliteStore::put_network(const NamedDocument& doc) {
  std::lock_guard lock(mutex_);
  return put_document(db_, "networks", doc);
}
std::optional<NamedDocument> SqliteStore::network(const std::string& name) {
  std::lock_guard lock(mutex_);
  auto d = documents(db_, "networks", &name);
  if (d.empty()) return std::nullopt;
  return d.front();
}
Store::Replaced SqliteStore::replace_network(const NamedDocument& doc) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  Replaced out;
  {
    auto found_use = db_.prepared("SELECT builtin FROM networks WHERE name = ?");
    auto& found = *found_use;
    found.bind(1, doc.name);
    if (!found.step()) return out;
    if (found.column_int(0) != 0) return {Replaced::Outcome::builtin, 0};
  }
  {
    auto user_use = db_.prepared("SELECT id FROM agents WHERE network = ? ORDER BY id LIMIT 1");
    auto& user = *user_use;
    user.bind(1, doc.name);
    if (user.step()) return {Replaced::Outcome::in_use, user.column_int(0)};
  }
  auto update_use = db_.prepared("UPDATE networks SET document = ? WHERE name = ?");
  auto& update = *update_use;
  update.bind(1, doc.document.dump()).bind(2, doc.name);
  update.run();
  tx.commit();
  return {Replaced::Outcome::replaced, 0};
}
std::vector<NamedDocument> SqliteStore::networks() {
  std::lock_guard lock(mutex_);
  return documents(db_, "networks", nullptr);
}
bool SqliteStore::put_map(const NamedDocument& doc) {
  std::lock_guard lock(mutex_);
  return put_document(db_, "maps", doc);
}
std::optional<NamedDocument> SqliteStore::map(const std::string& name) {
  std::lock_guard lock(mutex_);
  auto d = documents(db_, "maps", &name);
  if (d.empty()) return std::nullopt;
  return d.front();
}
std::vector<NamedDocument> SqliteStore::maps() {
  std::lock_guard lock(mutex_);
  return documents(db_, "maps", nullptr);
}

AgentRecord SqliteStore::read_agent(Statement& s) {
  AgentRecord a;
  a.id = s.column_int(0);
  a.name = s.column_text(1);
  a.network = s.column_text(2);
  a.learner = s.column_text(3);
  a.world = json::parse(s.column_text(4));
  a.params = json::parse(s.column_text(5));
  a.seed = static_cast<std::uint64_t>(s.column_int(6));
  a.priorities = json::parse(s.column_text(7));
  a.episodes = s.column_int(8);
  a.created_at = s.column_text(9);
  a.revision = s.column_int(10);
  return a;
}

constexpr const char* k_agent_columns =
    "SELECT id, name, network, learner, world, params, seed, priorities, episodes, created_at, revision FROM agents";

AgentRecord SqliteStore::create_agent(AgentRecord a) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  if (a.network_document) {
    auto doc_use = db_.prepared("SELECT document FROM networks WHERE name = ?");
    auto& doc = *doc_use;
    doc.bind(1, a.network);
    if (doc.step() && json::parse(doc.column_text(0)) != *a.network_document)
      throw NetworkChanged("network \"" + a.network + "\" was replaced while the agent was being created");
  }
  auto next_use = db_.prepared("UPDATE counters SET value = value + 1 WHERE name = 'agent_id' RETURNING value");
  auto& next = *next_use;
  if (!next.step()) throw SqliteError(1 /* SQLITE_ERROR */, "the agent id counter is missing");
  const auto id = next.column_int(0);
  next.reset();
  auto s_use = db_.prepared(
              "INSERT INTO agents (id, name, network, learner, world, params, seed, priorities) "
              "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  auto& s = *s_use;
  s.bind(1, id)
      .bind(2, a.name)
      .bind(3, a.network)
      .bind(4, a.learner)
      .bind(5, a.world.dump())
      .bind(6, a.params.dump())
      .bind(7, static_cast<std::int64_t>(a.seed))
      .bind(8, a.priorities.dump());
  s.run();
  auto read_use = db_.prepared(std::string(k_agent_columns) + " WHERE id = ?");
  auto& read = *read_use;
  read.bind(1, id);
  read.step();
  auto stored = read_agent(read);
  read.reset();
  tx.commit();
  return stored;
}

std::optional<AgentRecord> SqliteStore::agent(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared(std::string(k_agent_columns) + " WHERE id = ?");
  auto& s = *s_use;
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_agent(s);
}

std::vector<AgentRecord> SqliteStore::agents() {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared(std::string(k_agent_columns) + " ORDER BY id");
  auto& s = *s_use;
  std::vector<AgentRecord> out;
  while (s.step()) out.push_back(read_agent(s));
  return out;
}

bool SqliteStore::delete_agent(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  auto active_use = db_.prepared("SELECT 1 FROM runs WHERE agent_id = ? AND status IN ('queued', 'running')");
  auto& active = *active_use;
  active.bind(1, id);
  const bool has_run = active.step();
  active.reset();
  if (has_run) throw RunConflict("agent " + std::to_string(id) + " has an unfinished run");
  auto s_use = db_.prepared("DELETE FROM agents WHERE id = ?");
  auto& s = *s_use;
  s.bind(1, id);
  s.run();
  const bool deleted = db_.changes() > 0;
  tx.commit();
  return deleted;
}

Store::StoredPriorities SqliteStore::set_priorities(std::int64_t agent_id, const json& changed) {
  StoredPriorities merged;
  priority_commits_.commit({agent_id, changed.dump(), &merged}, [&](const std::vector<const PriorityChange*>& batch) {
    std::lock_guard lock(mutex_);
    Transaction tx(db_);
    auto read_use = db_.prepared("SELECT priorities, revision FROM agents WHERE id = ?");
    auto s_use = db_.prepared("UPDATE agents SET priorities = ?, revision = revision + 1 WHERE id = ?");
    auto& read = *read_use;
    auto& s = *s_use;
    for (const auto* p : batch) {
      // Merged in the transaction that writes it (this store's one writer at a time).
      read.bind(1, p->agent);
      const bool found = read.step();
      json stored = found ? json::parse(read.column_text(0)) : json::object();
      const std::int64_t revision = found ? read.column_int(1) + 1 : 0;
      read.reset();
      stored.update(json::parse(p->text));
      s.bind(1, stored.dump()).bind(2, p->agent);
      s.run();
      *p->merged = {std::move(stored), revision};
    }
    tx.commit();
  });
  return merged;
}

std::int64_t SqliteStore::set_world(std::int64_t agent_id, const json& world) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  auto s_use = db_.prepared("UPDATE agents SET world = ?, revision = revision + 1 WHERE id = ? RETURNING revision");
  auto& s = *s_use;
  s.bind(1, world.dump()).bind(2, agent_id);
  const std::int64_t revision = s.step() ? s.column_int(0) : 0;
  s.reset();
  tx.commit();
  return revision;
}

std::vector<QValueRecord> SqliteStore::q_values(std::int64_t agent_id) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared("SELECT state, module, value, goal FROM q_values WHERE agent_id = ? ORDER BY state, module, goal");
  auto& s = *s_use;
  s.bind(1, agent_id);
  std::vector<QValueRecord> out;
  while (s.step()) out.push_back({s.column_text(0), s.column_text(1), s.column_double(2), s.column_text(3), {}});
  // Then the weights, state "" (rowid order within a module and goal: the features' order).
  auto w_use = db_.prepared("SELECT module, weight, goal, feature FROM value_weights WHERE agent_id = ? "
                            "ORDER BY module, goal, rowid");
  auto& w = *w_use;
  w.bind(1, agent_id);
  while (w.step()) out.push_back({"", w.column_text(0), w.column_double(1), w.column_text(2), w.column_text(3)});
  return out;
}

void SqliteStore::record_episode(const EpisodeRecord& e, const std::vector<QValueRecord>& changed) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  write_episode(e, changed);
  tx.commit();
}

void SqliteStore::record_episodes(std::span<const EpisodeWrite> episodes) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  for (const auto& w : episodes) write_episode(w.episode, w.changed);
  tx.commit();
}

void SqliteStore::write_episode(const EpisodeRecord& e, const std::vector<QValueRecord>& changed) {
  auto insert_use = db_.prepared(
                   "INSERT INTO episodes (agent_id, idx, run_id, mode, reward, components, outcome, duration, "
                   "priorities, decisions, wasted_decisions, ticks) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  auto& insert = *insert_use;
  insert.bind(1, e.agent_id).bind(2, e.index);
  if (e.run_id) {
    insert.bind(3, *e.run_id);
  } else {
    insert.bind_null(3);
  }
  insert.bind(4, to_string(e.mode))
      .bind(5, e.reward)
      .bind(6, e.components.dump())
      .bind(7, e.outcome)
      .bind(8, e.duration)
      .bind(9, e.priorities.dump())
      .bind(10, e.decisions)
      .bind(11, e.wasted_decisions)
      .bind(12, e.ticks);
  insert.run();
  auto upsert_use = db_.prepared(
                   "INSERT INTO q_values (agent_id, state, module, goal, value) VALUES (?, ?, ?, ?, ?) "
                   "ON CONFLICT (agent_id, state, module, goal) DO UPDATE SET value = excluded.value");
  auto& upsert = *upsert_use;
  auto weight_use = db_.prepared(
      "INSERT INTO value_weights (agent_id, module, goal, feature, weight) VALUES (?, ?, ?, ?, ?) "
      "ON CONFLICT (agent_id, module, goal, feature) DO UPDATE SET weight = excluded.weight");
  auto& weight = *weight_use;
  for (const auto& q : changed) {
    if (q.feature.empty()) {
      upsert.bind(1, e.agent_id).bind(2, q.state).bind(3, q.module).bind(4, q.goal).bind(5, q.value);
      upsert.run();
    } else {
      weight.bind(1, e.agent_id).bind(2, q.module).bind(3, q.goal).bind(4, q.feature).bind(5, q.value);
      weight.run();
    }
  }
  auto count_use = db_.prepared("UPDATE agents SET episodes = ? WHERE id = ?");
  auto& count = *count_use;
  count.bind(1, e.index + 1).bind(2, e.agent_id);
  count.run();
  if (e.run_id) {
    auto progress_use = db_.prepared("UPDATE runs SET completed = completed + 1 WHERE id = ?");
    auto& progress = *progress_use;
    progress.bind(1, *e.run_id);
    progress.run();
  }
}

namespace {
EpisodeRecord read_episode(Statement& s) {
  EpisodeRecord e;
  e.agent_id = s.column_int(0);
  e.index = s.column_int(1);
  if (!s.column_is_null(2)) e.run_id = s.column_int(2);
  e.mode = parse_stored(run_mode_from_string(s.column_text(3)), "episodes.mode");
  e.reward = s.column_double(4);
  e.components = json::parse(s.column_text(5));
  e.outcome = s.column_text(6);
  e.duration = s.column_double(7);
  e.priorities = json::parse(s.column_text(8));
  e.decisions = s.column_int(9);
  e.wasted_decisions = s.column_int(10);
  e.ticks = s.column_int(11);
  return e;
}
}  // namespace

std::vector<EpisodeRecord> SqliteStore::episodes(std::int64_t agent_id, std::optional<RunMode> mode,
                                                 std::int64_t offset, std::int64_t limit) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared(std::string("SELECT agent_id, idx, run_id, mode, reward, components, outcome, duration, priorities, "
                               "decisions, wasted_decisions, ticks FROM episodes WHERE agent_id = ?") +
                       (mode ? " AND mode = ?" : "") + " ORDER BY idx LIMIT ? OFFSET ?");
  auto& s = *s_use;
  int i = 1;
  s.bind(i++, agent_id);
  if (mode) s.bind(i++, to_string(*mode));
  s.bind(i, limit);
  s.bind(i + 1, offset);
  std::vector<EpisodeRecord> out;
  while (s.step()) out.push_back(read_episode(s));
  return out;
}

std::int64_t SqliteStore::episode_count(std::int64_t agent_id, std::optional<RunMode> mode) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared(std::string("SELECT COUNT(*) FROM episodes WHERE agent_id = ?") + (mode ? " AND mode = ?" : ""));
  auto& s = *s_use;
  s.bind(1, agent_id);
  if (mode) s.bind(2, to_string(*mode));
  s.step();
  return s.column_int(0);
}

namespace {
constexpr const char* k_run_columns =
    "SELECT id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at FROM runs";
RunRecord read_run(Statement& s) {
  RunRecord r;
  r.id = s.column_int(0);
  r.agent_id = s.column_int(1);
  r.mode = parse_stored(run_mode_from_string(s.column_text(2)), "runs.mode");
  r.pace = parse_stored(pace_from_string(s.column_text(3)), "runs.pace");
  r.episodes = s.column_int(4);
  r.completed = s.column_int(5);
  r.status = parse_stored(run_status_from_string(s.column_text(6)), "runs.status");
  r.error = s.column_text(7);
  r.created_at = s.column_text(8);
  r.finished_at = s.column_text(9);
  return r;
}
}  // namespace

RunRecord SqliteStore::create_run(RunRecord r) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  auto next_use = db_.prepared("UPDATE counters SET value = value + 1 WHERE name = 'run_id' RETURNING value");
  auto& next = *next_use;
  if (!next.step()) throw SqliteError(1 /* SQLITE_ERROR */, "the run id counter is missing");
  const auto id = next.column_int(0);
  next.reset();
  auto s_use = db_.prepared("INSERT INTO runs (id, agent_id, mode, pace, episodes, status) VALUES (?, ?, ?, ?, ?, ?)");
  auto& s = *s_use;
  s.bind(1, id)
      .bind(2, r.agent_id)
      .bind(3, to_string(r.mode))
      .bind(4, to_string(r.pace))
      .bind(5, r.episodes)
      .bind(6, to_string(r.status));
  try {
    s.run();
  } catch (const SqliteError& e) {
    if ((e.code() & 0xFF) == 19 /* SQLITE_CONSTRAINT */) throw RunConflict("agent " + std::to_string(r.agent_id) + " has an unfinished run");
    throw;
  }
  auto read_use = db_.prepared(std::string(k_run_columns) + " WHERE id = ?");
  auto& read = *read_use;
  read.bind(1, id);
  read.step();
  auto stored = read_run(read);
  read.reset();
  tx.commit();
  return stored;
}

std::optional<RunRecord> SqliteStore::run(std::int64_t agent_id, std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared(std::string(k_run_columns) + " WHERE id = ? AND agent_id = ?");
  auto& s = *s_use;
  s.bind(1, run_id).bind(2, agent_id);
  if (!s.step()) return std::nullopt;
  return read_run(s);
}

std::vector<RunRecord> SqliteStore::runs(std::int64_t agent_id, std::int64_t offset, std::int64_t limit) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared(std::string(k_run_columns) + " WHERE agent_id = ? ORDER BY id DESC LIMIT ? OFFSET ?");
  auto& s = *s_use;
  s.bind(1, agent_id).bind(2, limit).bind(3, offset);
  std::vector<RunRecord> out;
  while (s.step()) out.push_back(read_run(s));
  return out;
}

std::int64_t SqliteStore::run_count(std::int64_t agent_id) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared("SELECT COUNT(*) FROM runs WHERE agent_id = ?");
  auto& s = *s_use;
  s.bind(1, agent_id);
  s.step();
  return s.column_int(0);
}

void SqliteStore::set_run_status(std::int64_t run_id, RunStatus status, const std::string& error) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  const bool finished = is_final(status);
  auto s_use = db_.prepared(std::string("UPDATE runs SET status = ?, error = ?") +
                       (finished ? ", finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')" : "") + " WHERE id = ?");
  auto& s = *s_use;
  s.bind(1, to_string(status)).bind(2, error).bind(3, run_id);
  s.run();
  tx.commit();
}

int SqliteStore::interrupt_unfinished_runs() {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  db_.execute(
      "UPDATE runs SET status = 'interrupted', finished_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
      "WHERE status IN ('queued', 'running')");
  const int n = db_.changes();
  tx.commit();
  return n;
}

void SqliteStore::request_cancel(std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared("UPDATE runs SET cancel_requested = 1 WHERE id = ?");
  auto& s = *s_use;
  s.bind(1, run_id);
  s.run();
}

std::string SqliteStore::integrity_check() {
  std::lock_guard lock(mutex_);
  auto s_use = db_.prepared("PRAGMA integrity_check");
  auto& s = *s_use;
  std::string result;
  while (s.step()) result += (result.empty() ? "" : "; ") + s.column_text(0);
  return result;
}

}  // namespace sanrl::storage
