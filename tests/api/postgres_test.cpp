// sanrld on PostgreSQL as a user runs it: --db postgresql://..., on a real PostgreSQL 15
// (tests/support/postgres.sh). What the SQLite daemon keeps, it keeps: a run killed with
// SIGKILL loses no committed episode, and the same seed learns the same values on either backend.
#include <signal.h>

#include <fstream>
#include <map>
#include <tuple>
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
using sanrl::test::q_values;
using sanrl::test::stored_episodes;
using namespace std::chrono_literals;

const json k_agent = {{"network", "navigation"},
                      {"learner", "san-rl"},
                      {"world", {{"kind", "sim"}, {"map", "paper"}}},
                      {"seed", 2002}};

TEST(PostgresDaemon, KillMidRunLosesNothingAndLearnsAsOnSqlite) {
  constexpr std::int64_t k_episodes = 1200;
  TempPostgresDatabase pg;
  std::int64_t id = 0, run = 0, at_kill = 0;
  {
    Daemon d(pg.uri(), {"--lease", "1"});
    id = d.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
    const auto base = "/v1/agents/" + std::to_string(id);
    run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", k_episodes}}).json()["id"].get<std::int64_t>();
    ASSERT_TRUE(eventually([&] { return stored_episodes(d, id) >= 300; }));
    d.signal(SIGKILL);
    EXPECT_EQ(d.wait(5s), 128 + SIGKILL);
  }
  // The next daemon on the database (another process: another replica name) finds the run's
  // lease ended, claims the run and resumes it from its last committed episode.
  Daemon d(pg.uri(), {"--lease", "1"});
  const auto base = "/v1/agents/" + std::to_string(id);
  at_kill = stored_episodes(d, id);
  EXPECT_EQ(d.get(base).json()["episodes"], at_kill);
  EXPECT_EQ(d.wait_run(id, run)["status"], "completed");
  EXPECT_NE(d.log().find("resuming at " + std::to_string(at_kill)), std::string::npos) << d.log();
  EXPECT_EQ(d.get(base).json()["episodes"], k_episodes);

  // The same seed on SQLite, trained in one go: the same values and the same episodes.
  TempDir dir;
  Daemon lite(dir.path() + "/sanrl.db");
  const auto lite_id = lite.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto lite_run = lite.post("/v1/agents/" + std::to_string(lite_id) + "/runs", {{"mode", "train"}, {"episodes", k_episodes}});
  ASSERT_EQ(lite_run.status, 202) << lite_run.body;
  EXPECT_EQ(lite.wait_run(lite_id, lite_run.json()["id"].get<std::int64_t>())["status"], "completed");
  const auto expected = q_values(lite, lite_id);
  EXPECT_FALSE(expected.empty()) << lite.get("/v1/agents/" + std::to_string(lite_id) + "/qtable").body;
  EXPECT_EQ(q_values(d, id), expected);
  auto page = [](const Daemon& daemon, std::int64_t agent, std::int64_t offset) {
    auto items = daemon.get("/v1/agents/" + std::to_string(agent) + "/episodes?offset=" + std::to_string(offset) +
                            "&limit=50")
                     .json()["items"];
    for (auto& e : items) e.erase("run_id");
    return items;
  };
  EXPECT_EQ(page(d, id, at_kill - 25), page(lite, lite_id, at_kill - 25)) << "across the kill";

  // And the agent goes on learning from where it was.
  const auto again = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 5}});
  ASSERT_EQ(again.status, 202) << again.body;
  EXPECT_EQ(d.wait_run(id, again.json()["id"].get<std::int64_t>())["status"], "completed");
  EXPECT_EQ(d.get(base).json()["episodes"], k_episodes + 5);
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

  // Flags of replicas are for PostgreSQL only, and checked.
  for (const auto& [flag, value] : {std::pair{"--replica", "a"}, std::pair{"--advertise", "http://a:1"},
                                    std::pair{"--lease", "5"}}) {
    const auto r = start({"--db", dir.path() + "/sanrl.db", flag, value});
    EXPECT_EQ(r.exit_code, 2) << flag;
    EXPECT_NE(r.err.find(std::string(flag) + ": only for a PostgreSQL --db"), std::string::npos) << r.err;
  }
  for (const auto& [flag, value, message] :
       {std::tuple{"--lease", "0", "--lease: must be between 0.5 and 3600 seconds"},
        std::tuple{"--lease", "nan", "--lease: must be between"},
        std::tuple{"--advertise", "ftp://a:1", "--advertise: expected http://HOST:PORT"},
        std::tuple{"--advertise", "http://a:1/path", "--advertise: expected http://HOST:PORT"},
        std::tuple{"--advertise", "http://h:notaport", "--advertise: expected http://HOST:PORT, got \"http://h:notaport\""},
        std::tuple{"--advertise", "http://h:99999", "--advertise: expected http://HOST:PORT"},
        std::tuple{"--advertise", "http://:8080", "--advertise: expected http://HOST:PORT"},
        std::tuple{"--advertise", "http://", "--advertise: expected http://HOST:PORT, got \"http://\""},
        std::tuple{"--replica", "a\x01b", "--replica: at most 200 characters"}}) {
    const auto r = start({"--db", pg.uri(), flag, value});
    EXPECT_EQ(r.exit_code, 2) << flag << " " << value;
    EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  }

  // Replicas: a second daemon on the same database serves it too; one with the name of a live
  // one (whatever its lease) is refused.
  Daemon first(pg.uri(), {"--replica", "one", "--lease", "2"});
  const auto twin = start({"--db", pg.uri(), "--replica", "one", "--lease", "0.5"});
  EXPECT_EQ(twin.exit_code, 2);
  EXPECT_NE(twin.err.find("--replica one: a live replica has this name"), std::string::npos) << twin.err;
  Daemon second(pg.uri(), {"--advertise", "http://[::1]:9"});
  EXPECT_EQ(second.get("/v1/health").json()["database"], "ok");
  EXPECT_EQ(first.get("/v1/health").status, 200);
}

// The server drops the daemon's connections (pg_terminate_backend, as a restart does): the
// daemon connects again by itself and serves; a request meanwhile is 503, never a 500.
TEST(PostgresDaemon, ALostConnectionIsRemade) {
  TempPostgresDatabase pg;
  Daemon d(pg.uri());
  ASSERT_EQ(d.post("/v1/agents", k_agent).status, 201);
  for (int i = 0; i < 3; ++i) {
    pg.drop_connections();
    const auto r = d.post("/v1/agents", k_agent);
    EXPECT_TRUE(r.status == 201 || r.status == 503) << r.body;
    if (r.status == 503) {
      EXPECT_EQ(r.json()["error"]["code"], "unavailable") << r.body;
    }
    EXPECT_TRUE(eventually([&] { return d.get("/v1/agents").status == 200; }, 10s));
  }
  EXPECT_TRUE(eventually([&] { return d.post("/v1/agents", k_agent).status == 201; }, 10s));
  EXPECT_EQ(d.get("/v1/health/ready").status, 200);
}

}  // namespace
