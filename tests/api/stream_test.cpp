// The stream as a client shapes it: the query's frame types and rates, episodes in batches,
// slow clients thinned rather than dropped, and the bound after which one is closed; against
// the real sanrld over WebSocket.
#include <signal.h>

#include <chrono>
#include <map>
#include <set>
#include <string>
#include <thread>

#include <boost/asio.hpp>
#include <gtest/gtest.h>

#include "tests/support/daemon.hpp"
#include "tests/support/process.hpp"

namespace {

using nlohmann::json;
using sanrl::test::Daemon;
using sanrl::test::eventually;
using sanrl::test::StreamClient;
using sanrl::test::TempDir;
using namespace std::chrono_literals;

std::int64_t create_agent(const Daemon& d) {
  const auto r = d.post("/v1/agents", {{"network", "navigation"},
                                       {"learner", "san-rl"},
                                       {"world", {{"kind", "sim"}, {"map", "paper"}}},
                                       {"seed", 11}});
  EXPECT_EQ(r.status, 201) << r.body;
  return r.json()["id"].get<std::int64_t>();
}

double metric(const Daemon& d, const std::string& line_start) {
  const auto text = d.get("/metrics").body;
  const auto at = text.find("\n" + line_start + " ");
  return at == std::string::npos ? -1 : std::stod(text.substr(at + line_start.size() + 2));
}

const std::map<std::string, std::string> k_upgrade = {{"Upgrade", "websocket"},
                                                      {"Connection", "Upgrade"},
                                                      {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="},
                                                      {"Sec-WebSocket-Version", "13"}};

// What a client learnt of the episodes from `episode` and `episodes` frames: each index once,
// in order, with no gap.
struct Coverage {
  std::int64_t next = 0, frames = 0, batches = 0;
  bool ordered = true;
  void add(const json& f) {
    if (f["type"] == "episode") {
      ordered = ordered && f["episode"] == next;
      next = f["episode"].get<std::int64_t>() + 1;
      ++frames;
    } else if (f["type"] == "episodes") {
      ordered = ordered && f["first"] == next && f["last"].get<std::int64_t>() - f["first"].get<std::int64_t>() + 1 == f["count"];
      next = f["last"].get<std::int64_t>() + 1;
      ++batches;
    }
  }
};

bool run_ended(const json& f, std::int64_t run) {
  return f["type"] == "run" && f["run"]["id"] == run && f["run"]["status"] != "queued" && f["run"]["status"] != "running";
}

TEST(Stream, ItsParametersAreValidatedNamingTheParameter) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id) + "/stream";
  const std::pair<const char*, const char*> bad[] = {
      {"?tick_hz=61", "tick_hz"},         {"?tick_hz=-1", "tick_hz"},         {"?decision_hz=many", "decision_hz"},
      {"?episode_hz=1e9", "episode_hz"},  {"?episode_hz=", "episode_hz"},     {"?types=tick,frames", "types"},
      {"?types=", "types"},               {"?types=tick,,run", "types"},      {"?tick-hz=5", "tick-hz"},
      {"?tick_hz=5&tick_hz=6", "tick_hz"}, {"?episode_hz=nan", "episode_hz"},
      // A positive rate too small to keep as a period (it once meant no limit at all).
      {"?tick_hz=1e-300", "tick_hz"},     {"?decision_hz=0.005", "decision_hz"}, {"?episode_hz=1e-10", "episode_hz"},
  };
  for (const auto& [query, path] : bad) {
    const auto r = d.request("GET", base + query, "", k_upgrade);
    EXPECT_EQ(r.status, 400) << query;
    ASSERT_EQ(r.headers.count("Content-Type"), 1U) << query;
    EXPECT_EQ(r.json()["error"]["path"], path) << query << ": " << r.body;
    EXPECT_EQ(r.json()["error"]["code"], "bad_request");
    EXPECT_THROW(StreamClient(d.port(), base + query), std::exception) << query;
  }
  EXPECT_NE(d.request("GET", base + "?decision_hz=2x", "", k_upgrade).json()["error"]["message"].get<std::string>().find("all"),
            std::string::npos) << "the message says what is allowed";
  for (const char* ok : {"", "?", "?types=run&", "?tick_hz=0.5", "?decision_hz=all&episode_hz=0",
                         "?types=run,priorities,link&episode_hz=60", "?tick_hz=0&decision_hz=0&types=episode",
                         "?episode_hz=0.01"})
    EXPECT_NO_THROW(StreamClient(d.port(), base + ok)) << ok;
}

