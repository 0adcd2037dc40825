// sanrld on PostgreSQL as a user runs it: --db postgresql://..., on a real PostgreSQL 15
// (tests/support/postgres.sh). What the SQLite daemon keeps, it keeps: a run killed with
// SIGKILL loses no committed episode, and the same seed learns the same values on either backend.
#include <signal.h>

#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"
#include "tests/support/postgres.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::eventually;
using sanrl::test::TempDir;
using sanrl::test::TempPostgresDatabase;
using namespace std::chrono_literals;

const json k_agent = {{"network", "navigation"},
                      {"learner", "san-rl"},
                      {"world", {{"kind", "sim"}, {"map", "paper"}}},
                      {"seed", 2002}};

// state/module -> value of an agent's Q-table as served.
std::map<std::string, double> q_values(const Daemon& d, std::int64_t id) {
  std::map<std::string, double> out;
  const auto table = d.get("/v1/agents/" + std::to_string(id) + "/qtable").json();
  for (const auto& e : table["entries"])
    out[e["state"].dump() + " " + e["module"].get<std::string>()] = e["value"].get<double>();
  return out;
}

TEST(PostgresDaemon, KillMidRunLosesNothingAndLearnsAsOnSqlite) {
  TempPostgresDatabase pg;
  std::int64_t id = 0, run = 0;
  {
    Daemon d(pg.uri());
    id = d.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
    const auto base = "/v1/agents/" + std::to_string(id);
    run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 100000}}).json()["id"].get<std::int64_t>();
    ASSERT_TRUE(eventually([&] { return d.get(base + "/episodes?limit=1").json()["total"].get<int>() >= 300; }));
    d.signal(SIGKILL);
    EXPECT_EQ(d.wait(5s), 128 + SIGKILL);
  }
  Daemon d(pg.uri());
  const auto base = "/v1/agents/" + std::to_string(id);
  EXPECT_EQ(d.get(base + "/runs/" + std::to_string(run)).json()["status"], "interrupted");
  const auto stored = d.get(base + "/episodes?limit=1").json()["total"].get<std::int64_t>();
  EXPECT_EQ(d.get(base).json()["episodes"], stored);

  // The same seed on SQLite, trained to the same count: the same values and the same episodes.
  TempDir dir;
  Daemon lite(dir.path() + "/sanrl.db");
  const auto lite_id = lite.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto lite_run = lite.post("/v1/agents/" + std::to_string(lite_id) + "/runs", {{"mode", "train"}, {"episodes", stored}});
  ASSERT_EQ(lite_run.status, 202) << lite_run.body;
  EXPECT_EQ(lite.wait_run(lite_id, lite_run.json()["id"].get<std::int64_t>())["status"], "completed");
  const auto expected = q_values(lite, lite_id);
  EXPECT_FALSE(expected.empty()) << lite.get("/v1/agents/" + std::to_string(lite_id) + "/qtable").body;
  EXPECT_EQ(q_values(d, id), expected);
  auto page = [](const Daemon& daemon, std::int64_t agent) {
    auto items = daemon.get("/v1/agents/" + std::to_string(agent) + "/episodes?offset=100&limit=50").json()["items"];
    for (auto& e : items) e.erase("run_id");
    return items;
  };
  EXPECT_EQ(page(d, id), page(lite, lite_id));

  // And the agent goes on learning from where it was.
  const auto again = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 5}});
  ASSERT_EQ(again.status, 202) << again.body;
  EXPECT_EQ(d.wait_run(id, again.json()["id"].get<std::int64_t>())["status"], "completed");
  EXPECT_EQ(d.get(base).json()["episodes"], stored + 5);
}

