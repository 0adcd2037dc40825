// The stream relay between two stream endpoints in one process: an "owner" (a sink and its
// WebSocket server, where frames are published as a run would) and a "follower" (another sink
// and server, whose relay follows the owner's stream), with real WebSocket clients of the
// follower's stream checking what they get against what was published on the owner.
#include "server/stream_relay.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <condition_variable>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/metrics.hpp"
#include "server/shared_state.hpp"
#include "server/stream_channel.hpp"
#include "server/websocket_session.hpp"

namespace sanrl::server {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

constexpr std::int64_t k_agent = 7;

// Polls pred every 5 ms until it holds or the time is up.
bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout = 5000ms) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

// The subscription of a stream query, as the router reads it (the few keys the tests use).
api::Subscription parse_query(const std::string& query) {
  api::Subscription s;
  std::size_t start = 0;
  while (start < query.size()) {
    const auto amp = std::min(query.find('&', start), query.size());
    const auto pair = query.substr(start, amp - start);
    start = amp + 1;
    const auto eq = pair.find('=');
    if (eq == std::string::npos) continue;
    const auto key = pair.substr(0, eq), value = pair.substr(eq + 1);
    if (key == "types") {
      s.types = 0;
      std::size_t p = 0;
      while (p <= value.size()) {
        const auto comma = std::min(value.find(',', p), value.size());
        if (auto k = api::frame_kind_from_string(value.substr(p, comma - p))) s.types |= 1U << static_cast<unsigned>(*k);
        p = comma + 1;
      }
    } else if (key == "decision_hz" && value == "all") {
      s.every_decision = true;
    } else if (key == "tick_hz") {
      s.tick_hz = std::stod(value);
    } else if (key == "decision_hz") {
      s.decision_hz = std::stod(value);
    } else if (key == "episode_hz") {
      s.episode_hz = std::stod(value);
    }
  }
  return s;
}

// One daemon's stream: a sink and a server of /v1/agents/{id}/stream upgrades (the
// websocket_session of sanrld, without the router and the host).
class Endpoint {
 public:
  std::shared_ptr<shared_state> state;  // its sink

  explicit Endpoint(net::io_context& ioc, unsigned short port = 0)
      : state(std::make_shared<shared_state>()), ioc_(ioc), acceptor_(net::make_strand(ioc)) {
    const tcp::endpoint at(net::ip::make_address("127.0.0.1"), port);
    acceptor_.open(at.protocol());
    acceptor_.set_option(net::socket_base::reuse_address(true));
    acceptor_.bind(at);
    acceptor_.listen();
    port_ = acceptor_.local_endpoint().port();
    accept();
  }
  Endpoint(const Endpoint&) = delete;
  Endpoint& operator=(const Endpoint&) = delete;

  [[nodiscard]] unsigned short port() const { return port_; }
  [[nodiscard]] std::string url() const { return std::string("http://127.0.0.1:").append(std::to_string(port_)); }
  [[nodiscard]] std::vector<std::string> targets() const {
    std::lock_guard lock(mutex_);
    return targets_;
  }
  // The daemon goes away: no more connections, its clients closed.
  void shut() {
    std::promise<void> done;
    net::post(acceptor_.get_executor(), [&] {
      beast::error_code ignored;
      acceptor_.close(ignored);
      done.set_value();
    });
    done.get_future().wait();
    state->close_all();
  }
  void publish(api::FrameKind kind, const json& frame, bool barrier = false) {
    state->publish(k_agent, api::Frame{kind, std::make_shared<const std::string>(frame.dump()), nullptr, barrier});
  }


 private:
  struct Upgrade : std::enable_shared_from_this<Upgrade> {
    Upgrade(tcp::socket&& s, Endpoint& e) : stream(std::move(s)), endpoint(e) {}
    beast::tcp_stream stream;
    beast::flat_buffer buffer;
    http::request<http::string_body> request;
    Endpoint& endpoint;
    void run() {
      stream.expires_after(5s);
      http::async_read(stream, buffer, request, [self = shared_from_this()](beast::error_code ec, std::size_t) {
        if (ec || !websocket::is_upgrade(self->request)) return;
        const std::string target(self->request.target());
        const auto q = target.find('?');
        const std::string path = target.substr(0, q);
        const std::string prefix = "/v1/agents/";
        if (path.compare(0, prefix.size(), prefix) != 0) return;
        const std::int64_t agent = std::stoll(path.substr(prefix.size()));
        {
          std::lock_guard lock(self->endpoint.mutex_);
          self->endpoint.targets_.push_back(target);
        }
        self->stream.expires_never();
        std::make_shared<websocket_session>(self->stream.release_socket(), self->endpoint.state,
                                            self->endpoint.metrics_, agent,
                                            parse_query(q == std::string::npos ? "" : target.substr(q + 1)))
            ->run(std::move(self->request));
      });
    }
  };

