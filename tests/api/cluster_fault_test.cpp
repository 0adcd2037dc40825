// PostgreSQL restarted in the middle of a run, under two replicas: meanwhile the routes that
// need the database answer 503 with a JSON error and readiness says so (liveness does not);
// the replicas reconnect with backoff; the run goes on; and when it ends, every episode is
// stored exactly once and the Q-table is the one a single process learns. The server here is
// a private one (tests/support/postgres.sh), restarted without disturbing the other tests'.
#include <chrono>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "storage/postgres.hpp"
#include "tests/support/daemon.hpp"
#include "tests/support/postgres.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::eventually;
using sanrl::test::TempDir;
using sanrl::test::agent_path;
using sanrl::test::q_values;
using sanrl::test::stored_episodes;
using namespace std::chrono_literals;

const json k_agent = {{"network", "navigation"},
                      {"learner", "san-rl"},
                      {"world", {{"kind", "sim"}, {"map", "paper"}}},
                      {"seed", 1234}};

// A PostgreSQL server of this test's own.
class PrivateServer {
 public:
  PrivateServer() : state_(dir_.path() + "/state") {
    script("start");
    std::ifstream in(state_);
    std::getline(in, admin_);
  }
  ~PrivateServer() { script("stop"); }
  void down() { script("down"); }
  void up() { script("up"); }
  [[nodiscard]] std::string database(const std::string& name) const {
    sanrl::storage::PgConnection(admin_).execute("CREATE DATABASE " + name);
    return sanrl::test::database_uri(admin_, name);
  }

 private:
  void script(const std::string& command) {
    const auto r = sanrl::test::run_process({"/bin/bash", SANRL_POSTGRES_SH, command, state_});
    if (r.exit_code != 0) throw std::runtime_error("postgres.sh " + command + ": " + r.err);
  }
  TempDir dir_;
  std::string state_, admin_;
};

TEST(ClusterFaults, PostgresRestartsInTheMiddleOfARun) {
  constexpr std::int64_t k_episodes = 2500;
  PrivateServer server;
  const auto uri = server.database("faults");
  Daemon a(uri, {"--replica", "a", "--lease", "2"}), b(uri, {"--replica", "b", "--lease", "2"});
  const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", k_episodes}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto run_id = run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return stored_episodes(a, id) >= 300; }));

  server.down();
  for (const Daemon* d : {&a, &b}) {
    const auto episodes = d->get(agent_path(id) + "/episodes");
    EXPECT_EQ(episodes.status, 503) << episodes.body;
    EXPECT_EQ(episodes.json()["error"]["code"], "unavailable") << episodes.body;
    EXPECT_EQ(episodes.headers.count("Retry-After"), 1U) << episodes.body;
    EXPECT_EQ(d->post("/v1/agents", k_agent).status, 503);
    const auto health = d->get("/v1/health");
    EXPECT_EQ(health.status, 200);
    EXPECT_EQ(health.json()["database"], "unreachable") << health.body;
    EXPECT_EQ(d->get("/v1/health/ready").status, 503);
    EXPECT_EQ(d->get("/v1/health/live").status, 200) << "an outage of the database restarts no replica";
    EXPECT_EQ(d->get(agent_path(id)).status, 200) << "what a replica holds in memory is still served";
  }
  std::this_thread::sleep_for(1500ms);
  server.up();

  for (const Daemon* d : {&a, &b}) EXPECT_TRUE(eventually([&] { return d->get("/v1/health/ready").status == 200; }, 30s));
  EXPECT_EQ(a.wait_run(id, run_id, 180s)["status"], "completed") << a.log() << b.log();
  // Every episode once: the indices 0..N-1, each stored one time.
  std::int64_t next = 0;
  for (std::int64_t offset = 0; offset < k_episodes; offset += 1000) {
    const auto page = a.get(agent_path(id) + "/episodes?offset=" + std::to_string(offset) + "&limit=1000").json();
    EXPECT_EQ(page["total"], k_episodes);
    for (const auto& e : page["items"]) EXPECT_EQ(e["index"].get<std::int64_t>(), next++);
  }
  EXPECT_EQ(next, k_episodes);
  EXPECT_EQ(b.get(agent_path(id)).json()["episodes"], k_episodes);

  TempDir dir;
  Daemon lite(dir.path() + "/sanrl.db");
  const auto lite_id = lite.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto lite_run = lite.post(agent_path(lite_id) + "/runs", {{"mode", "train"}, {"episodes", k_episodes}});
  EXPECT_EQ(lite.wait_run(lite_id, lite_run.json()["id"].get<std::int64_t>())["status"], "completed");
  const auto expected = q_values(lite, lite_id);
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(q_values(a, id), expected) << "nothing lost, nothing applied twice";
}

}  // namespace
