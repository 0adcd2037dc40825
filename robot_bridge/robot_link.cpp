#include "robot_bridge/robot_link.hpp"

#include <algorithm>
#include <deque>
#include <future>
#include <map>
#include <string>
#include <thread>

#include <boost/asio.hpp>
#include <boost/asio/experimental/awaitable_operators.hpp>
#include <boost/beast.hpp>
#include <boost/url/parse.hpp>

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {
namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using json = nlohmann::json;

double wall_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

const char* to_string(GoalState s) {
  switch (s) {
    case GoalState::sent: return "sent";
    case GoalState::accepted: return "accepted";
    case GoalState::canceling: return "canceling";
    case GoalState::finished: return "finished";
    case GoalState::failed: return "failed";
    case GoalState::lost: return "lost";
  }
  return "?";
}

const char* to_string(GoalKind k) {
  switch (k) {
    case GoalKind::action: return "action";
    case GoalKind::actionlib: return "actionlib";
    case GoalKind::service: return "service";
    case GoalKind::topic: return "topic";
  }
  return "?";
}

const char* to_string(LinkState s) {
  switch (s) {
    case LinkState::connecting: return "connecting";
    case LinkState::connected: return "connected";
    case LinkState::disconnected: return "disconnected";
    case LinkState::closed: return "closed";
  }
  return "?";
}

agent::Result<WsEndpoint> parse_ws_url(std::string_view text) {
  auto url = boost::urls::parse_uri(text);
  if (!url) return agent::Error{"", "not a URL (expected ws://HOST:PORT)"};
  if (url->scheme() == "wss") return agent::Error{"", "wss:// is not supported; use ws:// (a TLS proxy in front of rosbridge)"};
  if (url->scheme() != "ws") return agent::Error{"", "expected a ws:// URL, got scheme \"" + std::string(url->scheme()) + "\""};
  if (!url->has_authority() || url->host().empty()) return agent::Error{"", "missing host"};
  if (url->has_userinfo()) return agent::Error{"", "user information in the URL is not supported"};
  if (url->has_fragment()) return agent::Error{"", "a fragment (#...) is not allowed"};
  WsEndpoint e;
  e.host = url->host_address();
  if (url->host_type() == boost::urls::host_type::ipv6) e.host = std::string(url->encoded_host_address());
  if (url->has_port()) {
    // port_number() wraps a port above 65535; read the digits themselves.
    const auto digits = url->port();
    const auto number = digits.empty() || digits.size() > 5 ? 0UL : std::stoul(std::string(digits));
    const bool in_range = number >= 1 && number <= 65535;
    if (!in_range) return agent::Error{"", "invalid port \"" + std::string(digits) + "\" (1 to 65535)"};
    e.port = std::string(url->port());
  } else {
    e.port = "80";
  }
  e.target = std::string(url->encoded_resource());
  if (e.target.empty()) e.target = "/";
  return e;
}

struct RobotLink::Impl {
  Impl(LinkSettings s, Handlers h, WsEndpoint e)
      : settings(std::move(s)), handlers(std::move(h)), endpoint(std::move(e)), retry(ioc), closer(ioc) {
    snap.sensors.resize(settings.sensors.size());
    snap.sensors_received.resize(settings.sensors.size());
    // actionlib servers keep the ids of goals they have seen: a daemon restarted must not reuse one.
    // Links made in the same millisecond (stored agents reconnecting at start-up) differ by a count.
    static std::atomic<std::uint64_t> links{0};
    tag = std::to_string(static_cast<std::uint64_t>(wall_now() * 1000)) + "_" + std::to_string(++links);
  }

  // ---- goals, under mutex ----

  // A new goal's record; the latest 256 are kept, and older ones still sent or accepted (a
  // canceling goal the robot never answers is forgotten all the same, so the map stays bounded).
  std::string add_goal(GoalKind kind, const std::string& target) {
    const std::string id = kind == GoalKind::actionlib ? "sanrl_" + tag + "_goal_" + std::to_string(++next_goal)
                           : kind == GoalKind::service ? "sanrl_module_call_" + std::to_string(++next_goal)
                                                       : "sanrl_goal_" + std::to_string(++next_goal);
    GoalProgress g;
    g.kind = kind;
    g.action = target;
    g.sent_at = g.updated_at = Clock::now();
    goals.emplace(id, std::move(g));
    goal_order.push_back(id);
    for (auto it = goal_order.begin(); goal_order.size() > 256 && it != goal_order.end();) {
      auto old = goals.find(*it);
      const bool running =
          old != goals.end() && (old->second.state == GoalState::sent || old->second.state == GoalState::accepted);
      if (running) {
        ++it;
        continue;
      }
      if (old != goals.end()) goals.erase(old);
      it = goal_order.erase(it);
    }
    return id;
  }

  // A message on cmd_vel is a command: only the newest waits to be sent, as for the zero Twist.
  [[nodiscard]] bool is_cmd_vel(const std::string& topic) const {
    return !topic.empty() && topic == settings.cmd_vel.topic;
  }
  // The topics the link advertised to publish on: cmd_vel and the settings' publishes.
  [[nodiscard]] bool may_publish(const std::string& topic) const {
    return is_cmd_vel(topic) || std::any_of(settings.publishes.begin(), settings.publishes.end(),
                                            [&](const TopicSetting& t) { return t.topic == topic; });
  }

  // What cancels a goal at the robot; empty for a service call, which nothing cancels.
  static std::string cancel_text(const std::string& id, const GoalProgress& g) {
    switch (g.kind) {
      case GoalKind::action: return cancel_action_goal_op(g.action, id).dump();
      case GoalKind::actionlib: return publish_op(g.action + "/cancel", actionlib_cancel_message(id)).dump();
      case GoalKind::service:
      case GoalKind::topic: break;
    }
    return {};
  }

  // Marks a goal canceling (or, a service call, canceled at once); returns its cancel text.
  static std::string begin_cancel(const std::string& id, GoalProgress& g) {
    if (g.kind == GoalKind::service) {
      g.state = GoalState::finished;
      g.status = GoalStatus::canceled;
      g.values = "a service call cannot be cancelled: its response is ignored";
      g.updated_at = Clock::now();
      ++g.updates;
      return {};
    }
    if (g.state != GoalState::canceling) {
      g.state = GoalState::canceling;
      ++g.updates;
    }
    return cancel_text(id, g);
  }

  // ---- called from any thread ----

  void set_status(LinkState state, std::string error) {
    LinkStatus copy;
    {
      std::lock_guard lock(mutex);
      if (status.state == state && status.error == error) return;
      status.state = state;
      status.error = std::move(error);
      if (state == LinkState::connected) ++status.connects;
      status.since = wall_now();
      copy = status;
    }
    cv.notify_all();
    if (handlers.log) {
      const std::string line = "robot link " + settings.url + ": " + to_string(state) +
                               (copy.error.empty() ? "" : " (" + copy.error + ")");
      handlers.log(state == LinkState::connected || state == LinkState::closed ? "info" : "warn", line);
    }
    if (handlers.on_status) handlers.on_status(copy);
  }

  void fault(std::string_view kind, const std::string& detail) {
    std::uint64_t n = 0;
    {
      std::lock_guard lock(mutex);
      n = ++faults[std::string(kind)];
    }
    if (handlers.on_fault) handlers.on_fault(kind, detail);
    // The first few of each kind, then one in a thousand: a flood must not flood the log.
    if (handlers.log && (n <= 10 || n % 1000 == 0))
      handlers.log("warn", "robot link " + settings.url + ": refused a frame (" + std::string(kind) + ", " +
                               std::to_string(n) + " so far): " + detail);
  }

  // ---- the link's thread ----

  // keep: the topic of a frame that must reach the robot (a module's stop message): kept for the
  // next link if this one goes down before it is surely written.
  void enqueue(std::string text, bool is_command, std::optional<Clock::time_point> from, std::string keep = {}) {
    if (!up || closing) return;  // closing: the zero Twist is already the last command
    if (is_command) {
      // Only the newest command matters: replace one still waiting (never the one being written).
      for (auto it = out.begin() + (writing ? 1 : 0); it != out.end(); ++it) {
        if (it->is_command) {
          *it = {std::move(text), true, from, std::move(keep)};
          return;
        }
      }
    }
    out.push_back({std::move(text), is_command, from, std::move(keep)});
    if (!writing) write();
  }

  // The frames waiting (or being written) that must reach the robot, kept for the next link (a
  // stop that may have reached it already is safe to send again).
  void keep_unsent() {
    std::lock_guard lock(mutex);
    for (const auto& frame : out)
      if (!frame.keep.empty()) kept[frame.keep] = frame.text;
  }

  void write() {
    writing = true;
    ws->text(true);
    ws->async_write(net::buffer(out.front().text), [this](beast::error_code ec, std::size_t) {
      writing = false;
      if (out.empty()) return;  // the link went down meanwhile
      if (ec) {
        keep_unsent();
        out.clear();
        return;  // the read side sees the failure and reconnects
      }
      auto sent = std::move(out.front());
      out.pop_front();
      if (sent.from && handlers.on_command_latency)
        handlers.on_command_latency(std::chrono::duration<double>(Clock::now() - *sent.from).count());
      if (!out.empty()) write();
      else if (closing) close_now();
    });
  }

  void close_now() {
    if (!ws || close_started) return;
    close_started = true;
    ws->async_close(websocket::close_code::going_away, [this](beast::error_code) {
      beast::error_code ignored;
      beast::get_lowest_layer(*ws).socket().close(ignored);
    });
  }

  void send_subscriptions() {
    const bool drives = !settings.cmd_vel.topic.empty();
    if (drives) enqueue(advertise_op(settings.cmd_vel.topic, settings.cmd_vel.type, "sanrl_cmd_vel").dump(), false, {});
    for (const auto& t : settings.publishes) enqueue(advertise_op(t.topic, t.type, "sanrl_" + t.topic).dump(), false, {});
    // What had to reach the robot while the link was down (a module's stop message).
    std::map<std::string, std::string> owed;
    {
      std::lock_guard lock(mutex);
      owed.swap(kept);
    }
    for (auto& [topic, text] : owed) enqueue(std::move(text), is_cmd_vel(topic), {}, topic);
    std::vector<TopicSetting> actionlib_topics;  // what the actionlib servers say
    for (const auto& a : settings.actionlib) {
      enqueue(advertise_op(a.ns + "/goal", actionlib_message_type(a.action_type, "Goal"), "sanrl_" + a.ns + "/goal").dump(),
              false, {});
      enqueue(advertise_op(a.ns + "/cancel", k_goal_id_type, "sanrl_" + a.ns + "/cancel").dump(), false, {});
      actionlib_topics.push_back({a.ns + "/status", std::string(k_goal_status_array_type)});
      actionlib_topics.push_back({a.ns + "/feedback", actionlib_message_type(a.action_type, "Feedback")});
      actionlib_topics.push_back({a.ns + "/result", actionlib_message_type(a.action_type, "Result")});
    }
    std::vector<const TopicSetting*> topics;
    for (const TopicSetting* t : {&settings.odom, &settings.enemies, &settings.health})
      if (!t->topic.empty()) topics.push_back(t);
    for (const auto& t : actionlib_topics) topics.push_back(&t);
    for (const auto& s : settings.sensors)  // each topic once, however many fields of it are read
      if (std::none_of(topics.begin(), topics.end(), [&](const TopicSetting* t) { return t->topic == s.topic.topic; }))
        topics.push_back(&s.topic);
    for (const TopicSetting* t : topics) {
      // An actionlib result or status must not be throttled away: each says how a goal ended.
      const bool actionlib = std::any_of(actionlib_topics.begin(), actionlib_topics.end(),
                                         [&](const TopicSetting& a) { return a.topic == t->topic; });
      enqueue(subscribe_op(t->topic, t->type, actionlib ? 0 : settings.throttle_rate,
                           actionlib ? std::max(settings.queue_length, 10) : settings.queue_length, "sanrl_" + t->topic)
                  .dump(),
              false, {});
    }
    // Whatever the robot was doing when the link went down, it stops now: the zero Twist, and a
    // cancel of each goal lost with the link (a robot may keep a goal across a dropped socket).
    if (drives) enqueue(publish_op(settings.cmd_vel.topic, twist_message({})).dump(), true, {});
    std::vector<std::string> cancels;
    {
      std::lock_guard lock(mutex);
      for (auto& [id, g] : goals)
        if (g.state == GoalState::lost && !g.cancel_sent_after_loss) {
          g.cancel_sent_after_loss = true;
          if (auto text = cancel_text(id, g); !text.empty()) cancels.push_back(std::move(text));
        }
    }
    for (auto& text : cancels) enqueue(std::move(text), false, {});
  }

  // Cancels of every goal still active, before the link closes: nothing runs on unattended.
  void cancel_active_goals() {
    std::vector<std::string> cancels;
    {
      std::lock_guard lock(mutex);
      for (auto& [id, g] : goals)
        if (g.active() && g.state != GoalState::canceling)
          if (auto text = begin_cancel(id, g); !text.empty()) cancels.push_back(std::move(text));
    }
    cv.notify_all();
    for (auto& text : cancels) enqueue(std::move(text), false, {});
  }

  net::awaitable<void> run() {
    double backoff = settings.reconnect_min;
    while (!stopping) {
      set_status(LinkState::connecting, last_error);
      std::string error;
      try {
        // A write on the old stream must finish (with its error) before the stream is replaced.
        while (writing) {
          retry.expires_after(std::chrono::milliseconds(5));
          beast::error_code ignored;
          co_await retry.async_wait(net::redirect_error(net::use_awaitable, ignored));
        }
        if (stopping) break;
        tcp::resolver resolver(ioc);
        auto results = co_await resolver.async_resolve(endpoint.host, endpoint.port, net::use_awaitable);
        if (stopping) break;
        ws.emplace(ioc);
        close_started = false;
        auto& stream = beast::get_lowest_layer(*ws);
        stream.expires_after(std::chrono::seconds(5));
        co_await stream.async_connect(results, net::use_awaitable);
        stream.socket().set_option(tcp::no_delay(true));
        stream.expires_never();
        ws->read_message_max(16 * 1024 * 1024);
        ws->set_option(websocket::stream_base::timeout::suggested(beast::role_type::client));
        const std::string host = endpoint.host + ":" + endpoint.port;
        co_await ws->async_handshake(host, endpoint.target, net::use_awaitable);
        if (stopping) break;
        up = true;
        {
          std::lock_guard lock(mutex);
          last_stamp.reset();
        }
        send_subscriptions();
        set_status(LinkState::connected, "");
        backoff = settings.reconnect_min;
        beast::flat_buffer buffer;
        for (;;) {
          co_await ws->async_read(buffer, net::use_awaitable);
          if (!ws->got_text()) fault("malformed_frame", "a binary frame (only JSON text is understood)");
          else {
            try {
              incoming(beast::buffers_to_string(buffer.data()));
            } catch (const std::exception& e) {  // a value of an unexpected type deep in a frame
              fault("bad_message", e.what());
            }
          }
          buffer.consume(buffer.size());
        }
      } catch (const boost::system::system_error& e) {
        error = e.code() == websocket::error::closed ? "closed by the robot" : e.code().message();
      }
      lost(error);
      if (stopping) break;
      last_error = error;
      set_status(LinkState::disconnected, error);
      retry.expires_after(seconds(backoff));
      beast::error_code ec;
      co_await retry.async_wait(net::redirect_error(net::use_awaitable, ec));
      backoff = std::min(backoff * 2, settings.reconnect_max);
    }
    closer.cancel();
    set_status(LinkState::closed, "");
    // Done: the zero Twist went out before the read side ended. Whatever Beast still has
    // pending (a handshake's 30 s timer after an interrupted handshake) must not hold up
    // the thread's join, so the context stops here and abandons it.
    ioc.stop();
  }

  // The link went down: nothing it knew still holds.
  void lost(const std::string& error) {
    up = false;
    keep_unsent();
    // The frame being written stays until its handler runs (it holds the buffer).
    out.erase(out.begin() + (writing && !out.empty() ? 1 : 0), out.end());
    if (ws) {
      beast::error_code ignored;
      beast::get_lowest_layer(*ws).socket().close(ignored);
    }
    std::map<std::string, std::promise<agent::Result<json>>> calls;
    {
      std::lock_guard lock(mutex);
      for (auto& [id, g] : goals)
        if (g.active()) {
          g.state = GoalState::lost;
          g.values = "the robot link went down: " + error;
          g.updated_at = Clock::now();
          ++g.updates;
        }
      snap.odom.reset();
      snap.enemies.clear();
      snap.health.reset();
      std::fill(snap.sensors.begin(), snap.sensors.end(), std::nullopt);
      calls.swap(pending);
    }
    cv.notify_all();
    for (auto& [id, p] : calls) p.set_value(agent::Error{"", "the robot link went down: " + error});
  }

  void incoming(const std::string& text) {
    auto frame = parse_frame(text);
    if (!frame) {
      fault("malformed_frame", frame.error().what());
      return;
    }
    const json& body = frame.value().body;
    const std::string& op = frame.value().op;
    if (op == "publish") {
      auto topic = body.find("topic");
      auto msg = body.find("msg");
      if (topic == body.end() || !topic->is_string()) return fault("bad_message", "publish: no string \"topic\"");
      if (msg == body.end() || !msg->is_object()) return fault("bad_message", "publish on " + topic->get<std::string>() + ": no object \"msg\"");
      const auto name = topic->get<std::string>();
      bool read = false;
      for (std::size_t i = 0; i < settings.sensors.size(); ++i) {
        const auto& s = settings.sensors[i];
        if (s.topic.topic != name) continue;
        auto reading = parse_field_reading(*msg, s.field);
        if (!reading && !s.ros1_field.empty()) reading = parse_field_reading(*msg, s.ros1_field);
        if (!reading) {
          fault("bad_message", name + ": sensor " + s.name + ": " + reading.error().what());
          continue;
        }
        std::lock_guard lock(mutex);
        snap.sensors[i] = reading.value();
        snap.sensors_received[i] = Clock::now();
        read = true;
      }
      if (read) {
        {
          std::lock_guard lock(mutex);
          ++snap.sensor_seq;
        }
        cv.notify_all();
      }
      for (const auto& a : settings.actionlib)
        if (name.size() > a.ns.size() && name.compare(0, a.ns.size(), a.ns) == 0) {
          const auto part = name.substr(a.ns.size());
          if (part == "/status" || part == "/feedback" || part == "/result") return on_actionlib(name, part, *msg);
        }
      if (name == settings.odom.topic) return on_odom(*msg);
      if (name == settings.enemies.topic) {
        auto enemies = parse_pose_array(*msg);
        if (!enemies) return fault("bad_message", name + ": " + enemies.error().what());
        std::lock_guard lock(mutex);
        snap.enemies = std::move(enemies).value();
        snap.enemies_received = Clock::now();
        return;
      }
      if (name == settings.health.topic) {
        auto health = parse_float32(*msg);
        if (!health) return fault("bad_message", name + ": " + health.error().what());
        std::lock_guard lock(mutex);
        snap.health = health.value();
        return;
      }
      return;  // a topic we did not subscribe to: nothing to do with it
    }
    if (op == "service_response") {
      const std::string id = body.contains("id") && body["id"].is_string() ? body["id"].get<std::string>() : "";
      const bool result = !body.contains("result") || body["result"] == true;
      const json values = body.contains("values") ? body["values"] : json::object();
      std::optional<std::promise<agent::Result<json>>> p;  // a call waited for
      bool unknown = false;  // reported outside the lock: fault() takes it too
      {
        std::lock_guard lock(mutex);
        if (auto it = pending.find(id); it != pending.end()) {
          p = std::move(it->second);
          pending.erase(it);
        } else if (auto g = goals.find(id); g != goals.end() && g->second.kind == GoalKind::service) {
          // A module's call: its response ends it (one cancelled meanwhile stays canceled).
          auto& goal = g->second;
          if (goal.active()) {
            goal.values = values;
            goal.updated_at = Clock::now();
            ++goal.updates;
            if (!result) {
              goal.state = GoalState::failed;
            } else {
              goal.state = GoalState::finished;
              const bool refused = values.is_object() && values.contains("success") && values["success"] == false;
              goal.status = refused ? GoalStatus::aborted : GoalStatus::succeeded;
            }
          }
        } else {
          unknown = true;
        }
      }
      if (unknown) return fault("bad_message", "service_response for no pending call (id \"" + id + "\")");
      if (!p) {
        cv.notify_all();
        return;
      }
      if (!result) p->set_value(agent::Error{"", values.is_string() ? values.get<std::string>() : values.dump()});
      else p->set_value(values);
      return;
    }
    if (op == "action_feedback" || op == "action_result") {
      const std::string id = body.contains("id") && body["id"].is_string() ? body["id"].get<std::string>() : "";
      // A result must say whether it is one (result) and, if so, how it ended (status 0 to 6).
      const auto result = body.find("result");
      const auto code = body.find("status");
      const bool malformed =
          op == "action_result" &&
          ((result != body.end() && !result->is_boolean()) ||
           ((result == body.end() || *result == true) &&
            (code == body.end() || !code->is_number_integer() || *code < 0 || *code > 6)));
      std::string refused;  // faults are reported outside the lock: fault() takes it too
      {
        std::lock_guard lock(mutex);
        auto it = goals.find(id);
        if (it == goals.end() || !it->second.active()) {
          refused = op + " for no goal under way (id \"" + id + "\")";
        } else {
          auto& g = it->second;
          g.values = body.contains("values") ? body["values"] : json::object();
          g.updated_at = Clock::now();
          ++g.updates;
          if (op == "action_feedback") {
            ++g.feedbacks;
            if (g.state == GoalState::sent) g.state = GoalState::accepted;
          } else if (malformed) {
            g.state = GoalState::failed;  // what the robot did is unknown: not a success
            refused = "action_result for " + id + ": expected a boolean \"result\" and a \"status\" from 0 to 6";
          } else if (result != body.end() && *result == false) {
            g.state = GoalState::failed;
          } else {
            g.state = GoalState::finished;
            g.status = static_cast<GoalStatus>(code->get<int>());
          }
        }
      }
      cv.notify_all();
      if (!refused.empty()) fault("bad_message", refused);
      return;
    }
    if (op == "status") {
      if (handlers.log)
        handlers.log("warn", "robot link " + settings.url + ": rosbridge says: " + body.dump());
      return;
    }
    if (op == "fragment" || op == "png" || op == "set_level" || op == "auth")
      return fault("unsupported_op", "op \"" + op + "\" is not supported (ask rosbridge for plain JSON)");
    fault("unknown_op", "unknown op \"" + op + "\"");
  }

  // A message on an actionlib server's status, feedback or result topic. Status and feedback
  // mark a goal accepted (or canceling); only a result finishes it. Messages about goals that
  // are not ours (another client's) are ignored, as actionlib clients do.
  void on_actionlib(const std::string& topic, const std::string& part, const json& msg) {
    const auto id_of = [](const json& st) -> std::optional<std::string> {
      if (!st.is_object() || !st.contains("goal_id") || !st["goal_id"].is_object()) return std::nullopt;
      const auto& id = st["goal_id"];
      if (!id.contains("id") || !id["id"].is_string()) return std::nullopt;
      return id["id"].get<std::string>();
    };
    const auto code_of = [](const json& st) -> std::optional<int> {
      if (!st.contains("status") || !st["status"].is_number_integer()) return std::nullopt;
      const auto c = st["status"].get<std::int64_t>();
      if (c < 0 || c > 9) return std::nullopt;
      return static_cast<int>(c);
    };
    std::string refused;
    bool changed = false;
    {
      std::lock_guard lock(mutex);
      if (part == "/status") {
        if (!msg.contains("status_list") || !msg["status_list"].is_array()) {
          refused = topic + ": expected an array \"status_list\"";
        } else {
          for (const auto& st : msg["status_list"]) {
            const auto id = id_of(st);
            const auto code = id ? code_of(st) : std::nullopt;
            if (!code) continue;
            auto it = goals.find(*id);
            if (it == goals.end() || !it->second.active() || it->second.kind != GoalKind::actionlib) continue;
            auto& g = it->second;
            const auto said = from_actionlib_status(*code);
            if (said == GoalStatus::accepted && g.state == GoalState::sent) {
              g.state = GoalState::accepted;
            } else if (said == GoalStatus::succeeded || said == GoalStatus::canceled || said == GoalStatus::aborted) {
              // A final status with its result lost (or never sent): the goal is over all the same.
              g.state = GoalState::finished;
              g.status = said;
            } else {
              continue;
            }
            g.updated_at = Clock::now();
            ++g.updates;
            changed = true;
          }
        }
      } else {
        const auto said = msg.find("status");
        const auto id = said != msg.end() ? id_of(*said) : std::nullopt;
        const auto code = id ? code_of(*said) : std::nullopt;
        if (!id || !code) {
          refused = topic + ": expected status.goal_id.id (a string) and status.status (0 to 9)";
        } else if (auto it = goals.find(*id); it != goals.end() && it->second.active() &&
                                              it->second.kind == GoalKind::actionlib) {
          auto& g = it->second;
          const char* key = part == "/result" ? "result" : "feedback";
          g.values = msg.contains(key) ? msg[key] : json::object();
          g.updated_at = Clock::now();
          ++g.updates;
          changed = true;
          if (part == "/feedback") {
            ++g.feedbacks;
            if (g.state == GoalState::sent) g.state = GoalState::accepted;
          } else {
            g.state = GoalState::finished;
            const auto st = from_actionlib_status(*code);
            // A result whose status is not final (a server bug): what the robot did is unknown.
            g.status = st == GoalStatus::succeeded || st == GoalStatus::canceled ? st : GoalStatus::aborted;
          }
        }
      }
    }
    if (changed) cv.notify_all();
    if (!refused.empty()) fault("bad_message", refused);
  }

  void on_odom(const json& msg) {
    auto odom = parse_odometry(msg);
    if (!odom) return fault("bad_message", settings.odom.topic + ": " + odom.error().what());
    const auto& stamp = odom.value().stamp;
    bool stale = false;
    {
      std::lock_guard lock(mutex);
      // A stamp that does not move forward is an old message (a latched or replayed one).
      stale = stamp && last_stamp && *stamp <= *last_stamp;
      if (!stale) {
        if (stamp) last_stamp = stamp;
        snap.odom = odom.value();
        snap.odom_received = Clock::now();
        ++snap.odom_seq;
      }
    }
    if (stale) return fault("stale_stamp", settings.odom.topic + ": a stamp not newer than the last one");
    cv.notify_all();
  }

  void begin_shutdown() {
    stopping = true;
    retry.cancel();
    if (up) {
      cancel_active_goals();
      if (!settings.cmd_vel.topic.empty()) {
        enqueue(publish_op(settings.cmd_vel.topic, twist_message({})).dump(), true, {});
        enqueue(unadvertise_op(settings.cmd_vel.topic, "sanrl_cmd_vel").dump(), false, {});
      }
      closing = true;
      if (!writing) close_now();
    } else if (ws) {
      beast::error_code ignored;
      beast::get_lowest_layer(*ws).socket().close(ignored);  // a connect or handshake in progress ends
    }
    // A robot that does not answer the close within a second is cut off.
    closer.expires_after(std::chrono::seconds(1));
    closer.async_wait([this](beast::error_code ec) {
      if (ec || !ws) return;
      beast::error_code ignored;
      beast::get_lowest_layer(*ws).socket().close(ignored);
    });
  }

  LinkSettings settings;
  Handlers handlers;
  WsEndpoint endpoint;
  net::io_context ioc{1};
  net::steady_timer retry, closer;
  std::thread thread;

  // The link's thread only.
  struct Out {
    std::string text;
    bool is_command = false;
    std::optional<Clock::time_point> from;
    std::string keep;
  };
  std::optional<websocket::stream<beast::tcp_stream>> ws;
  std::deque<Out> out;
  bool writing = false, closing = false, close_started = false;
  std::string last_error;

  std::atomic<bool> up{false}, stopping{false};

  // Shared, under mutex.
  mutable std::mutex mutex;
  std::condition_variable cv;
  RobotSnapshot snap;
  LinkStatus status;
  std::optional<Stamp> last_stamp;
  std::map<std::string, std::promise<agent::Result<json>>> pending;
  std::map<std::string, std::uint64_t> faults;
  std::map<std::string, GoalProgress> goals;  // by id
  std::deque<std::string> goal_order;         // oldest first, to forget all but the latest 256
  std::uint64_t next_call = 0, next_goal = 0;
  std::string tag;  // this link's, in its actionlib goal ids
  std::map<std::string, std::string> kept;  // by topic: publishes owed to the robot once the link is back
  std::uint64_t interrupts = 0;
};

RobotLink::RobotLink(LinkSettings settings, Handlers handlers) : settings_(settings) {
  auto endpoint = parse_ws_url(settings.url);
  if (!endpoint) throw std::invalid_argument("url: " + endpoint.error().what());
  impl_ = std::make_shared<Impl>(std::move(settings), std::move(handlers), std::move(endpoint).value());
  Impl* impl = impl_.get();
  net::co_spawn(impl->ioc, impl->run(), net::detached);
  impl->thread = std::thread([impl] { impl->ioc.run(); });
}

RobotLink::~RobotLink() {
  Impl* impl = impl_.get();
  net::post(impl->ioc, [impl] { impl->begin_shutdown(); });
  impl->thread.join();
}

LinkStatus RobotLink::status() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->status;
}