  void accept() {
    acceptor_.async_accept(net::make_strand(ioc_), [this](beast::error_code ec, tcp::socket socket) {
      if (ec) return;
      std::make_shared<Upgrade>(std::move(socket), *this)->run();
      accept();
    });
  }

  net::io_context& ioc_;
  api::Metrics metrics_;
  tcp::acceptor acceptor_;
  unsigned short port_ = 0;
  mutable std::mutex mutex_;
  std::vector<std::string> targets_;
};

// A stream client, as a dashboard is one: what it has received, in order.
class Client : public std::enable_shared_from_this<Client> {
 public:
  Client(net::io_context& ioc, unsigned short port, const std::string& query) : ws_(net::make_strand(ioc)) {
    auto& socket = beast::get_lowest_layer(ws_);
    socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws_.handshake("127.0.0.1", std::string("/v1/agents/").append(std::to_string(k_agent)).append("/stream?").append(query));
  }
  void start() {
    net::post(ws_.get_executor(), [self = shared_from_this()] { self->read(); });
  }
  void close() {
    net::post(ws_.get_executor(), [self = shared_from_this()] {
      self->ws_.async_close(websocket::close_code::normal, [self](beast::error_code) {});
    });
  }
  [[nodiscard]] std::vector<json> frames() const {
    std::lock_guard lock(mutex_);
    return frames_;
  }
  [[nodiscard]] std::vector<std::string> texts() const {
    std::lock_guard lock(mutex_);
    return texts_;
  }
  [[nodiscard]] std::vector<json> of(const std::string& type) const {
    std::vector<json> out;
    for (auto& f : frames())
      if (f["type"] == type) out.push_back(f);
    return out;
  }
  [[nodiscard]] bool has_text(const std::string& text) const {
    std::lock_guard lock(mutex_);
    return std::find(texts_.begin(), texts_.end(), text) != texts_.end();
  }

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      auto text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(self->buffer_.size());
      {
        std::lock_guard lock(self->mutex_);
        self->frames_.push_back(json::parse(text));
        self->texts_.push_back(std::move(text));
      }
      self->read();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer buffer_;
  mutable std::mutex mutex_;
  std::vector<json> frames_;
  std::vector<std::string> texts_;
};

json run_frame(int n, const std::string& status = "running") {
  return {{"type", "run"},
          {"agent_id", k_agent},
          {"wall_time", 1.8e9 + n * 0.001 + 0.000123},
          {"run", {{"id", 3}, {"status", status}, {"completed", n}}}};
}

std::shared_ptr<const std::vector<std::string>> goals() {
  static const auto names = std::make_shared<const std::vector<std::string>>(std::vector<std::string>{"stay_safe", "reach_target"});
  return names;
}

// The episode a run would publish (components and priorities in the network's goal order).
std::shared_ptr<const api::EpisodeSummary> episode(std::int64_t index, std::int64_t run = 3) {
  auto e = std::make_shared<api::EpisodeSummary>();
  e->agent_id = k_agent;
  e->index = index;
  e->run_id = run;
  e->mode = index % 5 == 0 ? "test" : "train";
  e->outcome = index % 3 == 0 ? "collided" : "reached";
  e->reward = 0.1 * static_cast<double>(index) - 3.3;
  e->duration = 12.5 + 0.01 * static_cast<double>(index);
  e->decisions = 40 + index;
  e->wall_time = 1.8e9 + 0.0013 * static_cast<double>(index) + 0.000017;
  e->components = {e->reward / 3, 2 * e->reward / 3};
  e->priorities = {0.25, 0.75};
  e->component_names = goals();
  return e;
}

class StreamRelayTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int i = 0; i < 2; ++i) threads_.emplace_back([this] { ioc_.run(); });
  }
  void TearDown() override {
    relay_.reset();
    for (auto& c : clients_) c->close();
    std::this_thread::sleep_for(50ms);
    work_.reset();
    ioc_.stop();
    for (auto& t : threads_) t.join();
  }

  RelayOptions fast() {
    RelayOptions o;
    o.rate_check = 100ms;
    o.connect_timeout = 1000ms;
    return o;
  }
  WebSocketRelay& relay(RelayOptions o) {
    relay_ = std::make_unique<WebSocketRelay>(ioc_, follower_->state, o);
    return *relay_;
  }
  std::shared_ptr<Client> client(const std::string& query) {
    auto c = std::make_shared<Client>(ioc_, follower_->port(), query);
    c->start();
    clients_.push_back(c);
    return c;
  }
  // The relay is connected to the owner with the query it has now.
  bool relayed(Endpoint& owner, std::size_t connections = 1) {
    return eventually([&] { return relay_->connections(k_agent) >= connections && owner.state->clients() == 1; });
  }

  net::io_context ioc_;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work_{net::make_work_guard(ioc_)};
  std::vector<std::thread> threads_;
  std::unique_ptr<Endpoint> owner_ = std::make_unique<Endpoint>(ioc_), follower_ = std::make_unique<Endpoint>(ioc_);
  std::unique_ptr<WebSocketRelay> relay_;
  std::vector<std::shared_ptr<Client>> clients_;
};

TEST_F(StreamRelayTest, TicksDecisionsRunAndLinkFramesArriveUnchangedAndPrioritiesStayHome) {
  auto local = client("tick_hz=60&decision_hz=all&episode_hz=0");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  const auto target = owner_->targets().back();
  EXPECT_NE(target.find("types=tick,decision,episode,run,link"), std::string::npos) << target;
  EXPECT_NE(target.find("tick_hz=60"), std::string::npos) << target;
  EXPECT_NE(target.find("decision_hz=all"), std::string::npos) << target;
  EXPECT_NE(target.find("episode_hz=0"), std::string::npos) << target;

  const json tick = {{"type", "tick"}, {"agent_id", k_agent}, {"wall_time", 1.8e9 + 0.123456789}, {"x", 1.5}};
  owner_->publish(api::FrameKind::tick, tick);
  ASSERT_TRUE(eventually([&] { return local->has_text(tick.dump()); })) << "the tick, unchanged";
  std::vector<json> decisions;
  for (int i = 0; i < 30; ++i) {
    decisions.push_back({{"type", "decision"}, {"agent_id", k_agent}, {"wall_time", 1.8e9 + i * 0.01}, {"n", i}});
    owner_->publish(api::FrameKind::decision, decisions.back());
    std::this_thread::sleep_for(2ms);
  }
  owner_->publish(api::FrameKind::priorities, {{"type", "priorities"}, {"agent_id", k_agent}, {"wall_time", 1.0}});
  owner_->publish(api::FrameKind::run, run_frame(1), true);
  const json link = {{"type", "link"}, {"agent_id", k_agent}, {"wall_time", 2.0}, {"status", {{"state", "connected"}}}};
  owner_->publish(api::FrameKind::link, link);
  ASSERT_TRUE(eventually([&] { return local->has_text(link.dump()); }));
  std::vector<std::string> got;
  for (auto& t : local->texts())
    if (t.find("\"decision\"") != std::string::npos) got.push_back(t);
  ASSERT_EQ(got.size(), decisions.size()) << "every decision, as a client of every decision asked";
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], decisions[i].dump());
  EXPECT_TRUE(local->has_text(run_frame(1).dump()));
  EXPECT_TRUE(local->of("priorities").empty()) << "every daemon publishes its own priorities";
  for (auto& f : local->frames()) {
    if (f["type"] == "run") {
      EXPECT_EQ(f["wall_time"].get<double>(), run_frame(1)["wall_time"].get<double>()) << "the owner's stamp";
    }
  }
}

