// The store tells a story: a network and an agent are created, episodes are recorded with
// the Q-values they changed, the store is reopened and everything is still there. Every test
// runs on both backends: a SQLite file, and a database of its own on a real PostgreSQL 15
// (tests/support/postgres.sh starts the server; CTest passes its URI in a file).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "storage/postgres.hpp"
#include "storage/sqlite.hpp"
#include "storage/store.hpp"
#include "tests/support/daemon.hpp"
#include "tests/support/postgres.hpp"
#include "tests/support/process.hpp"

namespace {

using namespace sanrl::storage;
using nlohmann::json;

// Where one test's store lives: a SQLite file in a temporary directory, or a fresh database
// on the test PostgreSQL server.
class StoreLocation {
 public:
  explicit StoreLocation(const std::string& backend) : sqlite_(backend == "sqlite") {
    if (sqlite_) {
      location_ = dir_.path() + "/sanrl.db";
    } else {
      postgres_.emplace();
      location_ = postgres_->uri();
    }
  }
  [[nodiscard]] const std::string& location() const { return location_; }
  [[nodiscard]] bool sqlite() const { return sqlite_; }

 private:
  bool sqlite_;
  sanrl::test::TempDir dir_;
  std::optional<sanrl::test::TempPostgresDatabase> postgres_;
  std::string location_;
};

class Stores : public testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<sanrl::storage::Store> open() const { return open_store(where_.location()); }
  // Runs SQL on the store's database directly, behind the store's back (to roll a migration back).
  void behind_its_back(const std::string& sqlite_sql, const std::string& postgres_sql) const {
    if (where_.sqlite()) {
      Database(where_.location()).execute(sqlite_sql);
    } else {
      PgConnection(where_.location()).execute(postgres_sql);
    }
  }
  StoreLocation where_{GetParam()};
};

AgentRecord new_agent() {
  AgentRecord a;
  a.name = "scout";
  a.network = "navigation";
  a.learner = "san-rl";
  a.world = {{"kind", "sim"}, {"map", "paper"}};
  a.params = json::object();
  a.seed = 42;
  a.priorities = {{"reach_target", 1.0}, {"stay_safe", 1.0}};
  return a;
}

// Migration 5 undone, to roll a database back further than it.
// The migrations there are: a store opens at this version.
constexpr int k_schema_version = 6;

// Migrations 6 and 5 undone (a test then sets the version it goes back to).
constexpr const char* k_undo_five_sqlite =
    "DROP TABLE value_weights; DROP INDEX runs_one_unfinished; DROP TABLE replicas; ALTER TABLE runs DROP COLUMN owner; "
    "ALTER TABLE runs DROP COLUMN lease_expires; ALTER TABLE runs DROP COLUMN cancel_requested; "
    "ALTER TABLE agents DROP COLUMN revision; ";
constexpr const char* k_undo_five_postgres =
    "DROP TABLE value_weights; DROP INDEX runs_one_unfinished; DROP TABLE replicas; "
    "ALTER TABLE runs DROP COLUMN owner, DROP COLUMN lease_expires, DROP COLUMN cancel_requested; "
    "ALTER TABLE agents DROP COLUMN revision; ";

EpisodeRecord episode(std::int64_t agent, std::int64_t index, std::optional<std::int64_t> run) {
  EpisodeRecord e;
  e.agent_id = agent;
  e.index = index;
  e.run_id = run;
  e.mode = index % 2 ? RunMode::test : RunMode::train;
  e.reward = -0.25;
  e.components = {{"reach_target", -0.3}, {"stay_safe", -0.2}};
  e.outcome = "reached";
  e.duration = 9.5;
  e.priorities = {{"reach_target", 1.0}, {"stay_safe", 1.0}};
  e.decisions = 3;
  e.ticks = 190;
  return e;
}