RobotSnapshot RobotLink::snapshot() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->snap;
}

RobotSnapshot RobotLink::wait_for_odom(std::uint64_t seq, Clock::time_point deadline) {
  std::unique_lock lock(impl_->mutex);
  const auto interrupts = impl_->interrupts;
  impl_->cv.wait_until(lock, deadline, [&] { return impl_->snap.odom_seq > seq || impl_->interrupts != interrupts; });
  return impl_->snap;
}

RobotSnapshot RobotLink::wait_for_sensors(std::uint64_t seq, Clock::time_point deadline) {
  std::unique_lock lock(impl_->mutex);
  const auto interrupts = impl_->interrupts;
  impl_->cv.wait_until(lock, deadline,
                       [&] { return impl_->snap.sensor_seq > seq || impl_->interrupts != interrupts; });
  return impl_->snap;
}

bool RobotLink::command(const sim::VelocityCommand& c, std::optional<Clock::time_point> computed_from) {
  if (!impl_->up || impl_->settings.cmd_vel.topic.empty()) return false;
  Impl* impl = impl_.get();
  std::string text = publish_op(impl->settings.cmd_vel.topic, twist_message(c)).dump();
  net::post(impl->ioc, [impl, text = std::move(text), computed_from]() mutable {
    impl->enqueue(std::move(text), true, computed_from);
  });
  return true;
}