TEST_F(StreamRelayTest, EveryEpisodeComesInOrderAsOnTheOwnerAndBatchesSumThem) {
  auto every = client("types=episode,run&episode_hz=0");
  auto batches = client("types=episode,run&episode_hz=2");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  EXPECT_NE(owner_->targets().back().find("episode_hz=0"), std::string::npos) << "every episode, for `every`";
  constexpr int n = 100;
  double reward_sum = 0;
  for (int i = 0; i < n; ++i) {
    auto e = episode(i);
    reward_sum += e->reward;
    owner_->state->publish(k_agent, api::Frame{api::FrameKind::episode, nullptr, e, false});
    std::this_thread::sleep_for(4ms);
  }
  owner_->publish(api::FrameKind::run, run_frame(n, "completed"), true);
  ASSERT_TRUE(eventually([&] { return !every->of("run").empty() && !batches->of("run").empty(); }));

  const auto texts = every->texts();
  std::vector<std::string> episodes;
  for (auto& t : texts)
    if (t.find("\"type\":\"episode\"") != std::string::npos) episodes.push_back(t);
  ASSERT_EQ(episodes.size(), static_cast<std::size_t>(n)) << "one frame each, none batched";
  for (int i = 0; i < n; ++i) EXPECT_EQ(episodes[static_cast<std::size_t>(i)], api::episode_frame(*episode(i))) << i;
  EXPECT_EQ(every->frames().back()["type"], "run") << "a run's episodes before its end";

  std::int64_t count = 0, next = 0, collided = 0;
  double sum = 0;
  for (auto& f : batches->frames()) {
    if (f["type"] == "run") {
      EXPECT_EQ(count, n) << "every episode before the run's end";
      continue;
    }
    ASSERT_EQ(f["type"], "episodes");
    EXPECT_EQ(f["first"].get<std::int64_t>(), next);
    next = f["last"].get<std::int64_t>() + 1;
    count += f["count"].get<std::int64_t>();
    sum += f["reward"]["mean"].get<double>() * f["count"].get<double>();
    collided += f["outcomes"].value("collided", std::int64_t{0});
  }
  EXPECT_EQ(count, n);
  EXPECT_NEAR(sum, reward_sum, 1e-9);
  EXPECT_EQ(collided, (n + 2) / 3);
  EXPECT_LT(batches->of("episodes").size(), 10U) << "at most 2 batches a second";
}

TEST_F(StreamRelayTest, UpstreamBatchesMergeIntoTheLocalClientsBatchesFaithfully) {
  auto batches = client("types=episode,run&episode_hz=3");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  EXPECT_NE(owner_->targets().back().find("episode_hz=3"), std::string::npos) << owner_->targets().back();
  constexpr int n = 600;
  double reward_sum = 0, stay_safe = 0;
  std::int64_t tests = 0;
  for (int i = 0; i < n; ++i) {
    auto e = episode(i);
    reward_sum += e->reward;
    stay_safe += e->components[0];
    tests += e->mode == "test" ? 1 : 0;
    owner_->state->publish(k_agent, api::Frame{api::FrameKind::episode, nullptr, e, false});
    if (i % 50 == 49) std::this_thread::sleep_for(60ms);  // the owner's batches: several
  }
  owner_->publish(api::FrameKind::run, run_frame(n, "completed"), true);
  ASSERT_TRUE(eventually([&] { return !batches->of("run").empty(); }, 8000ms));
  std::int64_t count = 0, next = 0, test_count = 0;
  double sum = 0, safe = 0, lo = 1e9, hi = -1e9;
  json last;
  for (auto& f : batches->of("episodes")) {
    EXPECT_EQ(f["first"].get<std::int64_t>(), next);
    next = f["last"].get<std::int64_t>() + 1;
    const auto c = f["count"].get<std::int64_t>();
    count += c;
    sum += f["reward"]["mean"].get<double>() * static_cast<double>(c);
    safe += f["components"]["stay_safe"].get<double>() * static_cast<double>(c);
    lo = std::min(lo, f["reward"]["min"].get<double>());
    hi = std::max(hi, f["reward"]["max"].get<double>());
    test_count += f["modes"].value("test", std::int64_t{0});
    last = f;
  }
  EXPECT_EQ(count, n);
  EXPECT_NEAR(sum, reward_sum, 1e-6);
  EXPECT_NEAR(safe, stay_safe, 1e-6);
  EXPECT_EQ(lo, episode(0)->reward);
  EXPECT_EQ(hi, episode(n - 1)->reward);
  EXPECT_EQ(test_count, tests);
  EXPECT_EQ(last["last_episode"], json::parse(api::episode_frame(*episode(n - 1))));
  EXPECT_EQ(last["wall_time"].get<double>(), episode(n - 1)->wall_time) << "the owner's stamp";
  EXPECT_EQ(batches->frames().back()["type"], "run");
}

