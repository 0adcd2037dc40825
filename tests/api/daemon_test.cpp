// The daemon as a user meets it: the real sanrld on a free port with a temporary
// database, over HTTP and WebSocket.
#include <signal.h>

#include <filesystem>
#include <future>
#include <memory>
#include <optional>
#include <string>

#include <boost/asio.hpp>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include "agent/agent.hpp"
#include "agent/network.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "tests/support/daemon.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::eventually;
using sanrl::test::StreamClient;
using sanrl::test::TempDir;
using namespace std::chrono_literals;

const json k_agent = {{"name", "scout"},
                      {"network", "navigation"},
                      {"learner", "san-rl"},
                      {"world", {{"kind", "sim"}, {"map", "paper"}}},
                      {"seed", 2002}};

std::int64_t create_agent(const Daemon& d, json body = k_agent) {
  const auto r = d.post("/v1/agents", body);
  EXPECT_EQ(r.status, 201) << r.body;
  return r.json()["id"].get<std::int64_t>();
}

json wait_run(const Daemon& d, std::int64_t agent, std::int64_t run) {
  auto last = d.wait_run(agent, run);
  EXPECT_NE(last["status"], "running") << last;
  return last;
}

// How an episode ended on the stream: its tick frames, the time of the latest, and the
// duration its episode frame gave (-1 until seen); why the reading stopped short, if it did.
struct EpisodeEnd {
  int ticks = 0;
  double last_tick = -1, duration = -1;
  std::string short_of;
};

// Reads frames until the episode is stored and its last tick, which a client's tick rate may
// hold back up to a period, is seen.
EpisodeEnd read_to_episode_end(StreamClient& stream, std::int64_t episode) {
  EpisodeEnd e;
  const auto seen = stream.until(
      [&](const json& f) {
        const auto type = f["type"].get<std::string>();
        if (type == "episodes" && f["last"] == episode) e.duration = f["last_episode"]["duration"].get<double>();
        if (type == "tick" && f["episode"] == episode) {
          ++e.ticks;
          e.last_tick = std::max(e.last_tick, f["time"].get<double>());
        }
        if (type == "episode" && f["episode"] == episode) e.duration = f["duration"].get<double>();
        return e.duration >= 0 && e.last_tick >= e.duration;
      },
      120s);
  if (!seen) e.short_of = seen.message();
  return e;
}

std::string enemy_module(const json& policy) {
  for (const auto& p : policy["policy"])
    if (p["state"] == json::array({"Enemy"})) return p["module"].get<std::string>();
  return "";
}

// The user story: create, train while watching the stream, re-prioritize, read back,
// restart and find everything there.
TEST(Daemon, TrainWatchReconfigureAndRestart) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  json qtable, episodes_page, policy_go;
  std::int64_t id = 0;
  {
    Daemon d(db);
    EXPECT_EQ(d.get("/v1/health").json()["status"], "ok");
    const auto networks = d.get("/v1/networks").json();
    ASSERT_EQ(networks["items"][0]["name"], "navigation");
    EXPECT_EQ(d.get("/v1/maps/fig6").status, 200);
    const auto maps = d.get("/v1/maps").json();
    ASSERT_EQ(maps["items"].size(), 4U);
    EXPECT_EQ(maps["items"][0]["name"], "paper") << "built-ins first, in their order";
    EXPECT_EQ(maps["items"][1]["name"], "fig6");
    id = create_agent(d);
    const auto base = "/v1/agents/" + std::to_string(id);
    StreamClient stream(d.port(), base + "/stream");
    const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 200}});
    ASSERT_EQ(run.status, 202) << run.body;
    EXPECT_EQ(d.post(base + "/runs", {{"mode", "train"}, {"episodes", 5}}).status, 409) << "one run per agent";
    // The stream shows the run, its decisions and its episodes.
    bool saw_decision = false, saw_episode = false, saw_run = false;
    EXPECT_TRUE(stream.until(
        [&](const json& f) {
          const auto type = f["type"].get<std::string>();
          EXPECT_EQ(f["agent_id"], id);
          if (type == "decision") {
            saw_decision = true;
            EXPECT_TRUE(f["activation"].contains("Hide"));
            EXPECT_TRUE(f["state"].is_array());
            // SAN-RL selects once an activation reaches θ, which starts at 45 and only decays.
            EXPECT_TRUE(f["threshold"].is_number()) << f.dump();
            if (f["threshold"].is_number()) {
              EXPECT_GT(f["threshold"].get<double>(), 0);
              EXPECT_LE(f["threshold"].get<double>(), 45);
              if (!f["explored"].get<bool>()) {  // the greedy choice reached θ; an explored one need not
                EXPECT_GE(f["activation"][f["module"].get<std::string>()].get<double>(), f["threshold"].get<double>());
              }
            }
          }
          if (type == "episodes") {  // by default, episodes come in batches
            saw_episode = true;
            EXPECT_GE(f["count"].get<int>(), 1);
            EXPECT_TRUE(f["components"].contains("stay_safe"));
            EXPECT_EQ(f["last_episode"]["episode"], f["last"]);
          }
          if (type == "run") saw_run = true;
          return saw_decision && saw_episode && saw_run;
        },
        120s));
    const auto finished = wait_run(d, id, run.json()["id"].get<std::int64_t>());
    EXPECT_EQ(finished["status"], "completed");
    EXPECT_EQ(finished["completed"], 200);

    // The flip both ways, with no retraining: the episode count does not move.
    auto pr = d.put(base + "/priorities", {{"stay_safe", 1.1}});
    ASSERT_EQ(pr.status, 200) << pr.body;
    EXPECT_EQ(pr.json(), json({{"reach_target", 1.0}, {"stay_safe", 1.1}}));
    EXPECT_EQ(enemy_module(d.get(base + "/policy").json()), "Hide");
    ASSERT_EQ(d.put(base + "/priorities", {{"reach_target", 1.1}, {"stay_safe", 1.0}}).status, 200);
    policy_go = d.get(base + "/policy").json();
    EXPECT_EQ(enemy_module(policy_go), "GoToTarget");
    EXPECT_EQ(d.get(base).json()["episodes"], 200);
    for (const auto& p : policy_go["policy"]) {
      if (p["state"] == json::array({"AtTarget"})) {
        EXPECT_TRUE(p["module"].is_null()) << "nothing can run there";
      }
    }

    episodes_page = d.get(base + "/episodes?mode=train&offset=190&limit=20").json();
    EXPECT_EQ(episodes_page["total"], 200);
    ASSERT_EQ(episodes_page["items"].size(), 10U);
    const auto& e = episodes_page["items"][0];
    EXPECT_EQ(e["index"], 190);
    for (const char* key : {"mode", "reward", "components", "outcome", "duration", "priorities"})
      EXPECT_TRUE(e.contains(key)) << key;
    EXPECT_EQ(e["priorities"], json({{"reach_target", 1.0}, {"stay_safe", 1.0}})) << "trained at equal priorities";
    qtable = d.get(base + "/qtable").json();
    EXPECT_FALSE(qtable["entries"].empty());
    const auto metrics = d.get("/metrics");
    EXPECT_NE(metrics.body.find("sanrl_episodes_total{agent=\"" + std::to_string(id) + "\",mode=\"train\"} 200"),
              std::string::npos)
        << metrics.body;
    EXPECT_NE(metrics.body.find("sanrl_http_requests_total{route=\"/v1/agents\",status=\"201\"} 1"), std::string::npos);
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait(5s), 0) << d.log();
  }
  Daemon again(db);
  const auto base = "/v1/agents/" + std::to_string(id);
  const auto agent = again.get(base).json();
  EXPECT_EQ(agent["episodes"], 200);
  EXPECT_EQ(agent["priorities"], json({{"reach_target", 1.1}, {"stay_safe", 1.0}}));
  EXPECT_EQ(again.get(base + "/qtable").json(), qtable);
  EXPECT_EQ(again.get(base + "/episodes?mode=train&offset=190&limit=20").json(), episodes_page);
  EXPECT_EQ(again.get(base + "/policy").json(), policy_go);
}