// Three clients of one training run, each asking for something else, each getting just that;
// and what the episodes they see cover is what is stored.
TEST(Stream, TypesAndRatesShapeWhatEachClientGets) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--stream-timeout", "300"});  // the clients are read one after the other
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient runs_only(d.port(), base + "/stream?types=run");
  StreamClient batched(d.port(), base + "/stream?types=episode,run&episode_hz=2");
  StreamClient every(d.port(), base + "/stream?episode_hz=0&decision_hz=0&tick_hz=0");
  const auto started = std::chrono::steady_clock::now();
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 2000}});
  ASSERT_EQ(run.status, 202);
  const auto run_id = run.json()["id"].get<std::int64_t>();

  std::set<std::string> runs_only_types;
  ASSERT_TRUE(runs_only.until([&](const json& f) {
    runs_only_types.insert(f["type"].get<std::string>());
    return run_ended(f, run_id);
  }, 120s));
  EXPECT_EQ(runs_only_types, std::set<std::string>{"run"});

  Coverage b;
  std::set<std::string> batched_types;
  json batch;
  ASSERT_TRUE(batched.until([&](const json& f) {
    batched_types.insert(f["type"].get<std::string>());
    b.add(f);
    if (f["type"] == "episodes") batch = f;
    return run_ended(f, run_id);
  }, 120s));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  EXPECT_EQ(batched_types, (std::set<std::string>{"episodes", "run"}));
  EXPECT_TRUE(b.ordered);
  EXPECT_EQ(b.next, 2000) << "the batches cover every episode";
  EXPECT_LE(b.batches, 2 * seconds + 2) << "the first at once, then at most 2 a second, and one before the run's end";
  EXPECT_EQ(batch["last_episode"]["episode"], 1999);
  EXPECT_EQ(batch["modes"]["train"], batch["count"]);
  std::int64_t outcomes = 0;
  for (const auto& [k, n] : batch["outcomes"].items()) outcomes += n.get<std::int64_t>();
  EXPECT_EQ(outcomes, batch["count"]);
  EXPECT_LE(batch["reward"]["min"].get<double>(), batch["reward"]["mean"].get<double>());
  EXPECT_GE(batch["reward"]["max"].get<double>(), batch["reward"]["mean"].get<double>());

  Coverage e;
  std::set<std::string> every_types;
  ASSERT_TRUE(every.until([&](const json& f) {
    every_types.insert(f["type"].get<std::string>());
    e.add(f);
    return run_ended(f, run_id);
  }, 120s));
  EXPECT_TRUE(e.ordered);
  EXPECT_EQ(e.next, 2000);
  EXPECT_GT(e.frames, 0) << "episodes one by one while it keeps up";
  EXPECT_EQ(every_types.count("tick") + every_types.count("decision"), 0U) << "rate 0: none";
  EXPECT_EQ(d.get(base + "/episodes").json()["total"], 2000);
}