TEST_F(StreamRelayTest, AnEpisodesFrameReadsBackIntoItsNumbers) {
  EpisodeBatch b;
  for (int i = 0; i < 5; ++i) b.add(*episode(i), static_cast<std::size_t>(i % 2), 0);
  b.labels = std::make_shared<const std::vector<std::string>>(std::vector<std::string>{"reached", "collided"});
  b.last_episode = std::make_shared<const std::string>(api::episode_frame(*episode(4)));
  auto parsed = parse_episodes_frame(b.render(k_agent));
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->batch.first, 0);
  EXPECT_EQ(parsed->batch.last, 4);
  EXPECT_EQ(parsed->batch.count, 5);
  EXPECT_EQ(parsed->batch.run_id, 3);
  EXPECT_NEAR(parsed->batch.reward_sum, b.reward_sum, 1e-12);
  EXPECT_EQ(parsed->batch.reward_min, b.reward_min);
  EXPECT_EQ(parsed->batch.wall_time, b.wall_time);
  ASSERT_EQ(parsed->batch.component_names->size(), 2U);
  EXPECT_EQ((*parsed->batch.component_names)[0], "reach_target") << "by name";
  EXPECT_NEAR(parsed->batch.component_sums[0], b.component_sums[1], 1e-12);
  EXPECT_EQ(parsed->outcomes, (std::vector<std::pair<std::string, std::int64_t>>{{"collided", 2}, {"reached", 3}}));
  EXPECT_EQ(json::parse(*parsed->batch.last_episode), json::parse(*b.last_episode));
  EXPECT_FALSE(parse_episodes_frame("{\"type\":\"episode\"}"));
  EXPECT_FALSE(parse_episodes_frame("not json"));
}

// The channel on its own: a relayed `episodes` frame (an episode frame with text and no
// summary) is a bucket for clients of batches and a batch for a client of every episode.
TEST(StreamRelayChannel, ARelayedBatchIsABucketAndABatchForAClientOfEveryEpisode) {
  struct Quiet final : StreamSubscriber {
    void wake() override {}
    void close() override {}
  };
  auto sub = std::make_shared<Quiet>();
  StreamChannel c(k_agent, StreamLimits{});
  api::Subscription every, batches;
  every.episode_hz = 0;
  batches.episode_hz = 1;
  const auto e_id = c.join(every, sub), b_id = c.join(batches, sub);
  EXPECT_TRUE(std::isinf(c.wanted_rate(api::FrameKind::episode))) << "a client of every episode";
  auto t = StreamClock::now();
  c.publish({api::FrameKind::episode, nullptr, episode(0), false}, t);
  EpisodeBatch upstream;
  for (int i = 1; i <= 5; ++i) upstream.add(*episode(i), static_cast<std::size_t>(i % 2), 0);
  upstream.labels = std::make_shared<const std::vector<std::string>>(std::vector<std::string>{"reached", "collided"});
  upstream.last_episode = std::make_shared<const std::string>(api::episode_frame(*episode(5)));
  c.publish({api::FrameKind::episode, std::make_shared<const std::string>(upstream.render(k_agent)), nullptr, false}, t);
  c.publish({api::FrameKind::episode, nullptr, episode(6), false}, t);
  c.publish({api::FrameKind::episode, std::make_shared<const std::string>("{\"type\":\"episodes\"}"), nullptr, false}, t);
  std::vector<json> got;
  for (int i = 0; i < 10; ++i) {
    auto n = c.next(e_id, t);
    if (n.batch) n.frame = std::make_shared<const std::string>(n.batch->render(k_agent));
    if (!n.frame) break;
    got.push_back(json::parse(*n.frame));
  }
  ASSERT_EQ(got.size(), 3U);
  EXPECT_EQ(got[0]["episode"], 0);
  EXPECT_EQ(got[1]["type"], "episodes");
  EXPECT_EQ(got[1]["first"], 1);
  EXPECT_EQ(got[1]["count"], 5);
  EXPECT_EQ(got[1]["outcomes"], json::parse(R"({"collided":3,"reached":2})"));
  EXPECT_EQ(got[2]["episode"], 6);
  t += 2s;
  auto n = c.next(b_id, t);
  ASSERT_TRUE(n.batch);
  EXPECT_EQ(n.batch->first, 0);
  EXPECT_EQ(n.batch->last, 6);
  EXPECT_EQ(n.batch->count, 7);
  EXPECT_NEAR(n.batch->reward_sum, episode(0)->reward + upstream.reward_sum + episode(6)->reward, 1e-9);
  c.leave(e_id);
  EXPECT_EQ(c.wanted_rate(api::FrameKind::episode), 1.0) << "the highest episode_hz";
}