// Bad input: the right status and a JSON error, and nothing changes.
TEST(Daemon, BadInputIsRejectedAndChangesNothing) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--request-timeout", "1"});
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  const auto before_agent = d.get(base).json();
  const auto before_agents = d.get("/v1/agents").json();
  const json bad_network = {{"name", "broken"}, {"conditions", {"A"}},
                            {"modules", {{{"name", "M"}, {"pre", {"Enemi"}}, {"add", {"A"}}}}}, {"goals", json::array()}};
  struct Case {
    const char* what;
    std::string method, target, body, content_type;
    int status;
    const char* code;
  };
  const std::string json_type = "application/json";
  const Case cases[] = {
      {"malformed JSON", "PUT", base + "/priorities", "{\"stay_safe\": ", json_type, 400, "invalid_json"},
      {"wrong type", "PUT", base + "/priorities", R"({"stay_safe":"high"})", json_type, 400, "bad_request"},
      {"not an object", "PUT", base + "/priorities", "[1,2]", json_type, 400, "bad_request"},
      {"NaN", "PUT", base + "/priorities", R"({"stay_safe":NaN})", json_type, 400, "invalid_json"},
      {"a key twice", "POST", "/v1/agents", R"({"name":"x","name":"y","network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"}})", json_type, 400, "invalid_json"},
      {"infinite", "PUT", base + "/priorities", R"({"stay_safe":1e999})", json_type, 400, "invalid_json"},
      {"negative", "PUT", base + "/priorities", R"({"stay_safe":-1})", json_type, 400, "bad_request"},
      {"huge", "PUT", base + "/priorities", R"({"stay_safe":1e307,"reach_target":1e307})", json_type, 400, "bad_request"},
      {"invalid UTF-8 in a body", "PUT", base + "/priorities", "{\"stay_safe\xff\":1}", json_type, 400, "invalid_json"},
      {"invalid UTF-8 in a name", "POST", "/v1/agents", "{\"name\":\"r\xff\",\"network\":\"navigation\",\"learner\":\"san-rl\",\"world\":{\"kind\":\"sim\",\"map\":\"paper\"}}", json_type, 400, "invalid_json"},
      {"invalid UTF-8 in a path", "GET", "/v1/networks/%ff", "", "", 404, "not_found"},
      {"invalid UTF-8 in an agent path", "GET", "/v1/agents/%ff", "", "", 404, "not_found"},
      {"unknown goal", "PUT", base + "/priorities", R"({"speed":2})", json_type, 400, "bad_request"},
      {"unknown field", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"colour":"red"})", json_type, 400, "bad_request"},
      {"unknown learner", "POST", "/v1/agents", R"({"network":"navigation","learner":"sarsa","world":{"kind":"sim","map":"paper"}})", json_type, 400, "bad_request"},
      {"bad learner param", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"params":{"alpha":3}})", json_type, 400, "bad_request"},
      {"bad SAN param", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"params":{"theta_decay":1.5}})", json_type, 400, "bad_request"},
      {"negative seed", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":-1})", json_type, 400, "bad_request"},
      {"seed beyond 2^63", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"seed":18446744073709551615})", json_type, 400, "bad_request"},
      {"robot world without url", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot"}})", json_type, 400, "bad_request"},
      {"robot world http url", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"http://127.0.0.1:9090"}})", json_type, 400, "bad_request"},
      {"robot world zero rate", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"ws://127.0.0.1:9090","control_rate":0}})", json_type, 400, "bad_request"},
      {"robot world bad topic type", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"ws://127.0.0.1:9090","topics":{"odom":{"type":5}}}})", json_type, 400, "bad_request"},
      {"robot world unknown field", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"ws://127.0.0.1:9090","colour":"red"}})", json_type, 400, "bad_request"},
      {"robot world unknown map", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"ws://127.0.0.1:9090","map":"moon"}})", json_type, 404, "not_found"},
      {"robot world for an agent, bad url", "PUT", base + "/world", R"({"kind":"robot","url":"ws://"})", json_type, 400, "bad_request"},
      {"unknown network", "POST", "/v1/agents", R"({"network":"nope","learner":"san-rl","world":{"kind":"sim","map":"paper"}})", json_type, 404, "not_found"},
      {"unknown map", "POST", "/v1/agents", R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"moon"}})", json_type, 404, "not_found"},
      {"unknown agent", "GET", "/v1/agents/999", "", "", 404, "not_found"},
      {"unknown agent priorities", "PUT", "/v1/agents/999/priorities", R"({"stay_safe":1})", json_type, 404, "not_found"},
      {"unknown run", "GET", base + "/runs/999", "", "", 404, "not_found"},
      {"unknown network name", "GET", "/v1/networks/nope", "", "", 404, "not_found"},
      {"unknown path", "GET", "/v1/nothing", "", "", 404, "not_found"},
      {"wrong content type", "PUT", base + "/priorities", R"({"stay_safe":1.2})", "text/plain", 415, "unsupported_media_type"},
      {"no content type", "POST", base + "/runs", R"({"mode":"train","episodes":1})", "", 415, "unsupported_media_type"},
      {"invalid network", "POST", "/v1/networks", bad_network.dump(), json_type, 422, "invalid_document"},
      {"invalid map", "POST", "/v1/maps", R"({"name":"m","start":{"x":0,"y":0},"target":{"x":9,"y":0},"tick":-1})", json_type, 422, "invalid_document"},
      {"bad run mode", "POST", base + "/runs", R"({"mode":"play","episodes":1})", json_type, 400, "bad_request"},
      {"too many episodes", "POST", base + "/runs", R"({"mode":"train","episodes":100000000})", json_type, 400, "bad_request"},
      {"bad episodes paging", "GET", base + "/episodes?limit=0", "", "", 400, "bad_request"},
      {"method not allowed", "PATCH", base, "{}", json_type, 405, "method_not_allowed"},
  };
  for (const auto& c : cases) {
    std::map<std::string, std::string> headers;
    if (!c.content_type.empty()) headers["Content-Type"] = c.content_type;
    const auto r = d.request(c.method, c.target, c.body, headers);
    EXPECT_EQ(r.status, c.status) << c.what << ": " << r.body;
    ASSERT_NO_THROW(r.json()) << c.what;
    EXPECT_EQ(r.json()["error"]["code"], c.code) << c.what << ": " << r.body;
    EXPECT_FALSE(r.json()["error"]["message"].get<std::string>().empty()) << c.what;
  }
  // What is unknown or taken is named by the field that named it.
  const std::pair<json, std::string> unknown[] = {
      {json::parse(R"({"network":"nope","learner":"san-rl","world":{"kind":"sim","map":"paper"}})"), "network"},
      {json::parse(R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"papr"}})"), "world.map"},
      {json::parse(R"({"network":"office","learner":"san-rl","world":{"kind":"symbolic","domain":"kitchen"}})"),
       "world.domain"}};
  for (const auto& [body, path] : unknown) {
    const auto r = d.post("/v1/agents", body);
    EXPECT_EQ(r.status, 404) << r.body;
    EXPECT_EQ(r.json()["error"]["path"], path) << r.body;
  }
  const json navigation = d.get("/v1/networks/navigation").json();
  const auto taken = d.post("/v1/networks", navigation["network"]);
  EXPECT_EQ(taken.status, 409) << taken.body;
  EXPECT_EQ(taken.json()["error"]["path"], "name") << taken.body;
  // A SAN parameter's error names it once.
  const auto pi = d.post("/v1/agents", json::parse(R"({"network":"navigation","learner":"san-rl","world":{"kind":"sim","map":"paper"},"params":{"pi":0}})")).json();
  EXPECT_EQ(pi["error"]["path"], "params.pi") << pi.dump();
  // Robot settings errors name the field.
  const auto rate = d.post("/v1/agents", json::parse(R"({"network":"navigation","learner":"san-rl","world":{"kind":"robot","url":"ws://127.0.0.1:9090","topics":{"odom":{"topic":"odom topic"}}}})")).json();
  EXPECT_EQ(rate["error"]["path"], "world.topics.odom.topic") << rate.dump();
  // The 422s name the path in the document.
  const auto invalid = d.post("/v1/networks", bad_network).json();
  EXPECT_EQ(invalid["error"]["path"], "modules[0].pre[0]");
  EXPECT_NE(invalid["error"]["message"].get<std::string>().find(R"(unknown condition "Enemi")"), std::string::npos);

  // Over 1 MiB: 413.
  const std::string big = R"({"stay_safe":1.0,"pad":")" + std::string(1100000, 'x') + "\"}";
  EXPECT_EQ(d.request("PUT", base + "/priorities", big, {{"Content-Type", json_type}}).status, 413);
  // An over-long target and over-long headers: 431.
  EXPECT_EQ(d.get("/v1/agents/" + std::string(9000, '1')).status, 431);
  EXPECT_EQ(d.request("GET", "/v1/health", "", {{"X-Padding", std::string(9000, 'p')}}).status, 431);
  // A WebSocket upgrade for a missing agent is refused.
  EXPECT_THROW(StreamClient(d.port(), "/v1/agents/999/stream"), std::exception);
  // A broken handshake is refused with a JSON error like any other request.
  const std::map<std::string, std::string> upgrade = {
      {"Connection", "Upgrade"}, {"Upgrade", "websocket"}, {"Sec-WebSocket-Version", "13"}};
  const auto no_key = d.request("GET", base + "/stream", "", upgrade);
  EXPECT_EQ(no_key.status, 400);
  EXPECT_EQ(no_key.json()["error"]["code"], "bad_request") << no_key.body;
  auto old_version = upgrade;
  old_version["Sec-WebSocket-Version"] = "8";
  old_version["Sec-WebSocket-Key"] = "dGhlIHNhbXBsZSBub25jZQ==";
  const auto version = d.request("GET", base + "/stream", "", old_version);
  EXPECT_EQ(version.status, 426);
  EXPECT_EQ(version.json()["error"]["code"], "upgrade_required") << version.body;
  EXPECT_EQ(version.headers.at("Sec-WebSocket-Version"), "13");
  EXPECT_EQ(d.request("POST", base + "/stream", "{}", {{"Content-Type", json_type}}).status, 405);

  EXPECT_EQ(d.get(base).json(), before_agent) << "nothing changed";
  EXPECT_EQ(d.get("/v1/agents").json(), before_agents);
  EXPECT_TRUE(d.running()) << "and the daemon is still up";
  EXPECT_EQ(d.get("/v1/health").status, 200);
}