// Two clients of every episode, one by one while they keep up. The one that reads slowly (a
// small socket buffer, one frame while the other is read for 50 ms) is sent less, not
// dropped: once behind, its episodes come merged into batches that still cover every one,
// and it stays connected; the one that keeps up gets each episode. Which frames are merged or
// kept for a slow client is the stream channel's policy, unit-tested at length in
// tests/server/stream_channel_test.cpp; here it is behind a real socket, over a short run.
TEST(Stream, ASlowClientIsThinnedAndStaysConnected) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--stream-timeout", "300"});
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient slow(d.port(), base + "/stream?tick_hz=60&episode_hz=0", 1024);
  StreamClient reader(d.port(), base + "/stream?episode_hz=0");
  constexpr std::int64_t k_episodes = 300;
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", k_episodes}});
  ASSERT_EQ(run.status, 202);
  const auto run_id = run.json()["id"].get<std::int64_t>();
  Coverage r, s;
  bool reader_done = false, slow_done = false;
  int slow_frames = 0;
  for (int i = 0; i < 5000 && !slow_done; ++i) {
    if (!reader_done) {
      (void)reader.until([&](const json& f) {
        r.add(f);
        return reader_done = run_ended(f, run_id);
      }, 50ms);
    }
    auto f = slow.next(10s);
    ASSERT_TRUE(f) << slow.recent();
    ++slow_frames;
    s.add(*f);
    slow_done = run_ended(*f, run_id);
  }
  ASSERT_TRUE(slow_done) << slow.recent();
  if (!reader_done) {
    ASSERT_TRUE(reader.until([&](const json& f) {
      r.add(f);
      return run_ended(f, run_id);
    }, 60s));
  }
  EXPECT_TRUE(r.ordered);
  EXPECT_EQ(r.next, k_episodes);
  EXPECT_GT(r.frames, 0) << "episodes one by one while it keeps up";
  EXPECT_FALSE(slow.closed());
  EXPECT_TRUE(s.ordered);
  EXPECT_EQ(s.next, k_episodes) << "its batches still cover every episode";
  EXPECT_GT(s.batches, 0) << "once behind, its episodes are merged (" << slow_frames << " frames)";
  EXPECT_LT(s.frames, k_episodes);
  EXPECT_EQ(metric(d, "sanrl_stream_clients_closed_total{reason=\"slow\"}"), 0);
  EXPECT_EQ(metric(d, "sanrl_stream_clients_closed_total{reason=\"stalled\"}"), 0);
  EXPECT_EQ(metric(d, "sanrl_websocket_clients"), 2) << "both still connected";
}

// A client that completes the handshake and never reads again is closed within the stream
// timeout of its socket taking no more, and counted; the run and a reading client go on.
TEST(Stream, AClientThatNeverReadsIsClosedWithinTheTimeout) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--stream-timeout", "1"});
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::socket stalled(ioc);
  stalled.open(boost::asio::ip::tcp::v4());
  stalled.set_option(boost::asio::socket_base::receive_buffer_size(1024));
  stalled.connect({boost::asio::ip::make_address("127.0.0.1"), d.port()});
  const std::string handshake = "GET " + base + "/stream?tick_hz=60&decision_hz=60&episode_hz=60 HTTP/1.1\r\n"
                                "Host: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
  boost::asio::write(stalled, boost::asio::buffer(handshake));
  StreamClient reader(d.port(), base + "/stream");
  ASSERT_TRUE(eventually([&] { return metric(d, "sanrl_websocket_clients") == 2; }));
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  ASSERT_EQ(run.status, 202);
  const auto run_id = run.json()["id"].get<std::int64_t>();
  bool closed = false;
  for (const auto end = std::chrono::steady_clock::now() + 60s; !closed && std::chrono::steady_clock::now() < end;) {
    for (int i = 0; i < 50; ++i) (void)reader.next(10ms);  // the reader keeps reading
    closed = metric(d, "sanrl_stream_clients_closed_total{reason=\"stalled\"}") == 1;
  }
  EXPECT_TRUE(closed) << d.log();
  EXPECT_FALSE(reader.closed()) << reader.recent();
  EXPECT_TRUE(eventually([&] { return metric(d, "sanrl_websocket_clients") == 1; }));
  // The reader is still served, the run still runs.
  const auto before = d.get(base + "/runs/" + std::to_string(run_id)).json()["completed"].get<std::int64_t>();
  ASSERT_TRUE(reader.until([&](const json& f) { return f["type"] == "episodes" && f["last"] > before; }, 30s));
  EXPECT_EQ(d.get(base + "/runs/" + std::to_string(run_id)).json()["status"], "running");
  EXPECT_EQ(d.request("DELETE", base + "/runs/" + std::to_string(run_id)).status, 202);
  EXPECT_EQ(d.wait_run(id, run_id)["status"], "cancelled");
}