TEST_P(Stores, KeepsEverythingAcrossReopen) {
  std::int64_t id = 0, run_id = 0;
  {
    auto store = open();
    EXPECT_EQ(store->schema_version(), k_schema_version);
    EXPECT_TRUE(store->put_network({"navigation", json{{"name", "navigation"}}, true}));
    EXPECT_FALSE(store->put_network({"navigation", json{{"name", "other"}}, false})) << "names are unique";
    const auto agent = store->create_agent(new_agent());
    id = agent.id;
    EXPECT_GT(id, 0);
    EXPECT_FALSE(agent.created_at.empty());
    run_id = store->create_run({0, id, RunMode::train, Pace::max, 10, 0, RunStatus::running, "", "", ""}).id;
    store->record_episode(episode(id, 0, run_id), {{R"(["Enemy"])", "Hide", -0.02, "", ""}, {"[]", "GoToTarget", -0.03, "", ""}});
    store->record_episode(episode(id, 1, run_id), {{R"(["Enemy"])", "Hide", -0.05, "", ""}});
    store->set_priorities(id, {{"reach_target", 1.1}, {"stay_safe", 1.0}});
  }
  auto store = open();
  EXPECT_EQ(store->schema_version(), k_schema_version) << "migrations are applied once";
  const auto agent = store->agent(id);
  ASSERT_TRUE(agent);
  EXPECT_EQ(agent->episodes, 2);
  EXPECT_EQ(agent->priorities["reach_target"], 1.1);
  const auto q = store->q_values(id);
  ASSERT_EQ(q.size(), 2U);
  EXPECT_EQ(q[0].state, R"(["Enemy"])");
  EXPECT_DOUBLE_EQ(q[0].value, -0.05) << "the later episode's value replaced the earlier";
  EXPECT_EQ(store->episode_count(id, std::nullopt), 2);
  EXPECT_EQ(store->episode_count(id, RunMode::test), 1);
  const auto page = store->episodes(id, std::nullopt, 1, 10);
  ASSERT_EQ(page.size(), 1U);
  EXPECT_EQ(page[0].index, 1);
  EXPECT_EQ(page[0].components["stay_safe"], -0.2);
  EXPECT_EQ(store->run(id, run_id)->completed, 2);
  EXPECT_EQ(store->integrity_check(), "ok");
}

TEST_P(Stores, UnfinishedRunsBecomeInterrupted) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  const auto done = store->create_run({0, id, RunMode::test, Pace::max, 5, 0, RunStatus::running, "", "", ""}).id;
  store->set_run_status(done, RunStatus::completed);
  const auto running = store->create_run({0, id, RunMode::train, Pace::max, 10, 0, RunStatus::running, "", "", ""}).id;
  EXPECT_EQ(store->interrupt_unfinished_runs(), 1);
  EXPECT_EQ(store->run(id, running)->status, RunStatus::interrupted);
  EXPECT_FALSE(store->run(id, running)->finished_at.empty());
  EXPECT_EQ(store->run(id, done)->status, RunStatus::completed);
  EXPECT_FALSE(store->run(id + 1, running)) << "a run is addressed through its agent";
}

TEST_P(Stores, DeletingAnAgentDeletesItsEpisodesAndValues) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  store->record_episode(episode(id, 0, std::nullopt), {{"[]", "GoToTarget", -0.03, "", ""}});
  EXPECT_TRUE(store->delete_agent(id));
  EXPECT_FALSE(store->delete_agent(id));
  EXPECT_FALSE(store->agent(id));
  EXPECT_TRUE(store->q_values(id).empty());
  EXPECT_EQ(store->episode_count(id, std::nullopt), 0);
}

// san-rl-vector keeps one value per goal for the same (state, module): rows apart by goal,
// beside a learner's single Q (goal "").
TEST_P(Stores, PerGoalValuesAreKeptApart) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  store->record_episode(episode(id, 0, std::nullopt), {{R"(["Enemy"])", "Hide", -0.02, "reach_target", ""},
                                                      {R"(["Enemy"])", "Hide", -0.01, "stay_safe", ""}});
  store->record_episode(episode(id, 1, std::nullopt), {{R"(["Enemy"])", "Hide", -0.04, "stay_safe", ""},
                                                      {R"(["Enemy"])", "Hide", -0.3, "", ""}});
  const auto q = store->q_values(id);
  ASSERT_EQ(q.size(), 3U);
  EXPECT_EQ(q[0].goal, "");
  EXPECT_DOUBLE_EQ(q[0].value, -0.3);
  EXPECT_EQ(q[1].goal, "reach_target");
  EXPECT_DOUBLE_EQ(q[1].value, -0.02) << "the other goal's update left it alone";
  EXPECT_EQ(q[2].goal, "stay_safe");
  EXPECT_DOUBLE_EQ(q[2].value, -0.04);
}

// An id a deleted agent had (in a dashboard tab, a script) never addresses a newer agent,
// not even the last one's after a restart.
TEST_P(Stores, AgentIdsAreNeverReused) {
  std::int64_t first = 0, second = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    first = store->create_agent(new_agent()).id;
    second = store->create_agent(new_agent()).id;
    EXPECT_GT(second, first);
    EXPECT_TRUE(store->delete_agent(second));
  }
  auto store = open();
  const auto third = store->create_agent(new_agent()).id;
  EXPECT_GT(third, second) << "the deleted agent's id is not handed out again";
  EXPECT_TRUE(store->delete_agent(first));
  EXPECT_TRUE(store->delete_agent(third));
  EXPECT_GT(store->create_agent(new_agent()).id, third) << "nor is it when no agent is left";
}