// A request that trickles in too slowly is cut off; the daemon keeps serving others.
TEST(Daemon, SlowRequestIsClosedAfterTheTimeout) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--request-timeout", "1"});
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::socket socket(ioc);
  socket.connect({boost::asio::ip::make_address("127.0.0.1"), d.port()});
  boost::asio::write(socket, boost::asio::buffer(std::string("GET /v1/health HTTP/1.1\r\nHost: x\r\n")));
  const auto start = std::chrono::steady_clock::now();
  char buf[64];
  boost::system::error_code ec;
  socket.read_some(boost::asio::buffer(buf), ec);  // blocks until the server closes
  EXPECT_TRUE(ec == boost::asio::error::eof || ec == boost::asio::error::connection_reset) << ec.message();
  EXPECT_LT(std::chrono::steady_clock::now() - start, 8s);
  EXPECT_EQ(d.get("/v1/health").status, 200);
}

TEST(Daemon, TokenGuardsEveryChange) {
  TempDir dir;
  const auto token_file = dir.write("token", "s3cret-token\n");
  Daemon d(dir.path() + "/sanrl.db", {"--token-file", token_file});
  const std::string body = k_agent.dump();
  const std::map<std::string, std::string> json_type = {{"Content-Type", "application/json"}};
  auto with = [&](std::string auth) {
    auto h = json_type;
    h["Authorization"] = std::move(auth);
    return h;
  };
  EXPECT_EQ(d.request("POST", "/v1/agents", body, json_type).status, 401);
  EXPECT_EQ(d.request("POST", "/v1/agents", body, with("Bearer wrong-token!")).status, 401);
  EXPECT_EQ(d.request("POST", "/v1/agents", body, with("Bearer s3cret-token-and-more")).status, 401);
  EXPECT_EQ(d.request("POST", "/v1/agents", body, with("s3cret-token")).status, 401);
  EXPECT_EQ(d.get("/v1/agents").json()["items"].size(), 0U) << "nothing was created";
  const auto ok = d.request("POST", "/v1/agents", body, with("Bearer s3cret-token"));
  ASSERT_EQ(ok.status, 201) << ok.body;
  const auto id = std::to_string(ok.json()["id"].get<int>());
  EXPECT_EQ(d.get("/v1/agents/" + id).status, 200) << "reading needs no token";
  EXPECT_EQ(d.request("PUT", "/v1/agents/" + id + "/priorities", R"({"stay_safe":1.5})", with("bearer s3cret-token"))
                .status,
            200)
      << "the scheme is case-insensitive";
  EXPECT_EQ(d.request("PUT", "/v1/agents/" + id + "/priorities", R"({"stay_safe":1})", with("BEARER s3cret-token"))
                .status,
            200);
  EXPECT_EQ(d.request("DELETE", "/v1/agents/" + id, "", {}).status, 401);
  EXPECT_EQ(d.request("PUT", "/v1/agents/" + id + "/priorities", R"({"stay_safe":2})", json_type).status, 401);
  EXPECT_EQ(d.get("/v1/agents/" + id + "/priorities").json()["stay_safe"], 1.0);
  EXPECT_EQ(d.request("DELETE", "/v1/agents/" + id, "", {{"Authorization", "Bearer s3cret-token"}}).status, 204);
  EXPECT_EQ(d.get("/v1/agents/" + id).status, 404);
  // A deleted agent's id stays unused: a tab or a script still holding it gets a 404, not
  // another agent (a rowid table would hand the last id out again).
  const auto next = d.request("POST", "/v1/agents", body, with("Bearer s3cret-token"));
  ASSERT_EQ(next.status, 201) << next.body;
  EXPECT_GT(next.json()["id"].get<int>(), std::stoi(id));
  EXPECT_EQ(d.get("/v1/agents/" + id).status, 404);
}

