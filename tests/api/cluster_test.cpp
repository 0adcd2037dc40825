// Several sanrld replicas on one PostgreSQL database, as an operator runs them: any replica
// answers for any agent, a run is executed by one, priorities changed through one reach a run
// on another, a killed replica's run moves and learns exactly what one process would have,
// and a stopping one hands its runs over at once (docs/cluster.md).
#include <signal.h>

#include <chrono>
#include <map>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"
#include "tests/support/postgres.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::eventually;
using sanrl::test::StreamClient;
using sanrl::test::TempDir;
using sanrl::test::TempPostgresDatabase;
using sanrl::test::agent_path;
using sanrl::test::stored_episodes;
using sanrl::test::q_values;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const json k_agent = {{"network", "navigation"},
                      {"learner", "san-rl"},
                      {"world", {{"kind", "sim"}, {"map", "paper"}}},
                      {"seed", 2002}};

std::vector<std::string> replica(const std::string& name, const std::string& lease = "1") {
  return {"--replica", name, "--lease", lease};
}

// The Q-table one process learns with the same seed in the same number of episodes.
std::map<std::string, double> single_process(std::int64_t episodes) {
  TempDir dir;
  Daemon lite(dir.path() + "/sanrl.db");
  const auto id = lite.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto run = lite.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", episodes}});
  EXPECT_EQ(run.status, 202) << run.body;
  EXPECT_EQ(lite.wait_run(id, run.json()["id"].get<std::int64_t>())["status"], "completed");
  return q_values(lite, id);
}

TEST(Cluster, AnyReplicaAnswersForAnyAgent) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a")), b(pg.uri(), replica("b")), c(pg.uri(), replica("c"));
  const auto created = a.post("/v1/agents", k_agent);
  ASSERT_EQ(created.status, 201) << created.body;
  const auto id = created.json()["id"].get<std::int64_t>();
  for (const Daemon* d : {&b, &c})
    ASSERT_TRUE(eventually([&] { return d->get(agent_path(id)).status == 200; }, 5s)) << "heard of on every replica";
  EXPECT_EQ(c.get("/v1/agents").json()["total"], 1);

  ASSERT_EQ(b.put(agent_path(id) + "/priorities", {{"reach_target", 0.25}}).status, 200);
  for (const Daemon* d : {&a, &c})
    EXPECT_TRUE(eventually([&] { return d->get(agent_path(id) + "/priorities").json()["reach_target"] == 0.25; }, 5s));
  EXPECT_TRUE(eventually([&] { return a.get(agent_path(id)).json()["priorities"]["reach_target"] == 0.25; }, 5s))
      << "the agent as served, not only its priorities, is read again";

  // A run started through one is seen, with its progress, through the others; one at a time.
  const auto run = c.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 400}});
  ASSERT_EQ(run.status, 202) << run.body;
  const auto run_id = run.json()["id"].get<std::int64_t>();
  EXPECT_EQ(a.post(agent_path(id) + "/runs", {{"mode", "test"}, {"episodes", 1}}).status, 409);
  EXPECT_EQ(a.wait_run(id, run_id)["status"], "completed");
  EXPECT_TRUE(eventually([&] { return b.get(agent_path(id)).json()["episodes"] == 400; }, 5s)) << b.get(agent_path(id)).body;
  EXPECT_TRUE(eventually([&] { return b.get(agent_path(id)).json()["run"].is_null(); }, 5s));
  EXPECT_EQ(q_values(a, id), q_values(b, id));
  EXPECT_EQ(b.get(agent_path(id) + "/policy").body, c.get(agent_path(id) + "/policy").body);

  // A run on one replica is cancelled through another.
  const auto long_run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  ASSERT_EQ(long_run.status, 202);
  const auto long_id = long_run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return stored_episodes(b, id) > 450; }));
  EXPECT_EQ(b.request("DELETE", agent_path(id) + "/runs/" + std::to_string(long_id)).status, 202);
  EXPECT_EQ(b.wait_run(id, long_id, 10s)["status"], "cancelled");

  // Deleted through one, gone from all.
  EXPECT_EQ(c.request("DELETE", agent_path(id)).status, 204);
  for (const Daemon* d : {&a, &b}) EXPECT_TRUE(eventually([&] { return d->get(agent_path(id)).status == 404; }, 5s));
}