// A linear value's weights (values: linear) are kept beside the table's rows, by module, goal
// and feature, an update replacing the weight; they come back after the table rows.
TEST_P(Stores, LinearWeightsAreKeptBesideTheTable) {
  std::int64_t id = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    id = store->create_agent(new_agent()).id;
    store->record_episode(episode(id, 0, std::nullopt), {{"[]", "Hide", 0.0, "@visits", ""},
                                                        {"", "Hide", 0.25, "stay_safe", "@bias"},
                                                        {"", "Hide", -0.5, "stay_safe", "EnemyNear*HealthLow"}});
    store->record_episode(episode(id, 1, std::nullopt), {{"", "Hide", 0.75, "stay_safe", "@bias"},
                                                        {"", "GoToTarget", 1.0 / 3, "", "@bias"}});
  }
  auto store = open();
  const auto q = store->q_values(id);
  ASSERT_EQ(q.size(), 4U);
  EXPECT_EQ(q[0].goal, "@visits");
  EXPECT_EQ(q[0].feature, "");
  EXPECT_EQ(q[1].module, "GoToTarget");
  EXPECT_EQ(q[1].state, "");
  EXPECT_EQ(q[1].value, 1.0 / 3);
  EXPECT_EQ(q[2].feature, "@bias");
  EXPECT_EQ(q[2].value, 0.75) << "the later episode's weight";
  EXPECT_EQ(q[3].feature, "EnemyNear*HealthLow");
  EXPECT_EQ(q[3].goal, "stay_safe");
  EXPECT_EQ(q[3].value, -0.5);
  EXPECT_EQ(store->integrity_check(), "ok");
}

// A database from before migration 6 (no weights table) keeps its values and takes weights.
TEST_P(Stores, MigrationSixAddsTheWeights) {
  std::int64_t id = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    id = store->create_agent(new_agent()).id;
    store->record_episode(episode(id, 0, std::nullopt), {{"[]", "GoToTarget", -0.03, "", ""}});
  }
  behind_its_back("DROP TABLE value_weights; PRAGMA user_version = 5",
                  "DROP TABLE value_weights; UPDATE schema_version SET version = 5");
  auto store = open();
  EXPECT_EQ(store->schema_version(), k_schema_version);
  store->record_episode(episode(id, 1, std::nullopt), {{"", "Hide", 0.5, "", "@bias"}});
  const auto q = store->q_values(id);
  ASSERT_EQ(q.size(), 2U);
  EXPECT_EQ(q[0].value, -0.03);
  EXPECT_EQ(q[1].feature, "@bias");
  EXPECT_EQ(store->integrity_check(), "ok");
}

// A file from before migration 3 (user_version 2, no id counter) keeps its agents and their
// ids, and new agents follow the highest id it had.
TEST_P(Stores, MigrationThreeKeepsExistingAgents) {
  std::int64_t kept = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    (void)store->create_agent(new_agent());
    kept = store->create_agent(new_agent()).id;
    store->record_episode(episode(kept, 0, std::nullopt), {{"[]", "GoToTarget", -0.03, "", ""}});
  }
  // Back to version 2, as a daemon before this change left the database.
  behind_its_back(std::string(k_undo_five_sqlite) + "DROP TABLE counters; PRAGMA user_version = 2",
                  std::string(k_undo_five_postgres) + "DROP TABLE counters; UPDATE schema_version SET version = 2");
  auto store = open();
  EXPECT_EQ(store->schema_version(), k_schema_version);
  ASSERT_TRUE(store->agent(kept));
  EXPECT_EQ(store->episode_count(kept, std::nullopt), 1);
  EXPECT_EQ(store->q_values(kept).size(), 1U);
  EXPECT_EQ(store->create_agent(new_agent()).id, kept + 1);
  EXPECT_EQ(store->integrity_check(), "ok");
}

// A database from before migration 5 with two unfinished runs of one agent (no daemon leaves
// that, but the database did not forbid it): the newest is kept, the older interrupted.
TEST_P(Stores, MigrationFiveKeepsTheNewestUnfinishedRun) {
  std::int64_t agent = 0, older = 0, newer = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    agent = store->create_agent(new_agent()).id;
    older = store->create_run({0, agent, RunMode::train, Pace::max, 1, 0, RunStatus::running, "", "", ""}).id;
  }
  newer = older + 1;
  const std::string insert = "INSERT INTO runs (id, agent_id, mode, pace, episodes, status) VALUES (" +
                             std::to_string(newer) + ", " + std::to_string(agent) +
                             ", 'test', 'max', 1, 'queued'); UPDATE counters SET value = value + 1 WHERE name = 'run_id'; ";
  behind_its_back(std::string(k_undo_five_sqlite) + insert + "PRAGMA user_version = 4",
                  std::string(k_undo_five_postgres) + insert + "UPDATE schema_version SET version = 4");
  auto store = open();
  EXPECT_EQ(store->schema_version(), k_schema_version);
  EXPECT_EQ(store->run(agent, older)->status, RunStatus::interrupted);
  EXPECT_EQ(store->run(agent, newer)->status, RunStatus::queued);
  EXPECT_THROW((void)store->create_run({0, agent, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}),
               RunConflict);
}