// SIGKILL in the middle of training: after a restart the stored Q-table is exactly the one
// a fresh agent of the same seed has after the stored number of episodes.
TEST(Daemon, KillMidRunLosesNothingCommitted) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  std::int64_t id = 0, run = 0;
  {
    Daemon d(db);
    id = create_agent(d);
    const auto base = "/v1/agents/" + std::to_string(id);
    run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 100000}}).json()["id"].get<std::int64_t>();
    ASSERT_TRUE(eventually([&] { return d.get(base + "/episodes?limit=1").json()["total"].get<int>() >= 300; }));
    d.signal(SIGKILL);
    EXPECT_EQ(d.wait(5s), 128 + SIGKILL);
  }
  {  // The file is sound before anything else touches it.
    sqlite3* raw = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
    sqlite3_stmt* stmt = nullptr;
    sqlite3_prepare_v2(raw, "PRAGMA integrity_check", -1, &stmt, nullptr);
    ASSERT_EQ(sqlite3_step(stmt), SQLITE_ROW);
    EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(stmt, 0)), "ok");
    sqlite3_finalize(stmt);
    sqlite3_close(raw);
  }
  Daemon d(db);
  const auto base = "/v1/agents/" + std::to_string(id);
  EXPECT_EQ(d.get(base + "/runs/" + std::to_string(run)).json()["status"], "interrupted");
  const auto stored = d.get(base + "/episodes?limit=1").json()["total"].get<std::int64_t>();
  EXPECT_EQ(d.get(base).json()["episodes"], stored);

  // A fresh run of the same seed, in this process, for the stored number of episodes.
  using namespace sanrl;
  auto net = std::make_shared<const agent::SpreadingNetwork>(
      agent::parse_network(sim::builtin_network_json("navigation")).value());
  sim::NavigationWorld world(*sim::builtin_map("paper"));
  const auto binding = agent::WorldBinding::bind(net->network(), world).value();
  agent::Agent fresh(agent::make_learner(agent::LearnerKind::san_rl, net, {}, 2002), 2002);
  for (std::int64_t e = 0; e < stored; ++e) fresh.run_episode(world, binding, agent::EpisodeMode::train);
  std::map<std::pair<std::string, std::string>, double> expected, actual;
  for (const auto& [state, row] : fresh.learner().q_table().rows())
    for (std::size_t x = 0; x < row.size(); ++x)
      if (row[x] != 0) expected[{json(net->network().true_conditions(state)).dump(), net->network().modules[x].name}] = row[x];
  const auto qtable = d.get(base + "/qtable").json();
  for (const auto& entry : qtable["entries"])
    if (entry["value"].get<double>() != 0)
      actual[{entry["state"].dump(), entry["module"].get<std::string>()}] = entry["value"].get<double>();
  EXPECT_EQ(actual, expected) << qtable;
  EXPECT_FALSE(actual.empty());

  // And the agent goes on learning from where it was.
  const auto again = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 5}});
  ASSERT_EQ(again.status, 202) << again.body;
  EXPECT_EQ(wait_run(d, id, again.json()["id"].get<std::int64_t>())["status"], "completed");
  EXPECT_EQ(d.get(base).json()["episodes"], stored + 5);
}

// SIGTERM during a real-time run: stop accepting, stop the run at an episode boundary,
// flush, exit 0 within 5 s.
TEST(Daemon, GracefulShutdownWithinFiveSeconds) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  std::int64_t id = 0, run = 0;
  {
    Daemon d(db);
    id = create_agent(d);
    const auto base = "/v1/agents/" + std::to_string(id);
    std::optional<StreamClient> stream(std::in_place, d.port(), base + "/stream?types=tick");
    run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 50}, {"pace", "realtime"}}).json()["id"].get<std::int64_t>();
    ASSERT_TRUE(eventually([&] { return d.get(base + "/runs/" + std::to_string(run)).json()["status"] == "running"; }));
    // Inside an episode: the robot has moved. (The watcher leaves before the signal, so that
    // the time measured is the run's stopping, not a stream's closing.)
    ASSERT_TRUE(stream->until([](const json& f) { return f["type"] == "tick" && f["time"].get<double>() > 0.2; }, 30s));
    stream.reset();
    const auto start = std::chrono::steady_clock::now();
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait(5s), 0) << d.log();
    EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
    EXPECT_NE(d.log().find("shutting down"), std::string::npos);
  }
  Daemon d(db);
  const auto r = d.get("/v1/agents/" + std::to_string(id) + "/runs/" + std::to_string(run)).json();
  EXPECT_EQ(r["status"], "interrupted") << r;
  EXPECT_EQ(d.get("/v1/agents/" + std::to_string(id)).json()["episodes"], r["completed"]);
}

TEST(Daemon, PriorityChangeReachesARunningAgentAndItsStream) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient stream(d.port(), base + "/stream?tick_hz=10");
  const auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 3}, {"pace", "realtime"}});
  ASSERT_EQ(run.status, 202);
  // Ticks arrive while it runs.
  int ticks = 0;
  EXPECT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] != "tick") return false;
        EXPECT_TRUE(f["pose"].contains("x"));
        EXPECT_TRUE(f["conditions"].contains("Enemy"));
        return ++ticks == 3;
      },
      60s));
  ASSERT_EQ(d.put(base + "/priorities", {{"reach_target", 1.3}}).status, 200);
  json priorities;
  ASSERT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "priorities") priorities = f;
        return !priorities.is_null();
      },
      60s));
  EXPECT_EQ(priorities["priorities"]["reach_target"], 1.3);
  EXPECT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run.json()["id"].get<int>())).status, 202);
  const auto cancelled = wait_run(d, id, run.json()["id"].get<std::int64_t>());
  EXPECT_EQ(cancelled["status"], "cancelled");
  // The stream's last run frame is the stored run, with the time it finished.
  json last_run;
  ASSERT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "run") last_run = f["run"];
        return f["type"] == "run" && f["run"]["status"] == "cancelled";
      },
      60s))
      << "no run frame for the cancel";
  EXPECT_NE(last_run["finished_at"], "");
  EXPECT_EQ(last_run, cancelled);
  // The episode that ran under the new priorities says so.
  const auto episodes = d.get(base + "/episodes").json();
  for (const auto& e : episodes["items"]) EXPECT_TRUE(e["priorities"].contains("reach_target"));
}

// Every run of an agent is listed, newest first, whatever became of it.
TEST(Daemon, RunsAreListedNewestFirst) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  EXPECT_EQ(d.get(base + "/runs").json()["total"], 0);
  const auto train = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 3}}).json()["id"].get<std::int64_t>();
  ASSERT_EQ(wait_run(d, id, train)["status"], "completed");
  const auto test = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 2}}).json()["id"].get<std::int64_t>();
  ASSERT_EQ(wait_run(d, id, test)["status"], "completed");
  const auto runs = d.get(base + "/runs").json();
  EXPECT_EQ(runs["total"], 2);
  ASSERT_EQ(runs["items"].size(), 2U);
  EXPECT_EQ(runs["items"][0]["id"], test);
  EXPECT_EQ(runs["items"][0]["mode"], "test");
  EXPECT_EQ(runs["items"][1]["id"], train);
  EXPECT_EQ(runs["items"][1]["completed"], 3);
  EXPECT_EQ(runs["items"][1], d.get(base + "/runs/" + std::to_string(train)).json());
  const auto second = d.get(base + "/runs?offset=1&limit=1").json();
  ASSERT_EQ(second["items"].size(), 1U);
  EXPECT_EQ(second["items"][0]["id"], train);
  const auto bad = d.get(base + "/runs?limit=0");
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(bad.json()["error"]["path"], "limit");
  EXPECT_EQ(d.get("/v1/agents/999/runs").status, 404);
  const auto put = d.put(base + "/runs", json::object());
  EXPECT_EQ(put.status, 405);
  EXPECT_EQ(put.headers.at("Allow"), "GET, POST");
}