agent::Result<json> RobotLink::call_service(const std::string& service, const json& args,
                                            std::chrono::milliseconds timeout) {
  if (!impl_->up) return agent::Error{"", "the robot link is down"};
  Impl* impl = impl_.get();
  std::future<agent::Result<json>> result;
  std::string id;
  {
    std::lock_guard lock(impl->mutex);
    id = "sanrl_call_" + std::to_string(++impl->next_call);
    auto& p = impl->pending[id];
    result = p.get_future();
  }
  std::string text = call_service_op(service, args, id).dump();
  net::post(impl->ioc, [impl, text = std::move(text)]() mutable { impl->enqueue(std::move(text), false, {}); });
  if (result.wait_for(timeout) != std::future_status::ready) {
    std::lock_guard lock(impl->mutex);
    impl->pending.erase(id);
    return agent::Error{"", service + ": no response within " + std::to_string(timeout.count()) + " ms"};
  }
  return result.get();
}

agent::Result<std::string> RobotLink::send_goal(const std::string& action, const std::string& action_type,
                                                const json& goal) {
  if (!impl_->up) return agent::Error{"", "the robot link is down"};
  Impl* impl = impl_.get();
  std::string id;
  {
    std::lock_guard lock(impl->mutex);
    id = impl->add_goal(GoalKind::action, action);
  }
  std::string text = send_action_goal_op(action, action_type, goal, id, true).dump();
  net::post(impl->ioc, [impl, text = std::move(text)]() mutable { impl->enqueue(std::move(text), false, {}); });
  return id;
}