// PUT /v1/networks/{name}: only a stored network no agent uses is replaced, and the new
// document is what a reopened store reads.
TEST_P(Stores, ANetworkIsReplacedOnlyWhileNoAgentUsesIt) {
  using Outcome = sanrl::storage::Store::Replaced::Outcome;
  std::int64_t id = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json{{"v", 1}}, false}));
    ASSERT_TRUE(store->put_network({"paper", json{{"v", 1}}, true}));
    EXPECT_EQ(store->replace_network({"nowhere", json{{"v", 2}}, false}).outcome, Outcome::missing);
    EXPECT_EQ(store->replace_network({"paper", json{{"v", 2}}, false}).outcome, Outcome::builtin);
    id = store->create_agent(new_agent()).id;
    const auto in_use = store->replace_network({"navigation", json{{"v", 2}}, false});
    EXPECT_EQ(in_use.outcome, Outcome::in_use);
    EXPECT_EQ(in_use.agent, id);
    EXPECT_EQ(store->network("navigation")->document, (json{{"v", 1}})) << "a refused replace changes nothing";
    ASSERT_TRUE(store->delete_agent(id));
    EXPECT_EQ(store->replace_network({"navigation", json{{"v", 3}}, false}).outcome, Outcome::replaced);
  }
  {
    // An agent checked against the document before the replace is not created on the new one.
    auto store = open();
    auto stale = new_agent();
    stale.network_document = json{{"v", 1}};
    EXPECT_THROW(store->create_agent(stale), sanrl::storage::NetworkChanged);
    EXPECT_TRUE(store->agents().empty()) << "the refused agent left nothing behind";
    auto fresh = new_agent();
    fresh.network_document = json{{"v", 3}};
    EXPECT_EQ(store->create_agent(fresh).network, "navigation");
    EXPECT_EQ(store->replace_network({"navigation", json{{"v", 4}}, false}).outcome, Outcome::in_use);
  }
  auto reopened = open();
  EXPECT_EQ(reopened->network("navigation")->document, (json{{"v", 3}}));
  EXPECT_FALSE(reopened->network("navigation")->builtin);
  EXPECT_EQ(reopened->network("paper")->document, (json{{"v", 1}}));
}

TEST_P(Stores, AnAgentNeedsAKnownNetwork) {
  auto store = open();
  EXPECT_THROW(store->create_agent(new_agent()), std::runtime_error);
  EXPECT_TRUE(store->agents().empty()) << "the failed insert left nothing behind";
}

// Nor is a run's id, once its agent (and with it its runs) is deleted and the file reopened.
TEST_P(Stores, RunIdsAreNeverReused) {
  std::int64_t last = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    const auto id = store->create_agent(new_agent()).id;
    (void)store->create_run({0, id, RunMode::train, Pace::max, 1, 0, RunStatus::completed, "", "", ""});
    last = store->create_run({0, id, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}).id;
    store->set_run_status(last, RunStatus::cancelled);
    EXPECT_TRUE(store->delete_agent(id));
  }
  auto store = open();
  const auto id = store->create_agent(new_agent()).id;
  EXPECT_GT(store->create_run({0, id, RunMode::train, Pace::max, 1, 0, RunStatus::queued, "", "", ""}).id, last);
}

// A file from before migration 4 (no run id counter) goes on after the highest run id it has.
TEST_P(Stores, MigrationFourFollowsTheRunsThere) {
  std::int64_t agent = 0, last = 0;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    agent = store->create_agent(new_agent()).id;
    for (int i = 0; i < 3; ++i)
      last = store->create_run({0, agent, RunMode::train, Pace::max, 1, 0, RunStatus::completed, "", "", ""}).id;
  }
  // Back to version 3, as a daemon before this change left the database.
  behind_its_back(std::string(k_undo_five_sqlite) + "DELETE FROM counters WHERE name = 'run_id'; PRAGMA user_version = 3",
                  std::string(k_undo_five_postgres) +
                      "DELETE FROM counters WHERE name = 'run_id'; UPDATE schema_version SET version = 3");
  auto store = open();
  EXPECT_EQ(store->schema_version(), k_schema_version);
  EXPECT_EQ(store->run_count(agent), 3);
  EXPECT_EQ(store->create_run({0, agent, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}).id, last + 1);
}