// A client that reads, but too little to take even the run and priorities frames, is closed
// with a close frame (1013, try again later) that says why, once the oldest has waited the
// timeout. (A client that takes nothing at all cannot be sent a close frame: see above.)
TEST(Stream, AClientTooSlowForTheFramesNeverDroppedGetsACloseFrameWithTheReason) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--stream-timeout", "4"});
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient slow(d.port(), base + "/stream?types=priorities", 1024);
  // Priorities changed far faster than the client reads them (50 frames a second).
  std::atomic<bool> flood{true};
  std::thread writer([&] {
    for (int i = 0; flood && i < 100000; ++i) (void)d.put(base + "/priorities", {{"reach_target", 1.0 + (i % 100) / 100.0}});
  });
  const auto until = std::chrono::steady_clock::now() + 8s;
  while (std::chrono::steady_clock::now() < until && !slow.closed()) {
    (void)slow.next(1s);
    std::this_thread::sleep_for(20ms);
  }
  flood = false;
  writer.join();
  for (int i = 0; i < 100000 && !slow.closed(); ++i) (void)slow.next(10s);  // then it reads what is left
  ASSERT_TRUE(slow.closed()) << slow.recent();
  EXPECT_EQ(slow.close_code(), 1013) << slow.recent() << d.log();
  EXPECT_NE(slow.close_reason().find("cannot keep up"), std::string::npos) << slow.close_reason();
  EXPECT_EQ(metric(d, "sanrl_stream_clients_closed_total{reason=\"slow\"}"), 1);
}

// A client that ends its side of the connection (a half close) and reads no more is let go at
// once, even with a write of the server's still waiting for it.
TEST(Stream, AClientThatHalfClosesIsLetGo) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db", {"--stream-timeout", "60"});
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  boost::asio::io_context ioc;
  std::vector<boost::asio::ip::tcp::socket> gone;
  for (int i = 0; i < 3; ++i) {
    gone.emplace_back(ioc);
    auto& socket = gone.back();
    socket.open(boost::asio::ip::tcp::v4());
    socket.set_option(boost::asio::socket_base::receive_buffer_size(1024));
    socket.connect({boost::asio::ip::make_address("127.0.0.1"), d.port()});
    const std::string handshake = "GET " + base + "/stream?tick_hz=60&decision_hz=all&episode_hz=0 HTTP/1.1\r\n"
                                  "Host: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                                  "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    boost::asio::write(socket, boost::asio::buffer(handshake));
  }
  ASSERT_TRUE(eventually([&] { return metric(d, "sanrl_websocket_clients") == 3; }));
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  ASSERT_EQ(run.status, 202);
  // The run goes on until their buffers are full and the server has writes waiting: the
  // frames of 500 episodes are far more than a socket of 1 KiB that nobody reads takes.
  const auto run_path = base + "/runs/" + std::to_string(run.json()["id"].get<std::int64_t>());
  ASSERT_TRUE(eventually([&] { return d.get(run_path).json()["completed"].get<std::int64_t>() >= 500; }, 60s));
  for (auto& socket : gone) socket.shutdown(boost::asio::ip::tcp::socket::shutdown_send);
  EXPECT_TRUE(eventually([&] { return metric(d, "sanrl_websocket_clients") == 0; }, 10s))
      << "a stream timeout of 60 s, and yet they are gone at once";
  EXPECT_EQ(d.request("DELETE", run_path).status, 202);
}