TEST_F(StreamRelayTest, ARateChangeLosesAndDoublesNothing) {
  auto runs = client("types=run");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  EXPECT_NE(owner_->targets().back().find("tick_hz=0"), std::string::npos) << "nobody here wants ticks";
  std::atomic<bool> done{false};
  std::thread publisher([&] {
    for (int i = 0; i < 300; ++i) {
      owner_->publish(api::FrameKind::run, run_frame(i), true);
      std::this_thread::sleep_for(4ms);
    }
    done = true;
  });
  std::this_thread::sleep_for(200ms);
  auto every = client("types=decision&decision_hz=all");
  const bool changed = eventually([&] {
    auto t = owner_->targets();
    return t.size() >= 2 && t.back().find("decision_hz=all") != std::string::npos;
  });
  publisher.join();
  ASSERT_TRUE(changed) << "the upstream is asked for every decision";
  ASSERT_TRUE(eventually([&] { return runs->of("run").size() >= 300; }));
  std::this_thread::sleep_for(100ms);
  const auto got = runs->texts();
  ASSERT_EQ(got.size(), 300U) << "each run frame once";
  for (int i = 0; i < 300; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], run_frame(i).dump()) << i;
  EXPECT_TRUE(eventually([&] { return owner_->state->clients() == 1; })) << "the former connection closed";
  EXPECT_EQ(r.connections(k_agent), 2U);
}

// What a client of batches got: each episode once, in order, summed.
struct Batches {
  std::int64_t count = 0, frames = 0, next = 0;
  double reward = 0;
  bool contiguous = true;
};
Batches sum_batches(const Client& c) {
  Batches b;
  for (auto& f : c.of("episodes")) {
    if (f["first"].get<std::int64_t>() != b.next) b.contiguous = false;
    b.next = f["last"].get<std::int64_t>() + 1;
    b.count += f["count"].get<std::int64_t>();
    b.reward += f["reward"]["mean"].get<double>() * f["count"].get<double>();
    ++b.frames;
  }
  return b;
}

// Episodes published at a steady pace on the owner, then the run's end.
std::thread episodes_on(Endpoint& owner, int n, std::chrono::milliseconds gap, double& reward_sum) {
  reward_sum = 0;
  for (int i = 0; i < n; ++i) reward_sum += episode(i)->reward;
  return std::thread([&owner, n, gap] {
    for (int i = 0; i < n; ++i) {
      owner.state->publish(k_agent, api::Frame{api::FrameKind::episode, nullptr, episode(i), false});
      std::this_thread::sleep_for(gap);
    }
    owner.publish(api::FrameKind::run, run_frame(n, "completed"), true);
  });
}

bool asked(const Endpoint& owner, const std::string& what, std::size_t connection) {
  auto t = owner.targets();
  return t.size() > connection && t[connection].find(what) != std::string::npos;
}