// Each name reads back as what wrote it, and nothing else is one.
TEST(StoreNames, RunNamesRoundTrip) {
  for (auto s : {RunStatus::queued, RunStatus::running, RunStatus::completed, RunStatus::cancelled,
                 RunStatus::interrupted, RunStatus::failed})
    EXPECT_EQ(run_status_from_string(to_string(s)), s);
  EXPECT_EQ(to_string(RunStatus::interrupted), "interrupted");
  EXPECT_EQ(to_string(Pace::realtime), "realtime");
  EXPECT_EQ(run_mode_from_string("test"), RunMode::test);
  EXPECT_FALSE(run_status_from_string("done"));
  EXPECT_FALSE(pace_from_string("Max")) << "names are exact";
  EXPECT_TRUE(is_final(RunStatus::failed));
  EXPECT_FALSE(is_final(RunStatus::queued));
}

// Priority changes from many threads at once are committed in groups: every change holds, each
// agent ends at the last one its thread wrote, and the file is sound across a reopen.
TEST_P(Stores, ConcurrentPriorityChangesAllHold) {
  constexpr std::size_t k_threads = 8;
  constexpr int k_changes = 50;
  std::vector<std::int64_t> ids;
  {
    auto store = open();
    ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
    for (std::size_t t = 0; t < k_threads; ++t) ids.push_back(store->create_agent(new_agent()).id);
    std::vector<std::thread> writers;
    for (std::size_t t = 0; t < k_threads; ++t)
      writers.emplace_back([&, t] {
        for (int k = 1; k <= k_changes; ++k) store->set_priorities(ids[t], {{"reach_target", static_cast<int>(t) * 1000 + k}});
      });
    for (auto& w : writers) w.join();
    for (std::size_t t = 0; t < k_threads; ++t)
      EXPECT_EQ(store->agent(ids[t])->priorities["reach_target"], static_cast<int>(t) * 1000 + k_changes) << "agent " << ids[t];
  }
  auto store = open();
  for (std::size_t t = 0; t < k_threads; ++t) EXPECT_EQ(store->agent(ids[t])->priorities["reach_target"], static_cast<int>(t) * 1000 + k_changes);
  EXPECT_EQ(store->integrity_check(), "ok");
}

// Several episodes in one transaction: all of them, in order, or none when one fails.
TEST_P(Stores, EpisodesStoredTogetherAreAllOrNothing) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  const auto run = store->create_run({0, id, RunMode::test, Pace::max, 10, 0, RunStatus::running, "", "", ""}).id;
  std::vector<sanrl::storage::Store::EpisodeWrite> writes;
  for (int i = 0; i < 3; ++i) writes.push_back({episode(id, i, run), {{"[]", "GoToTarget", -0.1 * i, "", ""}}});
  store->record_episodes(writes);
  EXPECT_EQ(store->episode_count(id, std::nullopt), 3);
  EXPECT_EQ(store->agent(id)->episodes, 3);
  EXPECT_EQ(store->run(id, run)->completed, 3);
  EXPECT_DOUBLE_EQ(store->q_values(id).at(0).value, -0.2) << "the last episode's value";

  std::vector<sanrl::storage::Store::EpisodeWrite> clash;
  clash.push_back({episode(id, 3, run), {}});
  clash.push_back({episode(id, 1, run), {}});  // index 1 is stored: the batch fails
  EXPECT_THROW(store->record_episodes(clash), std::runtime_error);
  EXPECT_EQ(store->episode_count(id, std::nullopt), 3) << "episode 3 went back with the batch";
  EXPECT_EQ(store->agent(id)->episodes, 3);
  EXPECT_EQ(store->run(id, run)->completed, 3);
}

// An agent has at most one unfinished run, whichever daemon starts it: the database refuses a
// second one (two replicas starting runs of one agent at once cannot both succeed).
TEST_P(Stores, AnAgentHasOneUnfinishedRun) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  const auto other = store->create_agent(new_agent()).id;
  const auto first = store->create_run({0, id, RunMode::train, Pace::max, 10, 0, RunStatus::queued, "", "", ""}).id;
  EXPECT_THROW((void)store->create_run({0, id, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}), RunConflict);
  EXPECT_EQ(store->run_count(id), 1) << "the refused run left nothing";
  EXPECT_NO_THROW((void)store->create_run({0, other, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}));
  store->set_run_status(first, RunStatus::running);
  EXPECT_THROW((void)store->create_run({0, id, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}), RunConflict);
  store->set_run_status(first, RunStatus::completed);
  EXPECT_NO_THROW((void)store->create_run({0, id, RunMode::test, Pace::max, 1, 0, RunStatus::queued, "", "", ""}));
  EXPECT_EQ(store->integrity_check(), "ok");
}