// A network replaced through one replica (PUT /v1/networks/{name}) is the one another replica
// builds its next agent on, though it had read the network before: the replace tells every
// replica to read it again.
TEST(Cluster, ANetworkReplacedThroughOneReplicaIsReadAgainByTheOthers) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a")), b(pg.uri(), replica("b"));
  json doc = json::parse(a.get("/v1/networks/navigation").body)["network"];
  doc["name"] = "mine";
  ASSERT_EQ(a.post("/v1/networks", doc).status, 201);
  json agent = k_agent;
  agent["network"] = "mine";
  const auto first = b.post("/v1/agents", agent);  // b reads (and keeps) the document
  ASSERT_EQ(first.status, 201) << first.body;
  EXPECT_EQ(first.json()["priorities"]["reach_target"], 1.0);
  const auto first_id = first.json()["id"].get<std::int64_t>();
  EXPECT_EQ(a.put("/v1/networks/mine", doc).status, 409) << "agent on b uses it";
  ASSERT_EQ(b.request("DELETE", agent_path(first_id)).status, 204);
  doc["goals"][0]["priority"] = 1.5;
  const auto replaced = a.put("/v1/networks/mine", doc);
  ASSERT_EQ(replaced.status, 200) << replaced.body;
  EXPECT_TRUE(eventually(
      [&] {
        const auto created = b.post("/v1/agents", agent);
        if (created.status != 201) return false;
        const bool fresh = created.json()["priorities"]["reach_target"] == 1.5;
        if (!fresh) (void)b.request("DELETE", agent_path(created.json()["id"].get<std::int64_t>()));
        return fresh;
      },
      5s))
      << "b still builds agents on the document it read before the replace";
}

// Two replicas changing different goals of one agent at the same moment: both changes hold,
// on every replica and in the database.
TEST(Cluster, ChangesOfTwoGoalsThroughTwoReplicasAtOnceBothHold) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a")), b(pg.uri(), replica("b"));
  const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return b.get(agent_path(id)).status == 200; }, 5s));
  for (int k = 1; k <= 8; ++k) {
    const double target = k + 0.5, safe = k + 0.25;
    int status_a = 0, status_b = 0;
    std::thread ta([&] { status_a = a.put(agent_path(id) + "/priorities", {{"reach_target", target}}).status; });
    std::thread tb([&] { status_b = b.put(agent_path(id) + "/priorities", {{"stay_safe", safe}}).status; });
    ta.join();
    tb.join();
    ASSERT_EQ(status_a, 200);
    ASSERT_EQ(status_b, 200);
    const json both = {{"reach_target", target}, {"stay_safe", safe}};
    for (const Daemon* d : {&a, &b})
      EXPECT_TRUE(eventually([&] { return d->get(agent_path(id) + "/priorities").json() == both; }, 5s))
          << "round " << k << ": " << d->get(agent_path(id) + "/priorities").body;
  }
}

// A run started through one replica and the agent deleted through another at the same moment:
// one of them wins, never both, never a 500, and no replica keeps a deleted agent.
TEST(Cluster, ARunAndADeleteAtOnceThroughTwoReplicas) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a")), b(pg.uri(), replica("b"));
  for (int k = 0; k < 8; ++k) {
    const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
    ASSERT_TRUE(eventually([&] { return b.get(agent_path(id)).status == 200; }, 5s));
    sanrl::test::HttpResult run, del;
    std::thread ta([&] { run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 50}}); });
    std::thread tb([&] { del = b.request("DELETE", agent_path(id)); });
    ta.join();
    tb.join();
    if (del.status == 204) {
      EXPECT_EQ(run.status, 404) << run.body;
      for (const Daemon* d : {&a, &b}) EXPECT_TRUE(eventually([&] { return d->get(agent_path(id)).status == 404; }, 5s));
    } else {
      EXPECT_EQ(del.status, 409) << del.body;
      ASSERT_EQ(run.status, 202) << run.body;
      EXPECT_EQ(a.wait_run(id, run.json()["id"].get<std::int64_t>())["status"], "completed");
      EXPECT_EQ(b.request("DELETE", agent_path(id)).status, 204);
    }
  }
  for (const Daemon* d : {&a, &b})
    EXPECT_TRUE(eventually([&] { return d->get("/v1/agents").json()["total"] == 0; }, 5s)) << d->get("/v1/agents").body;
}