// A client's tick rate keeps the latest tick: the last state of an episode reaches it even
// when it came inside the period after the one before.
TEST(Daemon, TickRateKeepsTheLatestTick) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient stream(d.port(), base + "/stream?tick_hz=1");
  const auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}, {"pace", "realtime"}});
  ASSERT_EQ(run.status, 202);
  const auto [ticks, last_tick, duration, short_of] = read_to_episode_end(stream, 0);
  ASSERT_GT(duration, 2.0) << short_of;
  EXPECT_LE(ticks, static_cast<int>(duration) + 2) << "at most one tick a second";
  EXPECT_NEAR(last_tick, duration, 1e-9) << "the episode's last tick was never sent\n" << short_of;
  EXPECT_EQ(wait_run(d, id, run.json()["id"].get<std::int64_t>())["status"], "completed");
}

// At pace max the host builds a tick frame at most 60 times a second, yet the run's very
// last tick is always sent: a watcher sees where the robot stopped.
TEST(Daemon, RunAtPaceMaxEndsWithItsLastTick) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient stream(d.port(), base + "/stream");
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 40}, {"pace", "max"}});
  ASSERT_EQ(run.status, 202);
  const auto end = read_to_episode_end(stream, 39);
  ASSERT_GE(end.duration, 0) << "the last episode was never seen\n" << end.short_of;
  EXPECT_NEAR(end.last_tick, end.duration, 1e-9) << "the run's last tick was never sent\n" << end.short_of;
  EXPECT_EQ(wait_run(d, id, run.json()["id"].get<std::int64_t>())["status"], "completed");
}

// A valid network of many modules over ten conditions (1,024 states), each needing two of them
// and adding or taking away others: its policy takes a decision of many cycles in every state,
// tens of seconds in all.
json large_network(int modules) {
  std::uint64_t x = 88172645463325252ULL;  // xorshift64, so the network is the same everywhere
  const auto next = [&](std::uint64_t n) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    return x % n;
  };
  const auto literal = [](bool negated, std::uint64_t c) {
    std::string text = negated ? "!" : "";
    return text.append("C").append(std::to_string(c));
  };
  json conditions = json::array(), goals = json::array(), list = json::array();
  for (std::uint64_t c = 0; c < 10; ++c) {
    conditions.push_back(literal(false, c));
    goals.push_back({{"name", std::string("g").append(std::to_string(c))}, {"literal", literal(false, c)}});
  }
  for (int m = 0; m < modules; ++m) {
    const auto a = next(10), b = (a + 1 + next(9)) % 10;
    auto c = next(10);
    while (c == a) c = next(10);
    const bool neg_a = next(2) != 0, neg_b = next(2) != 0;
    list.push_back({{"name", std::string("M").append(std::to_string(m))},
                    {"pre", {literal(neg_a, a), literal(neg_b, b)}},
                    {"add", {literal(false, c), literal(!neg_a, a)}}});  // achieves one, undoes the other
  }
  return {{"name", "large"}, {"conditions", conditions}, {"modules", list}, {"goals", goals}};
}

// GET /policy's work grows with the network, not the request: it is worked out off the network
// threads, so that health probes and every other request are answered meanwhile (before, two
// such requests held both network threads and /v1/health timed out), and a shutdown asks it to
// stop between two states instead of waiting for it.
TEST(Daemon, ALargeNetworksPolicyHoldsUpNoOtherRequestAndNoShutdown) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--threads", "2", "--max-policies", "5"});
  const auto made = d.post("/v1/networks", large_network(2000));
  ASSERT_EQ(made.status, 201) << made.body;
  const auto id = create_agent(d, {{"name", "large"}, {"network", "large"}, {"learner", "san-rl"},
                                   {"world", {{"kind", "symbolic"}, {"name", "large"}, {"horizon", 60}}}});
  const auto policy = "/v1/agents/" + std::to_string(id) + "/policy";
  // 6 at once: 5 are taken (two worked out, the rest waiting), the 6th is answered busy.
  std::vector<std::future<sanrl::test::HttpResult>> asked;
  for (int i = 0; i < 6; ++i) asked.push_back(std::async(std::launch::async, [&] { return d.get(policy); }));
  std::optional<sanrl::test::HttpResult> busy;
  ASSERT_TRUE(eventually([&] {
    for (auto& f : asked)
      if (f.valid() && f.wait_for(0s) == std::future_status::ready) busy = f.get();
    return busy.has_value();
  }, 60s)) << "no answer came back";
  EXPECT_EQ(busy->status, 503) << busy->body.substr(0, 200);
  EXPECT_NE(busy->body.find("busy"), std::string::npos) << busy->body.substr(0, 200);
  EXPECT_EQ(busy->headers["Retry-After"], "1");
  // Meanwhile the network threads answer everything else.
  for (const auto* target : {"/v1/health/live", "/v1/health", "/v1/agents"}) {
    EXPECT_EQ(d.get(target).status, 200) << target;
  }
  int waiting = 0;
  for (auto& f : asked) waiting += f.valid() && f.wait_for(0s) == std::future_status::timeout;
  EXPECT_EQ(waiting, 5) << "a policy was done before the other requests";
  d.signal(SIGTERM);
  for (auto& f : asked) {
    if (!f.valid()) continue;
    const auto r = f.get();
    EXPECT_EQ(r.status, 503) << r.body.substr(0, 200);
    EXPECT_NE(r.body.find("shutting down"), std::string::npos) << r.body.substr(0, 200);
  }
  EXPECT_EQ(d.wait(30s), 0) << d.log();
}