// A priority change names some goals; the others stay as stored (another daemon may have just
// changed them), and the stored whole comes back.
TEST_P(Stores, PriorityChangesMergeIntoTheStoredOnes) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  const auto first = store->set_priorities(id, {{"reach_target", 0.5}});
  EXPECT_EQ(first.priorities, (json{{"reach_target", 0.5}, {"stay_safe", 1.0}}));
  const auto second = store->set_priorities(id, {{"stay_safe", 0.25}});
  EXPECT_EQ(second.priorities, (json{{"reach_target", 0.5}, {"stay_safe", 0.25}}));
  EXPECT_EQ(second.revision, first.revision + 1) << "each change counted";
  EXPECT_EQ(store->agent(id)->priorities, (json{{"reach_target", 0.5}, {"stay_safe", 0.25}}));
  EXPECT_EQ(store->agent(id)->revision, second.revision);
  EXPECT_EQ(store->set_world(id, {{"kind", "sim"}, {"map", "fig6"}}), second.revision + 1);
  const double awkward = 0.1 + 0.2;
  EXPECT_EQ(store->set_priorities(id, {{"reach_target", awkward}}).priorities["reach_target"].get<double>(), awkward)
      << "bit for bit";
}

// An agent with an unfinished run is not deleted (the run may be another daemon's).
TEST_P(Stores, AnAgentWithAnUnfinishedRunIsNotDeleted) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  const auto run = store->create_run({0, id, RunMode::train, Pace::max, 10, 0, RunStatus::running, "", "", ""}).id;
  EXPECT_THROW((void)store->delete_agent(id), RunConflict);
  EXPECT_TRUE(store->agent(id));
  store->set_run_status(run, RunStatus::completed);
  EXPECT_TRUE(store->delete_agent(id));
  EXPECT_FALSE(store->delete_agent(id));
  if (!where_.sqlite()) {
    EXPECT_THROW((void)store->create_run({0, id, RunMode::train, Pace::max, 1, 0, RunStatus::queued, "", "", ""}),
                 NoSuchAgent);
  }
}

// A double goes in and comes back bit for bit (PostgreSQL's text form is the shortest exact one).
TEST_P(Stores, ValuesComeBackBitForBit) {
  auto store = open();
  ASSERT_TRUE(store->put_network({"navigation", json::object(), true}));
  const auto id = store->create_agent(new_agent()).id;
  const std::vector<double> values = {0.1 + 0.2, -1.0 / 3, 5e-324, 1e-300, 123456789.123456789, 2.0 / 3 * 1e17};
  auto e = episode(id, 0, std::nullopt);
  e.reward = values[0];
  e.duration = values[1];
  std::vector<QValueRecord> q;
  const auto module = [](std::size_t i) { return std::string("m").append(std::to_string(i)); };  // GCC 12: no "m" + s
  for (std::size_t i = 0; i < values.size(); ++i) q.push_back({"[]", module(i), values[i], "", ""});
  store->record_episode(e, q);
  const auto back = store->episodes(id, std::nullopt, 0, 10).at(0);
  EXPECT_EQ(back.reward, values[0]);
  EXPECT_EQ(back.duration, values[1]);
  const auto stored = store->q_values(id);
  ASSERT_EQ(stored.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_EQ(stored[i].module, module(i));
    EXPECT_EQ(stored[i].value, values[i]) << stored[i].module;
  }
}

// What a user gets when the database is not there: libpq's reason, the URI without its password.
TEST(PostgresStore, ConnectionProblemsAreNamed) {
  sanrl::test::TempPostgresDatabase server;
  try {
    (void)open_store(server.uri_of("no_such_database"));
    ADD_FAILURE() << "a missing database opened";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("database \"no_such_database\" does not exist"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)open_store("postgresql://127.0.0.1:1/x?connect_timeout=5"), std::runtime_error);
  EXPECT_EQ(redacted_uri("postgresql://ann:s3cret@db.example:5432/sanrl"), "postgresql://ann:***@db.example:5432/sanrl");
  EXPECT_EQ(redacted_uri("postgres://db/sanrl?user=ann&password=s3cret&sslmode=require"),
            "postgres://db/sanrl?user=ann&password=***&sslmode=require");
  EXPECT_EQ(redacted_uri("postgresql://ann@db/sanrl"), "postgresql://ann@db/sanrl");
  EXPECT_TRUE(is_postgres_uri("postgres://db/x"));
  EXPECT_FALSE(is_postgres_uri("postgresql.db")) << "a file name is a SQLite path";
}