// Priorities changed through one replica reach a run executing on another: the run's next
// episodes run under them. The time they take is printed (bench/cluster.sh measures it).
TEST(Cluster, PrioritiesReachARunOnAnotherReplica) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a")), b(pg.uri(), replica("b"));
  const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return b.get(agent_path(id)).status == 200; }, 5s));
  const auto run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  ASSERT_EQ(run.status, 202);
  ASSERT_TRUE(eventually([&] { return stored_episodes(a, id) > 100; }));
  const auto t0 = Clock::now();
  ASSERT_EQ(b.put(agent_path(id) + "/priorities", {{"stay_safe", 0.125}}).status, 200);
  ASSERT_TRUE(eventually([&] { return a.get(agent_path(id) + "/priorities").json()["stay_safe"] == 0.125; }, 5s));
  const auto seen = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  const auto from = stored_episodes(a, id) + 1;  // an episode that ended after the run's replica had them
  std::cout << "priorities reached the run's replica within " << seen << " ms (polled)\n";
  ASSERT_TRUE(eventually([&] { return stored_episodes(a, id) > from + 20; }));
  const auto page = a.get(agent_path(id) + "/episodes?offset=" + std::to_string(from) + "&limit=20").json()["items"];
  ASSERT_EQ(page.size(), 20U);
  for (const auto& e : page) EXPECT_EQ(e["priorities"]["stay_safe"], 0.125) << e.dump();
  EXPECT_EQ(a.request("DELETE", agent_path(id) + "/runs/" + std::to_string(run.json()["id"].get<std::int64_t>())).status, 202);
}

// SIGKILL in the middle of a run: its lease ends, another replica claims the run and resumes
// it from the last committed episode, and what it learns is exactly what one process learns.
TEST(Cluster, AKilledReplicasRunMovesAndLearnsAsOneProcess) {
  constexpr std::int64_t k_episodes = 1500;
  TempPostgresDatabase pg;
  auto a = std::make_unique<Daemon>(pg.uri(), replica("a"));
  Daemon b(pg.uri(), replica("b"));
  const auto id = a->post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto run = a->post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", k_episodes}});
  ASSERT_EQ(run.status, 202);
  const auto run_id = run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return stored_episodes(b, id) >= 300; }));
  a->signal(SIGKILL);
  ASSERT_EQ(a->wait(5s), 128 + SIGKILL);
  const auto killed_at = Clock::now();
  const auto at_kill = stored_episodes(b, id);
  ASSERT_TRUE(eventually([&] { return stored_episodes(b, id) > at_kill; }, 20s)) << b.log();
  std::cout << "resumed on b " << std::chrono::duration<double>(Clock::now() - killed_at).count()
            << " s after the kill (lease 1 s)\n";
  EXPECT_EQ(b.wait_run(id, run_id)["status"], "completed");
  EXPECT_NE(b.log().find("run " + std::to_string(run_id) + " claimed, resuming at " + std::to_string(at_kill)),
            std::string::npos)
      << "from the last committed episode: " << b.log();
  EXPECT_EQ(stored_episodes(b, id), k_episodes);
  EXPECT_NE(b.get("/metrics").body.find("sanrl_cluster_runs_moved_total{event=\"claimed\"} 1\n"), std::string::npos);
  EXPECT_EQ(b.get(agent_path(id)).json()["episodes"], k_episodes);
  EXPECT_EQ(b.get(agent_path(id) + "/runs/" + std::to_string(run_id)).json()["completed"], k_episodes);
  const auto expected = single_process(k_episodes);
  ASSERT_FALSE(expected.empty());
  EXPECT_EQ(q_values(b, id), expected);
}