agent::Result<std::string> RobotLink::send_actionlib_goal(const std::string& ns, const json& goal) {
  const auto& servers = impl_->settings.actionlib;
  if (std::none_of(servers.begin(), servers.end(), [&](const ActionlibServer& a) { return a.ns == ns; }))
    return agent::Error{"", "no actionlib server \"" + ns + "\" in the link's settings"};
  if (!impl_->up) return agent::Error{"", "the robot link is down"};
  Impl* impl = impl_.get();
  std::string id;
  {
    std::lock_guard lock(impl->mutex);
    id = impl->add_goal(GoalKind::actionlib, ns);
  }
  std::string text = publish_op(ns + "/goal", actionlib_goal_message(id, goal)).dump();
  net::post(impl->ioc, [impl, text = std::move(text)]() mutable { impl->enqueue(std::move(text), false, {}); });
  return id;
}

agent::Result<std::string> RobotLink::start_service_call(const std::string& service, const json& args) {
  if (!impl_->up) return agent::Error{"", "the robot link is down"};
  Impl* impl = impl_.get();
  std::string id;
  {
    std::lock_guard lock(impl->mutex);
    id = impl->add_goal(GoalKind::service, service);
  }
  std::string text = call_service_op(service, args, id).dump();
  net::post(impl->ioc, [impl, text = std::move(text)]() mutable { impl->enqueue(std::move(text), false, {}); });
  return id;
}