// ---- replicas: several daemons' stores on one PostgreSQL database ----

std::unique_ptr<Store> replica(const std::string& uri, const std::string& name, double lease) {
  return open_store(uri, Durability::normal, "", ClusterOptions{name, lease});
}

TEST(PostgresCluster, ARunIsClaimedByOneReplicaOnceItsLeaseEnds) {
  sanrl::test::TempPostgresDatabase pg;
  auto a = replica(pg.uri(), "a", 0.5), b = replica(pg.uri(), "b", 0.5), c = replica(pg.uri(), "c", 0.5);
  ASSERT_TRUE(a->cluster() && b->cluster() && c->cluster());
  ASSERT_TRUE(a->put_network({"navigation", json::object(), true}));
  const auto id = a->create_agent(new_agent()).id;
  const auto run = a->create_run({0, id, RunMode::train, Pace::max, 10, 0, RunStatus::running, "", "", ""}).id;
  a->record_episode(episode(id, 0, run), {{"[]", "GoToTarget", -0.1, "", ""}});
  EXPECT_EQ(a->cluster()->renew("http://a:8080"), std::vector<std::int64_t>{run});
  EXPECT_TRUE(b->cluster()->claim_runs(10).empty()) << "a's lease is live";
  const auto owner = b->cluster()->owner_of(run);
  ASSERT_TRUE(owner);
  EXPECT_EQ(owner->replica, "a");
  EXPECT_EQ(owner->url, "http://a:8080");
  EXPECT_FALSE(a->cluster()->owner_of(run)) << "a's own run has no other owner";

  // a stops renewing (it was killed); b and c look for runs at the same moment: one gets it.
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  std::vector<Cluster::Claimed> by_b, by_c;
  std::thread tb([&] { by_b = b->cluster()->claim_runs(10); });
  std::thread tc([&] { by_c = c->cluster()->claim_runs(10); });
  tb.join();
  tc.join();
  ASSERT_EQ(by_b.size() + by_c.size(), 1U);
  auto& winner = by_b.empty() ? c : b;
  auto& loser = by_b.empty() ? b : c;
  const auto claimed = by_b.empty() ? by_c.front() : by_b.front();
  EXPECT_EQ(claimed.run.id, run);
  EXPECT_EQ(claimed.run.completed, 1) << "from its last committed episode";
  EXPECT_FALSE(claimed.cancel_requested);

  // a comes back: its writes are refused and leave nothing.
  EXPECT_THROW(a->record_episode(episode(id, 1, run), {{"[]", "GoToTarget", -9.0, "", ""}}), LeaseLost);
  EXPECT_EQ(a->episode_count(id, std::nullopt), 1);
  EXPECT_DOUBLE_EQ(a->q_values(id).at(0).value, -0.1);
  EXPECT_THROW(a->set_run_status(run, RunStatus::completed), LeaseLost);
  EXPECT_TRUE(a->cluster()->renew("http://a:8080").empty()) << "a holds no lease any more";
  winner->record_episode(episode(id, 1, run), {});
  EXPECT_EQ(a->run(id, run)->completed, 2);

  // Handed back (a graceful stop): queued, and claimable at once, lease or not.
  winner->cluster()->release_runs({run});
  EXPECT_EQ(a->run(id, run)->status, RunStatus::queued);
  const auto again = loser->cluster()->claim_runs(10);
  ASSERT_EQ(again.size(), 1U);
  EXPECT_EQ(again.front().run.completed, 2);
  EXPECT_THROW(winner->record_episode(episode(id, 2, run), {}), LeaseLost);
  EXPECT_TRUE(loser->cluster()->holds(run));
  EXPECT_FALSE(winner->cluster()->holds(run));
  // A replica never claims its own run, even with its lease ended (its heartbeat renews it).
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  EXPECT_TRUE(loser->cluster()->claim_runs(10).empty());
  EXPECT_EQ(loser->cluster()->renew("http://x:1"), std::vector<std::int64_t>{run});

  // A cancel asked for while no replica holds it comes with the claim.
  loser->request_cancel(run);
  loser->cluster()->release_runs({run});
  const auto cancelled = a->cluster()->claim_runs(10);
  ASSERT_EQ(cancelled.size(), 1U);
  EXPECT_TRUE(cancelled.front().cancel_requested);
  // A start-up under a name that held runs before hands them back.
  a->cluster()->release_own_runs();
  EXPECT_EQ(b->cluster()->claim_runs(10).size(), 1U);
  const auto unfinished = c->cluster()->unfinished_runs();
  ASSERT_EQ(unfinished.size(), 1U);
  EXPECT_EQ(unfinished.front().second, "b");
  // Only the runs a replica holds or whose lease ended are interrupted by it.
  EXPECT_EQ(c->interrupt_unfinished_runs(), 0);
  EXPECT_EQ(b->interrupt_unfinished_runs(), 1);
}