TEST(Daemon, CommandLine) {
  const auto help = sanrl::test::run_process({SANRLD, "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--listen"), std::string::npos);
  EXPECT_EQ(sanrl::test::run_process({SANRLD, "--version"}).out.rfind("sanrld ", 0), 0U);
  const auto bad = sanrl::test::run_process({SANRLD, "--listen", "127.0.0.1:99999"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--listen: invalid port"), std::string::npos) << bad.err;
  const auto level = sanrl::test::run_process({SANRLD, "--log-level", "loud"});
  EXPECT_EQ(level.exit_code, 2);
  EXPECT_NE(level.err.find("--log-level"), std::string::npos);
  const auto sync = sanrl::test::run_process({SANRLD, "--synchronous", "sometimes"});
  EXPECT_EQ(sync.exit_code, 2);
  EXPECT_NE(sync.err.find("--synchronous: expected normal or full"), std::string::npos) << sync.err;
  // An empty --db (an unset variable) and a bare word (`sanrld my.db`) would start on a database
  // nobody meant; a port in use and a database that cannot be opened name their flag.
  const auto empty_db = sanrl::test::run_process({SANRLD, "--listen", "127.0.0.1:0", "--db", ""});
  EXPECT_EQ(empty_db.exit_code, 2);
  EXPECT_NE(empty_db.err.find("--db: empty path"), std::string::npos) << empty_db.err;
  const auto word = sanrl::test::run_process({SANRLD, "--listen", "127.0.0.1:0", "--db", ":memory:", "my.db"});
  EXPECT_EQ(word.exit_code, 2);
  EXPECT_NE(word.err.find("unexpected argument \"my.db\""), std::string::npos) << word.err;
  {
    TempDir dir;
    const auto directory = sanrl::test::run_process({SANRLD, "--listen", "127.0.0.1:0", "--db", dir.path()});
    EXPECT_EQ(directory.exit_code, 2);
    EXPECT_NE(directory.err.find("--db: cannot open database"), std::string::npos) << directory.err;
    Daemon holder(dir.path() + "/sanrl.db");
    const auto in_use = sanrl::test::run_process(
        {SANRLD, "--listen", "127.0.0.1:" + std::to_string(holder.port()), "--db", dir.path() + "/other.db"});
    EXPECT_EQ(in_use.exit_code, 2);
    EXPECT_NE(in_use.err.find("--listen: cannot listen on 127.0.0.1:" + std::to_string(holder.port()) + ": "),
              std::string::npos)
        << in_use.err;
  }
  for (const char* n : {"0", "257", "-1", "-4294967295"}) {  // the last wraps to 1 if read unsigned
    const auto threads = sanrl::test::run_process({SANRLD, "--listen", "127.0.0.1:0", "--db", ":memory:", "--threads", n});
    EXPECT_EQ(threads.exit_code, 2) << n;
    EXPECT_NE(threads.err.find("--threads: must be between 1 and 256"), std::string::npos) << n << ": " << threads.err;
  }
}

// With --synchronous full a change is kept as with the default, and many agents are listed a
// page at a time, each page as GET shows its agents, across a restart.
TEST(Daemon, FullSynchronousKeepsChangesAndAgentsArePaged) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  std::vector<std::int64_t> ids;
  {
    Daemon d(db, {"--synchronous", "full"});
    for (int i = 0; i < 5; ++i) ids.push_back(create_agent(d));
    ASSERT_EQ(d.put("/v1/agents/" + std::to_string(ids[3]) + "/priorities", {{"stay_safe", 3}}).status, 200);
  }
  Daemon d(db);
  const auto page = d.get("/v1/agents?offset=2&limit=2").json();
  EXPECT_EQ(page["total"], 5);
  ASSERT_EQ(page["items"].size(), 2U);
  EXPECT_EQ(page["items"][0]["id"], ids[2]);
  EXPECT_EQ(page["items"][1], d.get("/v1/agents/" + std::to_string(ids[3])).json());
  EXPECT_EQ(page["items"][1]["priorities"]["stay_safe"], 3);
  const auto bad = d.get("/v1/agents?offset=x");
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(bad.json()["error"]["path"], "offset");
}

// A run still waiting for a worker is cancelled at once: the agent is free again at once,
// not when a worker gets to the run.
TEST(Daemon, AQueuedRunIsCancelledAtOnce) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--threads", "1"});
  const auto busy = create_agent(d), waiting = create_agent(d);
  const auto busy_base = "/v1/agents/" + std::to_string(busy), base = "/v1/agents/" + std::to_string(waiting);
  const auto long_run = d.post(busy_base + "/runs", {{"mode", "test"}, {"episodes", 50}, {"pace", "realtime"}});
  ASSERT_EQ(long_run.status, 202);
  const auto queued = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 5}});
  ASSERT_EQ(queued.status, 202);
  EXPECT_EQ(queued.json()["status"], "queued") << "the only worker is busy";
  const auto run_path = base + "/runs/" + std::to_string(queued.json()["id"].get<std::int64_t>());
  const auto cancelled = d.request("DELETE", run_path);
  EXPECT_EQ(cancelled.status, 202);
  EXPECT_EQ(cancelled.json()["status"], "cancelled") << cancelled.body;
  EXPECT_EQ(d.get(run_path).json()["status"], "cancelled");
  EXPECT_TRUE(d.get(base).json()["run"].is_null()) << "the agent has no active run";
  EXPECT_TRUE(eventually([&] { return d.get(busy_base).json()["run"]["status"] == "running"; }))
      << "the other agent's run goes on";
  // The agent can be used again at once: a new run is accepted (and queued), then it is deleted.
  const auto again = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 1}});
  ASSERT_EQ(again.status, 202) << again.body;
  EXPECT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(again.json()["id"].get<std::int64_t>())).status, 202);
  EXPECT_EQ(d.request("DELETE", base).status, 204);
  EXPECT_EQ(d.request("DELETE", busy_base + "/runs/" + std::to_string(long_run.json()["id"].get<std::int64_t>())).status,
            202);
  EXPECT_EQ(wait_run(d, busy, long_run.json()["id"].get<std::int64_t>())["status"], "cancelled");
  EXPECT_EQ(d.get(busy_base).json()["episodes"], 0) << "the cancelled episode was never stored";
}

// One daemon per database: a second one on the same file is refused before it touches
// anything (it would mark the first one's runs interrupted), and the first goes on.
TEST(Daemon, ASecondDaemonOnTheSameDatabaseIsRefused) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  Daemon d(db);
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 5}});
  ASSERT_EQ(run.status, 202);
  const auto second = sanrl::test::run_process({SANRLD, "--db", db, "--listen", "127.0.0.1:0"});
  EXPECT_EQ(second.exit_code, 2);
  EXPECT_NE(second.err.find("--db: " + db + " is in use by another sanrld"), std::string::npos) << second.err;
  EXPECT_EQ(wait_run(d, id, run.json()["id"].get<std::int64_t>())["status"], "completed");
  EXPECT_EQ(d.get(base).json()["episodes"], 5);
  // Once it logs "stopped", the database is free: the next daemon may start on that line.
  d.signal(SIGTERM);
  ASSERT_TRUE(eventually([&] { return d.log().find("stopped") != std::string::npos; }, 10s)) << d.log();
  Daemon next(db);
  EXPECT_EQ(next.get(base).json()["episodes"], 5);
}

TEST(Daemon, ConfigFileSetsTheSameKeys) {
  TempDir dir;
  const auto token = dir.write("token", "abc");
  const auto config = dir.write("sanrld.conf", "token-file = " + token + "\nlog-level = warn\n");
  Daemon d(dir.path() + "/sanrl.db", {"--config", config});
  EXPECT_EQ(d.post("/v1/agents", k_agent).status, 401) << "the token from the config file is in force";
}