bool RobotLink::publish(const std::string& topic, const json& msg) {
  if (!impl_->may_publish(topic) || !impl_->up) return false;
  Impl* impl = impl_.get();
  std::string text = publish_op(topic, msg).dump();
  const bool is_command = impl->is_cmd_vel(topic);
  net::post(impl->ioc, [impl, text = std::move(text), is_command]() mutable { impl->enqueue(std::move(text), is_command, {}); });
  return true;
}

bool RobotLink::cancel_goal(const std::string& id) {
  if (!impl_->up) return false;
  Impl* impl = impl_.get();
  std::string text;
  {
    std::lock_guard lock(impl->mutex);
    auto it = impl->goals.find(id);
    if (it == impl->goals.end() || !it->second.active()) return false;
    text = Impl::begin_cancel(id, it->second);
  }
  impl->cv.notify_all();
  if (!text.empty())
    net::post(impl->ioc, [impl, text = std::move(text)]() mutable { impl->enqueue(std::move(text), false, {}); });
  return true;
}

void RobotLink::publish_or_keep(const std::string& topic, const json& msg) {
  if (!impl_->may_publish(topic)) return;
  Impl* impl = impl_.get();
  const bool is_command = impl->is_cmd_vel(topic);
  // Decided on the link's thread, where the link goes down and comes back: sent, or kept.
  net::post(impl->ioc, [impl, topic, text = publish_op(topic, msg).dump(), is_command]() mutable {
    if (impl->up && !impl->closing) {
      impl->enqueue(std::move(text), is_command, {}, topic);
    } else {
      std::lock_guard lock(impl->mutex);
      impl->kept[topic] = std::move(text);
    }
  });
}