TEST(PostgresCluster, MessagesReachTheOtherReplicasInCommitOrder) {
  sanrl::test::TempPostgresDatabase pg;
  auto a = replica(pg.uri(), "a", 10), b = replica(pg.uri(), "b", 10);
  std::mutex m;
  std::vector<json> heard;
  std::atomic<int> resyncs{0};
  b->cluster()->listen(
      [&](const std::string& payload) {
        std::lock_guard lock(m);
        heard.push_back(json::parse(payload));
      },
      [&] { ++resyncs; });
  const auto heard_kind = [&](const std::string& kind) {
    std::lock_guard lock(m);
    return std::any_of(heard.begin(), heard.end(), [&](const json& j) { return j.value("kind", "") == kind; });
  };
  // The listener is up once it hears a ping.
  ASSERT_TRUE(sanrl::test::eventually([&] {
    a->cluster()->notify(R"({"kind":"ping","from":"a"})");
    return heard_kind("ping");
  }));
  const auto changes = [&] {  // what was heard, but the pings (more may come after the first)
    std::lock_guard lock(m);
    std::vector<json> out;
    for (const auto& j : heard)
      if (j.value("kind", "") != "ping") out.push_back(j);
    return out;
  };
  ASSERT_TRUE(a->put_network({"navigation", json::object(), true}));
  const auto id = a->create_agent(new_agent()).id;
  a->set_priorities(id, {{"reach_target", 0.25}, {"stay_safe", 1.0}});
  const auto run = a->create_run({0, id, RunMode::train, Pace::max, 10, 0, RunStatus::queued, "", "", ""}).id;
  a->set_run_status(run, RunStatus::running);
  b->request_cancel(run);
  a->set_run_status(run, RunStatus::cancelled);
  ASSERT_TRUE(sanrl::test::eventually([&] { return changes().size() >= 6; }));
  const auto got = changes();
  ASSERT_EQ(got.size(), 6U);
  EXPECT_EQ(got[0], (json{{"kind", "agent"}, {"from", "a"}, {"id", id}}));
  EXPECT_EQ(got[1]["priorities"], (json{{"reach_target", 0.25}, {"stay_safe", 1.0}})) << got[1];
  EXPECT_EQ(got[2]["kind"], "run");
  EXPECT_EQ(got[2]["owner"], "a");
  EXPECT_EQ(got[2]["run"]["status"], "queued");
  EXPECT_EQ(got[3]["run"]["status"], "running");
  EXPECT_EQ(got[4], (json{{"kind", "cancel"}, {"from", "b"}, {"agent", id}, {"run", run}})) << "its own, too";
  EXPECT_EQ(got[5]["run"]["status"], "cancelled");
  EXPECT_FALSE(got[5]["run"]["finished_at"].get<std::string>().empty());
  EXPECT_EQ(resyncs, 0);
}

// The listener's connection dropped (a server restart): made again, and the host told to read
// again what it keeps.
TEST(PostgresCluster, TheListenerComesBackAndAsksForAResync) {
  sanrl::test::TempPostgresDatabase pg;
  auto a = replica(pg.uri(), "a", 10), b = replica(pg.uri(), "b", 10);
  std::atomic<int> pings{0}, resyncs{0};
  b->cluster()->listen([&](const std::string&) { ++pings; }, [&] { ++resyncs; });
  ASSERT_TRUE(sanrl::test::eventually([&] {
    a->cluster()->notify("{}");
    return pings > 0;
  }));
  pg.drop_connections();
  ASSERT_TRUE(sanrl::test::eventually([&] { return resyncs > 0; }));
  // And the stores' own connections come back by themselves: a read is tried again once.
  EXPECT_EQ(a->schema_version(), k_schema_version);
  const int before = pings;
  ASSERT_TRUE(sanrl::test::eventually([&] {
    try {
      a->cluster()->notify("{}");
    } catch (const StoreUnavailable&) {
    }
    return pings > before;
  }));
  b->cluster()->stop_listening();
}

INSTANTIATE_TEST_SUITE_P(Backends, Stores, testing::Values("sqlite", "postgres"),
                         [](const testing::TestParamInfo<std::string>& p) { return p.param; });

}  // namespace