// The dashboard is served at / from the bundle built into sanrld, revalidated by ETag, and
// readable without the token; --web-dir serves a directory's files instead, read per request.
TEST(Daemon, ServesTheDashboard) {
  TempDir dir;
  const auto token = dir.write("token", "abc");
  Daemon d(dir.path() + "/sanrl.db", {"--token-file", token});
  const auto page = d.get("/");
  ASSERT_EQ(page.status, 200) << page.body;
  EXPECT_EQ(page.headers.at("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(page.body.find("<html"), std::string::npos) << page.body.substr(0, 200);
  EXPECT_EQ(d.get("/index.html").body, page.body);
  EXPECT_NE(page.headers.at("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  const auto etag = page.headers.at("ETag");
  const auto again = d.request("GET", "/", "", {{"If-None-Match", etag}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  EXPECT_EQ(d.request("GET", "/", "", {{"If-None-Match", "\"other\""}}).status, 200);
  const auto head = d.request("HEAD", "/");
  EXPECT_EQ(head.status, 200);
  EXPECT_EQ(head.headers.at("Content-Length"), std::to_string(page.body.size()));
  const auto post = d.request("POST", "/", "{}", {{"Content-Type", "application/json"}});
  EXPECT_EQ(post.status, 405);
  EXPECT_EQ(post.json()["error"]["code"], "method_not_allowed");
  EXPECT_EQ(post.headers.at("Allow"), "GET, HEAD");
  EXPECT_EQ(d.get("/app.jsx").status, 404);
  EXPECT_EQ(d.get("/app.jsx").json()["error"]["code"], "not_found");
  EXPECT_EQ(d.get("/../sanrl.db").status, 404);

  const auto web = dir.path() + "/web";
  std::filesystem::create_directories(web);
  dir.write("web/index.html", "<!doctype html><html>one</html>");
  dir.write("web/app.js", "console.log(1);");
  Daemon dev(dir.path() + "/dev.db", {"--web-dir", web});
  EXPECT_EQ(dev.get("/").body, "<!doctype html><html>one</html>");
  EXPECT_EQ(dev.get("/app.js").headers.at("Content-Type"), "text/javascript; charset=utf-8");
  EXPECT_EQ(dev.get("/app.css").status, 404) << "a file the directory lacks";
  dir.write("web/index.html", "<!doctype html><html>two</html>");
  EXPECT_EQ(dev.get("/").body, "<!doctype html><html>two</html>") << "read on every request";

  const auto missing = sanrl::test::run_process({SANRLD, "--web-dir", dir.path() + "/nowhere"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("--web-dir"), std::string::npos) << missing.err;
}

// ---- A san-rl-vector agent: its Q-table endpoint shows the per-goal values Q_g(s, x) and
// their combination under the current priorities, and both come back after a restart. ----

json vector_agent() {
  auto body = k_agent;
  body["learner"] = "san-rl-vector";
  return body;
}

void train(const Daemon& d, std::int64_t agent, int episodes) {
  const auto run = d.post("/v1/agents/" + std::to_string(agent) + "/runs", {{"mode", "train"}, {"episodes", episodes}});
  ASSERT_EQ(run.status, 202) << run.body;
  EXPECT_EQ(wait_run(d, agent, run.json()["id"].get<std::int64_t>())["status"], "completed");
}

TEST(VectorAgent, ShowsPerGoalValuesCombinedUnderThePriorities) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  json qtable, qtable_target;
  std::int64_t id = 0;
  const auto base = [&] { return "/v1/agents/" + std::to_string(id); };
  {
    Daemon d(db);
    id = create_agent(d, vector_agent());
    EXPECT_EQ(d.get(base()).json()["learner"], "san-rl-vector");
    train(d, id, 30);

    qtable = d.get(base() + "/qtable").json();
    EXPECT_EQ(qtable["learner"], "san-rl-vector");
    EXPECT_EQ(qtable["goals"], json({"reach_target", "stay_safe"}));
    EXPECT_EQ(qtable["priorities"], json({{"reach_target", 1.0}, {"stay_safe", 1.0}}));
    ASSERT_FALSE(qtable["entries"].empty());
    bool differ = false;
    for (const auto& e : qtable["entries"]) {
      ASSERT_TRUE(e.contains("values")) << e;
      const double t = e["values"]["reach_target"].get<double>(), h = e["values"]["stay_safe"].get<double>();
      EXPECT_NEAR(e["value"].get<double>(), 0.5 * t + 0.5 * h, 1e-12) << "equal priorities weigh them 0.5 : 0.5";
      differ = differ || t != h;
    }
    EXPECT_TRUE(differ) << "each goal learns from its own reward component";

    // A priority change re-weighs the same learned values; nothing is relearned.
    ASSERT_EQ(d.put(base() + "/priorities", {{"reach_target", 3.0}}).status, 200);
    qtable_target = d.get(base() + "/qtable").json();
    ASSERT_EQ(qtable_target["entries"].size(), qtable["entries"].size());
    for (std::size_t i = 0; i < qtable["entries"].size(); ++i) {
      const auto& e = qtable_target["entries"][i];
      EXPECT_EQ(e["values"], qtable["entries"][i]["values"]);
      const double t = e["values"]["reach_target"].get<double>(), h = e["values"]["stay_safe"].get<double>();
      EXPECT_NEAR(e["value"].get<double>(), 0.75 * t + 0.25 * h, 1e-12);
    }
    EXPECT_EQ(d.get(base() + "/policy").status, 200);
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait(5s), 0) << d.log();
  }
  Daemon again(db);
  EXPECT_EQ(again.get(base() + "/qtable").json(), qtable_target) << "per-goal values are stored";
  train(again, id, 3);  // and it goes on learning from them
  EXPECT_EQ(again.get(base()).json()["episodes"], 33);
}

// ---- A san-rl-consistent agent: created with its name alone it gets the sound settings;
// its counts and moments are stored with its values, so after a restart it chooses and goes
// on learning exactly as the daemon that trained it would have. ----
TEST(ConsistentAgent, DefaultsValidationAndItsLearningSurviveARestart) {
  TempDir dir;
  const auto db = dir.path() + "/sanrl.db";
  auto body = k_agent;
  body["learner"] = "san-rl-consistent";
  json qtable, policy;
  std::int64_t id = 0, twin = 0;
  const auto base = [](std::int64_t a) { return "/v1/agents/" + std::to_string(a); };
  {
    Daemon d(db);
    for (const auto& [params, path] : std::vector<std::pair<json, std::string>>{
             {{{"hold_choice", 1}}, "params.hold_choice"},
             {{{"confidence", 11}}, "params.confidence"},
             {{{"trust", -1}}, "params.trust"},
             {{{"alpha_min", "0.1"}}, "params.alpha_min"},
             {{{"hold", true}}, "params.hold"}}) {
      auto bad = body;
      bad["params"] = params;
      const auto r = d.post("/v1/agents", bad);
      EXPECT_EQ(r.status, 400) << params;
      EXPECT_EQ(r.json()["error"]["path"], path) << r.body;
    }
    auto q = body;
    q["learner"] = "q-learning";
    q["params"] = {{"hold_choice", true}};
    const auto other = d.post("/v1/agents", q);
    EXPECT_EQ(other.status, 400);
    EXPECT_EQ(other.json()["error"]["path"], "params.hold_choice") << "a parameter of another learner";
    EXPECT_TRUE(d.get("/v1/agents").json()["items"].empty()) << "a refused agent is not stored";

    id = create_agent(d, body);
    const auto agent = d.get(base(id)).json();
    EXPECT_EQ(agent["learner"], "san-rl-consistent");
    const auto& p = agent["params"];
    EXPECT_EQ(p["gamma"], 1.0);
    EXPECT_EQ(p["epsilon"], 0.2);
    EXPECT_EQ(p["confidence"], 2.0);
    for (const char* flag : {"first_visit", "centre", "fallback", "reward_to_go", "hold_choice", "balanced_exploration"})
      EXPECT_EQ(p[flag], true) << flag;
    auto paper = k_agent;
    const auto paper_params = d.get(base(create_agent(d, paper))).json()["params"];
    EXPECT_EQ(paper_params["hold_choice"], false) << "san-rl keeps the paper's";
    EXPECT_EQ(paper_params["gamma"], 0.9);
    EXPECT_FALSE(paper_params.contains("confidence")) << "only the parameters that apply";
    twin = create_agent(d, body);  // the same seed and settings, never restarted

    StreamClient stream(d.port(), base(id) + "/stream?types=decision&decision_hz=all");
    train(d, id, 40);
    EXPECT_TRUE(stream.until(
        [](const json& f) {
          return f["type"] == "decision" && f["activation"].contains("Hide") && f["activation"].contains("GoToTarget");
        },
        10s))
        << "its decisions are streamed with the network's activations";
    qtable = d.get(base(id) + "/qtable").json();
    EXPECT_EQ(qtable["learner"], "san-rl-consistent");
    ASSERT_FALSE(qtable["entries"].empty());
    double visits = 0;
    for (const auto& e : qtable["entries"]) visits += e["visits"].get<double>();
    EXPECT_GE(visits, 40.0) << "one update per distinct pair per episode, at least one pair each";
    policy = d.get(base(id) + "/policy").json();
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait(5s), 0) << d.log();
  }
  Daemon again(db);
  EXPECT_EQ(again.get(base(id) + "/qtable").json(), qtable);
  EXPECT_EQ(again.get(base(id) + "/policy").json(), policy);
  // Restarted after 40 episodes, then 20 more: the same table as 60 in one daemon.
  train(again, id, 20);
  train(again, twin, 60);
  auto entries = [&](std::int64_t a) { return again.get(base(a) + "/qtable").json()["entries"]; };
  EXPECT_EQ(entries(id), entries(twin)) << "counts and moments were restored with the values";
}

// A network without goals gives per-goal values a single table: every learner trains on it
// (the daemon once crashed storing a san-rl-vector agent's first episode there).
TEST(VectorAgent, ANetworkWithoutGoalsTrainsWithEveryLearner) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const json net = {{"name", "nogoals"},
                    {"conditions", {"A"}},
                    {"modules", {{{"name", "M1"}, {"pre", json::array()}, {"add", {"A"}}}}},
                    {"goals", json::array()}};
  ASSERT_EQ(d.post("/v1/networks", net).status, 201);
  for (const char* learner : {"san-rl-vector", "san-rl", "q-learning"}) {
    SCOPED_TRACE(learner);
    const auto created = d.post("/v1/agents", {{"network", "nogoals"},
                                               {"learner", learner},
                                               {"world", {{"kind", "symbolic"}, {"name", "w1"}, {"horizon", 20}}}});
    ASSERT_EQ(created.status, 201) << created.body;
    const auto id = created.json()["id"].get<std::int64_t>();
    const auto run = d.post("/v1/agents/" + std::to_string(id) + "/runs", {{"mode", "train"}, {"episodes", 3}});
    ASSERT_EQ(run.status, 202) << run.body;
    EXPECT_EQ(wait_run(d, id, run.json()["id"].get<std::int64_t>())["status"], "completed");
    EXPECT_EQ(d.get("/v1/agents/" + std::to_string(id) + "/qtable").status, 200);
  }
  EXPECT_EQ(d.get("/v1/health").status, 200) << "the daemon is still up";
}

TEST(VectorAgent, AnUnknownLearnerNamesTheChoices) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  auto body = vector_agent();
  body["learner"] = "san-rl-matrix";
  const auto r = d.post("/v1/agents", body);
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["error"]["message"].get<std::string>().find("san-rl-vector") != std::string::npos, true) << r.body;
  EXPECT_EQ(d.get("/v1/agents").json()["items"].size(), 0U);
}

}  // namespace