// A client that talks: a message over 4 KiB ends its stream (1009, message too big, when the
// close frame reaches it before the reset of its unread bytes), and is not buffered.
TEST(Stream, AClientsMessagesAreBounded) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  StreamClient quiet(d.port(), "/v1/agents/" + std::to_string(id) + "/stream");
  quiet.send("small talk is ignored");
  StreamClient talker(d.port(), "/v1/agents/" + std::to_string(id) + "/stream");
  talker.send(std::string(64 * 1024, 'x'));
  for (int i = 0; i < 100 && !talker.closed(); ++i) (void)talker.next(1s);
  ASSERT_TRUE(talker.closed());
  EXPECT_TRUE(talker.close_code() == 1009 || talker.close_code() == 0) << talker.recent();
  EXPECT_TRUE(eventually([&] { return metric(d, "sanrl_websocket_clients") == 1; })) << "the quiet one stays";
  EXPECT_FALSE(quiet.closed());
}

// SIGTERM: every client gets its run's last frame (interrupted), then the close frame 1001,
// a busy one as well as a quiet one.
TEST(Stream, ADaemonStoppingSendsEachClientItsRunsEndAndCloses) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient busy(d.port(), base + "/stream?tick_hz=60&decision_hz=60&episode_hz=60");
  StreamClient quiet(d.port(), base + "/stream?types=run");
  const auto run = d.post(base + "/runs", {{"mode", "train"}, {"episodes", 100000}});
  ASSERT_EQ(run.status, 202);
  ASSERT_TRUE(busy.until([](const json& f) { return f["type"] == "episodes"; }, 30s));
  d.signal(SIGTERM);
  for (auto* client : {&busy, &quiet}) {
    std::optional<json> last_run;
    for (int i = 0; i < 100000 && !client->closed(); ++i)
      if (auto f = client->next(10s); f && (*f)["type"] == "run") last_run = (*f)["run"];
    ASSERT_TRUE(client->closed());
    EXPECT_EQ(client->close_code(), 1001) << client->recent() << d.log();
    ASSERT_TRUE(last_run) << client->recent();
    EXPECT_EQ((*last_run)["status"], "interrupted") << client->recent();
  }
  EXPECT_EQ(d.wait(10s), 0) << d.log();
}

// Deleting an agent ends its streams: a normal close frame (1000) that says so.
TEST(Stream, DeletingTheAgentClosesItsStreams) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient watcher(d.port(), base + "/stream");
  ASSERT_TRUE(eventually([&] { return metric(d, "sanrl_websocket_clients") == 1; }));
  ASSERT_EQ(d.request("DELETE", base).status, 204);
  for (int i = 0; i < 100 && !watcher.closed(); ++i) (void)watcher.next(1s);
  ASSERT_TRUE(watcher.closed());
  EXPECT_EQ(watcher.close_code(), 1000);
  EXPECT_NE(watcher.close_reason().find("deleted"), std::string::npos) << watcher.close_reason();
}

// decision_hz=all: every decision of an episode at pace max, in order, for a client that
// keeps up; the default client gets at most its rate.
TEST(Stream, EveryDecisionForAClientThatAsks) {
  TempDir dir;
  Daemon d(dir.path() + "/sanrl.db");
  const auto id = create_agent(d);
  const auto base = "/v1/agents/" + std::to_string(id);
  StreamClient all(d.port(), base + "/stream?decision_hz=all&types=decision,episode,run&episode_hz=0");
  const auto run = d.post(base + "/runs", {{"mode", "test"}, {"episodes", 1}});
  ASSERT_EQ(run.status, 202);
  int decisions = 0;
  json episode;
  ASSERT_TRUE(all.until([&](const json& f) {
    if (f["type"] == "decision") ++decisions;
    if (f["type"] == "episode") episode = f;
    return !episode.is_null();
  }, 60s));
  EXPECT_EQ(decisions, episode["decisions"]) << "one frame per decision of the episode";
}

}  // namespace