std::optional<GoalProgress> RobotLink::goal(const std::string& id) const {
  std::lock_guard lock(impl_->mutex);
  auto it = impl_->goals.find(id);
  if (it == impl_->goals.end()) return std::nullopt;
  return it->second;
}

std::optional<GoalProgress> RobotLink::wait_for_goal(const std::string& id, std::size_t seen_updates,
                                                     Clock::time_point deadline) {
  std::unique_lock lock(impl_->mutex);
  const auto interrupts = impl_->interrupts;
  impl_->cv.wait_until(lock, deadline, [&] {
    auto it = impl_->goals.find(id);
    return it == impl_->goals.end() || it->second.updates > seen_updates || impl_->interrupts != interrupts;
  });
  auto it = impl_->goals.find(id);
  if (it == impl_->goals.end()) return std::nullopt;
  return it->second;
}

void RobotLink::interrupt() {
  {
    std::lock_guard lock(impl_->mutex);
    ++impl_->interrupts;
  }
  impl_->cv.notify_all();
}

std::optional<RobotReset> reset_robot(RobotLink& link, const std::string& service, std::optional<std::uint64_t> seed,
                                      double timeout, const std::function<bool()>& cancelled) {
  for (;;) {
    if (cancelled()) return std::nullopt;
    if (link.status().state != LinkState::connected) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    RobotReset r{Clock::now(), link.snapshot().odom_seq};
    if (service.empty()) return r;
    json args = json::object();
    if (seed) args["seed"] = *seed & 0x7FFFFFFFFFFFFFFFULL;  // a ROS int64
    auto answer = link.call_service(service, args, std::chrono::milliseconds(static_cast<long>(timeout * 1000)));
    if (answer) return r;
    if (link.status().state != LinkState::connected) continue;  // went down meanwhile: wait for it
    throw std::runtime_error("reset service " + service + ": " + answer.error().message);
  }
}

}  // namespace sanrl::robot_bridge