namespace {

// An agent in a symbolic world: the built-in office, trained and watched; a user's own
// document inline; bad documents refused with the field named and nothing stored.
TEST(Daemon, SymbolicWorldAgentsTrainAndBadDocumentsNameTheField) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  EXPECT_EQ(d.get("/v1/networks/office").status, 200) << "the office network is built in";
  json body = {{"network", "office"}, {"learner", "san-rl"}, {"world", {{"kind", "symbolic"}, {"domain", "office"}}},
               {"seed", 7}};
  const auto id = create_agent(d, body);
  const auto base = "/v1/agents/" + std::to_string(id);
  EXPECT_EQ(d.get(base).json()["world"], body["world"]);
  StreamClient stream(d.port(), base + "/stream?tick_hz=60");
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 20}});
  ASSERT_EQ(run.status, 202) << run.body;
  json tick;
  EXPECT_TRUE(stream.until(
      [&](const json& f) {
        if (f["type"] == "tick") tick = f;
        return !tick.is_null();
      },
      60s));
  EXPECT_EQ(tick["world"], "symbolic");
  EXPECT_EQ(tick["domain"], "office");
  EXPECT_TRUE(tick["conditions"].contains("HasMail"));
  EXPECT_TRUE(tick["achieved"].contains("deliver_mail"));
  EXPECT_FALSE(tick.contains("pose"));
  ASSERT_EQ(wait_run(d, id, run.json()["id"].get<std::int64_t>())["status"], "completed");
  const auto episodes = d.get(base + "/episodes?limit=100").json();
  ASSERT_EQ(episodes["total"], 20);
  for (const auto& e : episodes["items"]) {
    EXPECT_EQ(e["wasted_decisions"], 0) << "SAN-RL never picks a module that cannot run";
    EXPECT_TRUE(e["outcome"] == "achieved" || e["outcome"] == "horizon") << e;
  }
  EXPECT_GT(d.get(base + "/qtable").json()["entries"].size(), 0U);

  // A user's own document, inline: stored with every setting filled in.
  json own = {{"kind", "symbolic"},
              {"name", "quick-office"},
              {"horizon", 30},
              {"initial", {"AtMailroom", "MailWaiting", "HandsFree"}},
              {"modules", {{{"name", "GoToOffice"}, {"duration", 2}}}}};
  body["world"] = own;
  const auto created = d.post("/v1/agents", body);
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.json()["world"]["modules"][1]["duration"], 2);
  EXPECT_EQ(created.json()["world"]["until"], "achieved");
  const auto own_id = created.json()["id"].get<std::int64_t>();
  const auto own_run = d.post("/v1/agents/" + std::to_string(own_id) + "/runs", {{"mode", "test"}, {"episodes", 3}});
  ASSERT_EQ(own_run.status, 202);
  EXPECT_EQ(wait_run(d, own_id, own_run.json()["id"].get<std::int64_t>())["status"], "completed");

  const auto agents_before = d.get("/v1/agents").json()["items"].size();
  struct Case {
    json world;
    int status;
    std::string path;
  };
  auto with = [&](auto edit) {
    json w = own;
    edit(w);
    return w;
  };
  const Case cases[] = {
      {with([](json& w) { w["modules"][0]["success"] = 2; }), 422, "world.modules[0].success"},
      {with([](json& w) { w["modules"][0]["name"] = "Fly"; }), 422, "world.modules[0].name"},
      {with([](json& w) { w["events"] = {{{"name", "e"}, {"literal", "Mail"}, {"rate", 1}}}; }), 422,
       "world.events[0].literal"},
      {with([](json& w) { w.erase("horizon"); }), 422, "world.horizon"},
      {{{"kind", "symbolic"}, {"domain", 3}}, 400, "world.domain"},
      {{{"kind", "symbolic"}, {"domain", "office"}, {"horizon", 3}}, 400, "world.horizon"},
      {{{"kind", "symbolic"}, {"domain", "kitchen"}}, 404, ""},
      {{{"kind", "symbolc"}}, 400, "world.kind"},
  };
  for (const auto& c : cases) {
    body["world"] = c.world;
    const auto r = d.post("/v1/agents", body);
    EXPECT_EQ(r.status, c.status) << c.world << ": " << r.body;
    if (!c.path.empty()) {
      EXPECT_EQ(r.json()["error"]["path"], c.path) << r.body;
    }
  }
  // The built-in office world over the navigation network: its modules are not the network's.
  const auto wrong = d.post("/v1/agents", {{"network", "navigation"}, {"learner", "san-rl"},
                                           {"world", {{"kind", "symbolic"}, {"domain", "office"}}}});
  EXPECT_EQ(wrong.status, 422) << wrong.body;
  EXPECT_EQ(d.put(base + "/world", with([](json& w) { w["tick"] = -1; })).json()["error"]["path"], "world.tick");
  EXPECT_EQ(d.get("/v1/agents").json()["items"].size(), agents_before) << "nothing stored";
  EXPECT_EQ(d.get(base).json()["world"], (json{{"kind", "symbolic"}, {"domain", "office"}}));
}

}  // namespace