// SIGTERM: the replica hands its runs back as it stops; another claims them at once, long
// before the lease (30 s here) would have ended.
TEST(Cluster, AStoppingReplicaHandsItsRunsOver) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a", "30")), b(pg.uri(), replica("b", "30"));
  const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  ASSERT_EQ(run.status, 202);
  const auto run_id = run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return stored_episodes(b, id) >= 100; }));
  a.signal(SIGTERM);
  ASSERT_EQ(a.wait(10s), 0) << a.log();
  const auto stopped = Clock::now();
  EXPECT_NE(a.log().find("handed back to the other replicas"), std::string::npos) << a.log();
  const auto at_stop = stored_episodes(b, id);
  ASSERT_TRUE(eventually([&] { return stored_episodes(b, id) > at_stop; }, 10s)) << "claimed before the 30 s lease: " << b.log();
  std::cout << "running on b " << std::chrono::duration<double>(Clock::now() - stopped).count()
            << " s after a stopped\n";
  EXPECT_EQ(b.get(agent_path(id) + "/runs/" + std::to_string(run_id)).json()["status"], "running");
  EXPECT_EQ(b.request("DELETE", agent_path(id) + "/runs/" + std::to_string(run_id)).status, 202);
  EXPECT_EQ(b.wait_run(id, run_id, 10s)["status"], "cancelled");
}

// A replica starting, or stopping with no run of its own, touches no other replica's run.
TEST(Cluster, StartUpAndShutdownTouchOnlyTheirOwnRuns) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a", "30"));
  const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  const auto run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  const auto run_id = run.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return stored_episodes(a, id) >= 50; }));
  {
    Daemon b(pg.uri(), replica("b", "30"));
    EXPECT_EQ(b.get(agent_path(id)).json()["run"]["status"], "running") << "b hosts a's run as a's";
    b.signal(SIGTERM);
    EXPECT_EQ(b.wait(10s), 0);
  }
  const auto now = stored_episodes(a, id);
  EXPECT_TRUE(eventually([&] { return stored_episodes(a, id) > now + 50; })) << "still a's, still running";
  EXPECT_EQ(a.get(agent_path(id) + "/runs/" + std::to_string(run_id)).json()["status"], "running");
  EXPECT_EQ(a.log().find("claimed"), std::string::npos);
}

// A client of any replica sees the stream of any agent, whichever replica runs it.
TEST(Cluster, AStreamIsServedByEveryReplica) {
  TempPostgresDatabase pg;
  Daemon a(pg.uri(), replica("a")), b(pg.uri(), replica("b"));
  const auto id = a.post("/v1/agents", k_agent).json()["id"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return b.get(agent_path(id)).status == 200; }, 5s));
  StreamClient stream(b.port(), agent_path(id) + "/stream?episode_hz=0");
  const auto run = a.post(agent_path(id) + "/runs", {{"mode", "train"}, {"episodes", 3000}, {"pace", "max"}});
  ASSERT_EQ(run.status, 202);
  std::int64_t last = -1;
  int ticks = 0, episodes = 0;
  ASSERT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "tick") ++ticks;
        if (f["type"] == "episode") {
          ++episodes;
          EXPECT_GT(f["episode"].get<std::int64_t>(), last) << "in order";
          last = f["episode"].get<std::int64_t>();
        }
        return ticks > 5 && episodes > 20;
      },
      20s));
  // Priorities changed through the run's replica reach this replica's client too (once each:
  // they are this replica's own frame, not relayed).
  ASSERT_EQ(a.put(agent_path(id) + "/priorities", {{"stay_safe", 0.5}}).status, 200);
  int priorities = 0;
  EXPECT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "priorities") {
          ++priorities;
          EXPECT_EQ(f["priorities"]["stay_safe"], 0.5);
        }
        return f["type"] == "run" && f["run"]["status"] == "completed";
      },
      60s));
  EXPECT_EQ(priorities, 1);
}

}  // namespace