TEST_F(StreamRelayTest, AClientOfEveryEpisodeJoiningMidRunSwitchesTheUpstreamLosingAndDoublingNothing) {
  auto batches = client("types=episode,run&episode_hz=2");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  constexpr int n = 400;
  double reward_sum = 0;
  auto publisher = episodes_on(*owner_, n, 3ms, reward_sum);
  std::this_thread::sleep_for(300ms);
  auto every = client("types=episode,run&episode_hz=0");
  const bool switched = eventually([&] { return asked(*owner_, "episode_hz=0", 1); });
  publisher.join();
  ASSERT_TRUE(switched) << "the upstream is asked for every episode";
  ASSERT_TRUE(eventually([&] { return !batches->of("run").empty() && !every->of("run").empty(); }, 8000ms));
  const auto b = sum_batches(*batches);
  EXPECT_EQ(b.count, n) << "each episode counted once across the switch";
  EXPECT_TRUE(b.contiguous);
  EXPECT_EQ(b.next, n);
  EXPECT_NEAR(b.reward, reward_sum, 1e-6);
  // The late client: batches of what came before the switch, then every episode, as on the owner.
  std::int64_t next = -1;
  int singles = 0;
  for (auto& t : every->texts()) {
    const auto f = json::parse(t);
    if (f["type"] == "episodes") {
      EXPECT_EQ(singles, 0) << "no batch once episodes come one by one";
      if (next >= 0) {
        EXPECT_EQ(f["first"].get<std::int64_t>(), next);
      }
      next = f["last"].get<std::int64_t>() + 1;
    } else if (f["type"] == "episode") {
      const auto index = f["episode"].get<std::int64_t>();
      if (next >= 0) {
        EXPECT_EQ(index, next);
      }
      next = index + 1;
      EXPECT_EQ(t, api::episode_frame(*episode(index)));
      ++singles;
    }
  }
  EXPECT_EQ(next, n);
  EXPECT_GT(singles, n / 3) << "one by one after the switch";
  EXPECT_TRUE(eventually([&] { return owner_->state->clients() == 1; })) << "the former connection closed";
}

TEST_F(StreamRelayTest, TheLastClientOfEveryEpisodeLeavingMidRunLosesAndDoublesNothing) {
  auto batches = client("types=episode,run&episode_hz=2");
  auto every = client("types=episode&episode_hz=0");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  ASSERT_TRUE(asked(*owner_, "episode_hz=0", 0));
  constexpr int n = 400;
  double reward_sum = 0;
  auto publisher = episodes_on(*owner_, n, 3ms, reward_sum);
  std::this_thread::sleep_for(300ms);
  every->close();
  const bool switched = eventually([&] { return asked(*owner_, "episode_hz=2", 1); });
  publisher.join();
  ASSERT_TRUE(switched) << "batches at the rate still wanted";
  ASSERT_TRUE(eventually([&] { return !batches->of("run").empty(); }, 8000ms));
  const auto b = sum_batches(*batches);
  EXPECT_EQ(b.count, n) << "each episode counted once across the switch";
  EXPECT_TRUE(b.contiguous);
  EXPECT_EQ(b.next, n);
  EXPECT_NEAR(b.reward, reward_sum, 1e-6);
}

TEST_F(StreamRelayTest, ABatchRateChangeMidRunKeepsEveryEpisode) {
  auto slow = client("types=episode,run&episode_hz=2");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  constexpr int n = 400;
  double reward_sum = 0;
  auto publisher = episodes_on(*owner_, n, 3ms, reward_sum);
  std::this_thread::sleep_for(300ms);
  auto fast_client = client("types=episode,run&episode_hz=20");
  const bool switched = eventually([&] { return asked(*owner_, "episode_hz=20", 1); });
  publisher.join();
  ASSERT_TRUE(switched);
  ASSERT_TRUE(eventually([&] { return !slow->of("run").empty(); }, 8000ms));
  const auto b = sum_batches(*slow);
  EXPECT_TRUE(b.contiguous);
  EXPECT_EQ(b.next, n);
  // The one place a switch may count episodes twice (no common batch boundary within the grace).
  EXPECT_GE(b.count, n);
  EXPECT_LE(b.count, n + 64) << "at most a batch of the old rate twice";
  std::printf("batch rate change: %lld episodes counted for %d\n", static_cast<long long>(b.count), n);
}

TEST_F(StreamRelayTest, TheRelayConnectsAgainWhenTheOwnerComesBack) {
  auto runs = client("types=run");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  owner_->publish(api::FrameKind::run, run_frame(1), true);
  ASSERT_TRUE(eventually([&] { return runs->has_text(run_frame(1).dump()); }));
  const auto port = owner_->port();
  owner_->shut();
  std::this_thread::sleep_for(700ms);  // a few attempts refused
  auto back = std::make_unique<Endpoint>(ioc_, port);
  ASSERT_TRUE(eventually([&] { return r.connections(k_agent) >= 2 && back->state->clients() == 1; }, 5000ms))
      << "connected again (backoff at most 2 s)";
  back->publish(api::FrameKind::run, run_frame(2), true);
  EXPECT_TRUE(eventually([&] { return runs->has_text(run_frame(2).dump()); }));
  back->shut();
  owner_ = std::move(back);
}