// Each start-up problem is named, with exit 2, and nothing is served.
TEST(PostgresDaemon, StartUpProblemsAreNamed) {
  TempPostgresDatabase pg;
  auto start = [](std::vector<std::string> args) {
    args.insert(args.begin(), {SANRLD, "--listen", "127.0.0.1:0"});
    return sanrl::test::run_process(args);
  };
  const auto missing = start({"--db", pg.uri_of("no_such_database")});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("--db: PostgreSQL at"), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("database \"no_such_database\" does not exist"), std::string::npos) << missing.err;

  const auto unreachable = start({"--db", "postgresql://127.0.0.1:1/sanrl?connect_timeout=5"});
  EXPECT_EQ(unreachable.exit_code, 2);
  EXPECT_NE(unreachable.err.find("--db: PostgreSQL at postgresql://127.0.0.1:1/sanrl"), std::string::npos) << unreachable.err;

  const auto password = start({"--db", "postgresql://ann:s3cret@127.0.0.1:1/sanrl"});
  EXPECT_EQ(password.exit_code, 2);
  EXPECT_NE(password.err.find("--db: the URI holds a password"), std::string::npos) << password.err;
  EXPECT_EQ(password.err.find("s3cret"), std::string::npos) << "the password is not repeated";
  const auto encoded = start({"--db", pg.uri() + "&pass%77ord=s3cret"});  // libpq decodes the key
  EXPECT_EQ(encoded.exit_code, 2);
  EXPECT_NE(encoded.err.find("--db: the URI holds a password"), std::string::npos) << encoded.err;

  TempDir dir;
  const auto lite = start({"--db", dir.path() + "/sanrl.db", "--db-password-file", dir.write("pw", "x")});
  EXPECT_EQ(lite.exit_code, 2);
  EXPECT_NE(lite.err.find("--db-password-file: only for a PostgreSQL --db"), std::string::npos) << lite.err;

  const auto a_dir = start({"--db", pg.uri(), "--db-password-file", dir.path()});
  EXPECT_EQ(a_dir.exit_code, 2);
  EXPECT_NE(a_dir.err.find("is a directory, not a file"), std::string::npos) << a_dir.err;
  const auto no_file = start({"--db", pg.uri(), "--db-password-file", dir.path() + "/none"});
  EXPECT_EQ(no_file.exit_code, 2);
  EXPECT_NE(no_file.err.find("--db-password-file: cannot read"), std::string::npos) << no_file.err;

  // A password from --db-password-file: a wrong one is named, the right one serves.
  const auto as_role = pg.own_by_password_role();
  const auto wrong = start({"--db", as_role, "--db-password-file", dir.write("wrong", "not-it\n")});
  EXPECT_EQ(wrong.exit_code, 2);
  EXPECT_NE(wrong.err.find("password authentication failed for user \"sanrl_password\""), std::string::npos) << wrong.err;
  {
    Daemon right(as_role, {"--db-password-file", dir.write("right", TempPostgresDatabase::password() + "\n")});
    EXPECT_EQ(right.post("/v1/agents", k_agent).status, 201);
  }

  // One daemon per database until replicas share runs.
  Daemon first(pg.uri());
  const auto second = start({"--db", pg.uri()});
  EXPECT_EQ(second.exit_code, 2);
  EXPECT_NE(second.err.find("is in use by another sanrld"), std::string::npos) << second.err;
  EXPECT_EQ(first.get("/v1/health").status, 200);
}

// The server drops the daemon's connection (a restart, pg_terminate_backend): the daemon
// connects again and serves; but if another daemon took the database meanwhile, the first
// one never writes to it again.
TEST(PostgresDaemon, ALostConnectionIsRemadeUnlessTheDatabaseWasTaken) {
  TempPostgresDatabase pg;
  const auto drop_connections = [&] { pg.drop_connections(); };
  Daemon first(pg.uri());
  ASSERT_EQ(first.post("/v1/agents", k_agent).status, 201);
  drop_connections();
  // The request that finds the connection gone fails; the next ones are served again.
  EXPECT_TRUE(eventually([&] { return first.post("/v1/agents", k_agent).status == 201; }, 10s));
  EXPECT_EQ(first.get("/v1/agents").json()["total"], 2);

  drop_connections();
  Daemon second(pg.uri());  // the database is free while the first is away: the second takes it
  ASSERT_EQ(second.post("/v1/agents", k_agent).status, 201);
  for (int i = 0; i < 3; ++i) {
    const auto r = first.post("/v1/agents", k_agent);
    EXPECT_EQ(r.status, 500) << r.body;
    if (i > 0) {
      EXPECT_NE(r.body.find("in use by another sanrld"), std::string::npos) << r.body;
    }
  }
  EXPECT_EQ(second.get("/v1/agents").json()["total"], 3) << "the first daemon wrote nothing more";
}

}  // namespace