TEST_F(StreamRelayTest, AFrameOverOneMebibyteClosesTheConnectionWhichIsMadeAgain) {
  auto local = client("tick_hz=60");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  const json big = {{"type", "tick"}, {"agent_id", k_agent}, {"wall_time", 1.0}, {"pad", std::string(1100000, 'x')}};
  owner_->publish(api::FrameKind::tick, big);
  ASSERT_TRUE(eventually([&] { return r.connections(k_agent) >= 2 && owner_->state->clients() == 1; }));
  owner_->publish(api::FrameKind::run, run_frame(5), true);
  EXPECT_TRUE(eventually([&] { return local->has_text(run_frame(5).dump()); }));
  for (auto& t : local->texts()) EXPECT_LT(t.size(), 1U << 20);
}

TEST_F(StreamRelayTest, FollowingAnotherOwnerSwitchesAndStopEndsIt) {
  Endpoint other(ioc_);
  auto runs = client("types=run");
  auto& r = relay(fast());
  r.follow(k_agent, owner_->url());
  ASSERT_TRUE(relayed(*owner_));
  r.follow(k_agent, owner_->url());  // the same: nothing changes
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(r.connections(k_agent), 1U);
  EXPECT_EQ(owner_->targets().size(), 1U);

  r.follow(k_agent, other.url());
  ASSERT_TRUE(eventually([&] { return owner_->state->clients() == 0 && other.state->clients() == 1; }));
  ASSERT_TRUE(eventually([&] { return r.connections(k_agent) == 1; }));
  owner_->publish(api::FrameKind::run, run_frame(1), true);
  other.publish(api::FrameKind::run, run_frame(2), true);
  ASSERT_TRUE(eventually([&] { return runs->has_text(run_frame(2).dump()); }));
  EXPECT_FALSE(runs->has_text(run_frame(1).dump())) << "the former owner is no longer followed";

  r.stop(k_agent);
  EXPECT_EQ(r.following(), 0U);
  ASSERT_TRUE(eventually([&] { return other.state->clients() == 0; })) << "stop() closed the connection";
  other.publish(api::FrameKind::run, run_frame(3), true);
  std::this_thread::sleep_for(200ms);
  EXPECT_FALSE(runs->has_text(run_frame(3).dump()));

  r.follow(k_agent, other.url());
  ASSERT_TRUE(eventually([&] { return other.state->clients() == 1; }));
  r.close_all();
  EXPECT_TRUE(eventually([&] { return other.state->clients() == 0; })) << "close_all() closed it";
  r.follow(k_agent, other.url());
  EXPECT_EQ(r.following(), 0U) << "nothing is followed after close_all()";
  other.shut();
}

TEST(StreamRelay, TheTargetAsksForWhatTheLocalClientsWant) {
  shared_state sink;
  RelayOptions o;
  EXPECT_EQ(relay_target(4, sink, o),
            "/v1/agents/4/stream?types=tick,decision,episode,run,link&tick_hz=30&decision_hz=10&episode_hz=10");
  struct Nobody final : StreamSubscriber {
    void wake() override {}
    void close() override {}
  };
  auto a = std::make_shared<Nobody>(), b = std::make_shared<Nobody>();
  api::Subscription s;
  s.tick_hz = 5;
  s.decision_hz = 0.5;
  s.episode_hz = 2.5;
  (void)sink.join(4, s, a);
  EXPECT_EQ(relay_target(4, sink, o),
            "/v1/agents/4/stream?types=tick,decision,episode,run,link&tick_hz=5&decision_hz=0.5&episode_hz=2.5");
  api::Subscription every;
  every.types = 1U << static_cast<unsigned>(api::FrameKind::episode);
  every.episode_hz = 0;
  (void)sink.join(4, every, b);
  EXPECT_EQ(relay_target(4, sink, o),
            "/v1/agents/4/stream?types=tick,decision,episode,run,link&tick_hz=5&decision_hz=0.5&episode_hz=0");
}

}  // namespace
}  // namespace sanrl::server
