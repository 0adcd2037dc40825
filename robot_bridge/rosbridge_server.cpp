#include "robot_bridge/rosbridge_server.hpp"

#include <algorithm>
#include <chrono>
#include <deque>

#include <boost/beast.hpp>

#include "robot_bridge/rosbridge.hpp"

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {
namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

// Per client: topic messages past this many waiting are dropped, oldest first (replies never
// are); a client that lets this many bytes pile up is disconnected.
constexpr std::size_t k_write_queue_limit = 1024;
constexpr std::size_t k_write_queue_bytes = 64 * 1024 * 1024;
const char* const k_operations =
    "['advertise', 'unadvertise', 'publish', 'subscribe', 'unsubscribe', 'call_service', 'send_action_goal', "
    "'cancel_action_goal']";


}  // namespace


void ActionGoal::feedback(const json& values) {
  if (done_ || !feedback_) return;
  send_(action_feedback_op(action_, id_, values));
}

void ActionGoal::finish(GoalStatus status, const json& values) {
  if (done_) return;
  done_ = true;
  send_(action_result_op(action_, id_, values, status, true));
}

void ActionGoal::refuse(const std::string& why) {
  if (done_) return;
  done_ = true;
  send_(action_result_op(action_, id_, why, GoalStatus::unknown, false));
}

struct RosbridgeServer::Impl : std::enable_shared_from_this<RosbridgeServer::Impl> {
  struct Topic {
    std::string type;
    TopicHandler handler;  // the server listens to it
    std::size_t received = 0;
  };
  struct Action {
    std::string type;
    ActionHandlers handlers;
    std::size_t goals = 0, cancels = 0;
  };

  Impl(net::io_context& c, Logger l) : ioc(c), acceptor(c), log(std::move(l)) {}

  void say(const std::string& line) const {
    if (log) log(line);
  }
  void accept();
  void deliver(const std::string& topic, const std::shared_ptr<const std::string>& frame);

  net::io_context& ioc;
  tcp::acceptor acceptor;
  Logger log;
  std::map<std::string, Topic> topics;
  std::map<std::string, ServiceHandler> services;
  std::map<std::string, Action> actions;
  std::vector<std::weak_ptr<Session>> sessions;
  std::size_t next_client = 1;
  bool stopped = false;
};

class RosbridgeServer::Session : public std::enable_shared_from_this<Session> {
 public:
  // Sessions keep the server's state alive: their last handlers may run after the server goes.
  Session(tcp::socket socket, std::shared_ptr<Impl> server, std::size_t id)
      : ws_(std::move(socket)), owner_(std::move(server)), server_(*owner_), id_(id) {}

  void run() {
    ws_.read_message_max(16 * 1024 * 1024);
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.async_accept([self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->accepted_ = true;
      self->server_.say("[Client " + std::to_string(self->id_) + "] connected");
      self->read();
    });
  }

  // A topic message for this client, if subscribed: through its throttle and queue.
  void deliver(const std::string& topic, const std::shared_ptr<const std::string>& frame) {
    auto it = subscriptions_.find(topic);
    if (it == subscriptions_.end()) return;
    Subscription& s = *it->second;
    const auto now = Clock::now();
    if (s.queue_length == 0) {
      // rosbridge's throttle handler: the latest message only, at most every throttle_rate ms.
      if (s.throttle.count() == 0 || now - s.last_sent >= s.throttle) {
        s.last_sent = now;
        send(frame, true);
      }
      return;
    }
    // rosbridge's queue handler: up to queue_length waiting (oldest dropped), sent one per throttle_rate.
    s.pending.push_back(frame);
    while (s.pending.size() > static_cast<std::size_t>(s.queue_length)) s.pending.pop_front();
    pump(it->second);
  }

  // A frame for this client. A topic message (droppable) may be dropped for a newer one when the
  // client reads slowly, as rosbridge's queues do; a reply (service response, action feedback
  // and result, status) never is, since its client waits for it.
  void send(std::shared_ptr<const std::string> frame, bool droppable) {
    // Nothing before the WebSocket handshake is done: a write then would corrupt its answer.
    if (closed_ || !accepted_) return;
    if (droppable && queue_.size() >= k_write_queue_limit) {
      auto oldest = std::find_if(queue_.begin() + (writing_ ? 1 : 0), queue_.end(),
                                 [](const Outgoing& o) { return o.droppable; });
      if (oldest != queue_.end()) {
        queued_bytes_ -= oldest->frame->size();
        queue_.erase(oldest);
      }
    }
    queued_bytes_ += frame->size();
    queue_.push_back({std::move(frame), droppable});
    if (queued_bytes_ > k_write_queue_bytes) {
      server_.say("[Client " + std::to_string(id_) + "] disconnected: more than " +
                  std::to_string(k_write_queue_bytes) + " bytes waiting to be sent");
      drop();
      return;
    }
    if (!writing_) write();
  }

  void send(const json& op) { send(std::make_shared<const std::string>(op.dump()), false); }

  void drop() {
    closed_ = true;
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws_).socket().close(ignored);
  }

 private:
  struct Subscription {
    explicit Subscription(net::any_io_executor ex) : timer(ex) {}
    std::map<std::string, std::pair<int, int>> ids;  // subscribe id -> (throttle_rate, queue_length)
    std::chrono::milliseconds throttle{0};
    int queue_length = 0;
    Clock::time_point last_sent{};
    std::deque<std::shared_ptr<const std::string>> pending;
    net::steady_timer timer;
    bool timer_armed = false;

    // Several subscribers of one client share a subscription: the fastest rate, the longest queue.
    void merge() {
      int t = -1, q = 0;
      for (const auto& [id, v] : ids) {
        t = t < 0 ? v.first : std::min(t, v.first);
        q = std::max(q, v.second);
      }
      throttle = std::chrono::milliseconds(std::max(t, 0));
      queue_length = q;
    }
  };

  void pump(const std::shared_ptr<Subscription>& s) {
    if (s->pending.empty() || s->timer_armed) return;
    const auto now = Clock::now();
    if (now - s->last_sent >= s->throttle) {
      s->last_sent = now;
      send(s->pending.front(), true);
      s->pending.pop_front();
      if (s->pending.empty()) return;
    }
    s->timer_armed = true;
    s->timer.expires_at(s->last_sent + s->throttle);
    s->timer.async_wait([self = shared_from_this(), s](beast::error_code ec) {
      s->timer_armed = false;
      if (!ec && !self->closed_) self->pump(s);
    });
  }

  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->close_down();
        return;
      }
      const std::string text = beast::buffers_to_string(self->buffer_.data());
      self->buffer_.consume(self->buffer_.size());
      self->incoming(text);
      self->read();
    });
  }

  void close_down() {
    closed_ = true;
    for (auto& [topic, s] : subscriptions_) s->timer.cancel();
    subscriptions_.clear();
    // Its goals are cancelled: nobody is left to stop them (their results go nowhere).
    auto goals = std::move(goals_);
    goals_.clear();
    if (!server_.stopped)
      for (auto& [key, goal] : goals) cancel(goal);
    server_.say("[Client " + std::to_string(id_) + "] disconnected");
  }

  void error(const std::string& message, const std::string& id) {
    server_.say("[Client " + std::to_string(id_) + "]" + (id.empty() ? "" : " [id: " + id + "]") + " " + message);
    send(status_op("error", message, id));
  }

  static std::string string_field(const json& op, const char* key) {
    auto it = op.find(key);
    return it != op.end() && it->is_string() ? it->get<std::string>() : std::string{};
  }

  static int int_field(const json& op, const char* key) {
    auto it = op.find(key);
    if (it == op.end() || !it->is_number()) return 0;
    const double v = it->get<double>();
    return v > 0 && v < 1e9 ? static_cast<int>(v) : 0;
  }

  void incoming(const std::string& text) {
    if (closed_ || server_.stopped) return;  // the server may be gone: its handlers with it
    auto frame = parse_frame(text);
    if (!frame) {
      error("Received a message without an op: " + frame.error().what(), "");
      return;
    }
    const json& op = frame.value().body;
    const std::string id = op.contains("id") && op["id"].is_string() ? op["id"].get<std::string>() : std::string{};
    const std::string& name = frame.value().op;
    const std::string topic = string_field(op, "topic");
    if (name == "advertise" || name == "subscribe" || name == "publish" || name == "unsubscribe" ||
        name == "unadvertise") {
      if (topic.empty()) {
        error(name + ": Expected a string \"topic\"", id);
        return;
      }
    }
    if (name == "advertise") {
      const std::string type = string_field(op, "type");
      if (type.empty()) return error("advertise: Expected a string \"type\"", id);
      auto& t = server_.topics[topic];
      if (t.type.empty()) t.type = type;
      else if (!same_ros_type(t.type, type))
        return error("advertise: Topic " + topic + " already established with type " + t.type + ", not " + type, id);
      advertised_.insert_or_assign(topic, type);
    } else if (name == "unadvertise") {
      advertised_.erase(topic);
    } else if (name == "publish") {
      auto msg = op.find("msg");
      if (msg == op.end() || !msg->is_object()) return error("publish: Expected an object \"msg\"", id);
      // rosbridge registers a publisher on a first publish without advertise.
      if (!advertised_.contains(topic)) advertised_.insert_or_assign(topic, server_.topics[topic].type);
      auto& t = server_.topics[topic];
      ++t.received;
      if (t.handler) t.handler(*msg);
      server_.deliver(topic, std::make_shared<const std::string>(publish_op(topic, *msg).dump()));
    } else if (name == "subscribe") {
      const std::string type = string_field(op, "type");
      auto known = server_.topics.find(topic);
      if (!type.empty() && known != server_.topics.end() && !known->second.type.empty() &&
          !same_ros_type(known->second.type, type))
        return error("subscribe: Topic " + topic + " has type " + known->second.type + ", not " + type, id);
      auto& s = subscriptions_[topic];
      if (!s) s = std::make_shared<Subscription>(ws_.get_executor());
      s->ids[id] = {int_field(op, "throttle_rate"), int_field(op, "queue_length")};
      s->merge();
      server_.say("[Client " + std::to_string(id_) + "] Subscribed to " + topic);
    } else if (name == "unsubscribe") {
      auto it = subscriptions_.find(topic);
      if (it == subscriptions_.end()) return;
      // No id: every subscriber of the topic (rosbridge's behaviour).
      if (id.empty()) it->second->ids.clear();
      else it->second->ids.erase(id);
      if (it->second->ids.empty()) {
        it->second->timer.cancel();
        subscriptions_.erase(it);
      } else {
        it->second->merge();
      }
    } else if (name == "call_service") {
      const std::string service = string_field(op, "service");
      if (service.empty()) return error("call_service: Expected a string \"service\"", id);
      auto handler = server_.services.find(service);
      if (handler == server_.services.end()) {
        send(service_response_op(service, id, "Service " + service + " does not exist", false));
        return;
      }
      const json args = op.contains("args") ? op["args"] : json::object();
      auto [ok, values] = handler->second(args);
      send(service_response_op(service, id, std::move(values), ok));
    } else if (name == "send_action_goal") {
      send_action_goal(op, id);
    } else if (name == "cancel_action_goal") {
      const std::string action = string_field(op, "action");
      if (action.empty()) return error("cancel_action_goal: Expected a string \"action\"", id);
      if (auto a = server_.actions.find(action); a != server_.actions.end()) ++a->second.cancels;
      auto g = goals_.find({action, id});
      if (g == goals_.end()) return;  // finished (or never sent): nothing left to cancel
      auto goal = g->second;
      goals_.erase(g);
      cancel(goal);
    } else {
      error("Unknown operation: " + name + ".  Allowed operations: " + k_operations, id);
    }
  }

  void send_action_goal(const json& op, const std::string& id) {
    const std::string action = string_field(op, "action");
    if (action.empty()) return error("send_action_goal: Expected a string \"action\"", id);
    if (op.contains("id") && !op["id"].is_string()) return error("send_action_goal: Expected a string \"id\"", "");
    if (op.contains("action_type") && !op["action_type"].is_string())
      return error("send_action_goal: Expected a string \"action_type\"", id);
    const std::string type = string_field(op, "action_type");
    auto f = op.find("feedback");
    const bool feedback = f != op.end() && f->is_boolean() && f->get<bool>();
    auto goal = std::make_shared<ActionGoal>(action, id, op.contains("args") ? op["args"] : json::object(), feedback,
                                             [weak = weak_from_this()](const json& frame) {
                                               if (auto self = weak.lock()) self->send(frame);
                                             });
    auto it = server_.actions.find(action);
    if (it == server_.actions.end()) return goal->refuse("Action " + action + " does not exist");
    ++it->second.goals;
    if (!type.empty() && !same_ros_type(type, it->second.type))
      return goal->refuse("Action " + action + " has type " + it->second.type + ", not " + type);
    if (!goal->args().is_object()) return goal->refuse("args: expected an object (the goal message)");
    std::erase_if(goals_, [](const auto& kv) { return kv.second->done(); });
    // Not a result: that id's one result belongs to the goal running under it.
    if (goals_.contains({action, id}))
      return error("send_action_goal: a goal of " + action + " with id " + id + " is running", id);
    goals_[{action, id}] = goal;
    if (it->second.handlers.on_goal) it->second.handlers.on_goal(goal);
  }

  void cancel(const std::shared_ptr<ActionGoal>& goal) {
    if (goal->done()) return;
    goal->cancel_requested_ = true;
    auto a = server_.actions.find(goal->action());
    if (a != server_.actions.end() && a->second.handlers.on_cancel) a->second.handlers.on_cancel(goal);
  }

  void write() {
    writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(*queue_.front().frame), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      self->writing_ = false;
      self->queued_bytes_ -= self->queue_.front().frame->size();
      self->queue_.pop_front();
      if (ec) {
        self->closed_ = true;
        self->queue_.clear();
        self->queued_bytes_ = 0;
        return;
      }
      if (!self->queue_.empty() && !self->closed_) self->write();
    });
  }

  websocket::stream<beast::tcp_stream> ws_;
  std::shared_ptr<Impl> owner_;
  Impl& server_;
  std::size_t id_;
  beast::flat_buffer buffer_;
  struct Outgoing {
    std::shared_ptr<const std::string> frame;
    bool droppable;
  };
  std::deque<Outgoing> queue_;
  std::size_t queued_bytes_ = 0;
  bool writing_ = false, closed_ = false, accepted_ = false;
  std::map<std::string, std::shared_ptr<Subscription>> subscriptions_;
  std::map<std::string, std::string> advertised_;
  std::map<std::pair<std::string, std::string>, std::shared_ptr<ActionGoal>> goals_;  // (action, id), not yet done
};

void RosbridgeServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
    if (self->stopped) return;
    if (!ec) {
      beast::error_code ignored;
      socket.set_option(tcp::no_delay(true), ignored);
      auto s = std::make_shared<Session>(std::move(socket), self, self->next_client++);
      std::erase_if(self->sessions, [](const auto& w) { return w.expired(); });
      self->sessions.push_back(s);
      s->run();
    }
    self->accept();
  });
}

void RosbridgeServer::Impl::deliver(const std::string& topic, const std::shared_ptr<const std::string>& frame) {
  for (auto& w : sessions)
    if (auto s = w.lock()) s->deliver(topic, frame);
}

RosbridgeServer::RosbridgeServer(net::io_context& ioc, const std::string& address, unsigned short port, Logger log)
    : impl_(std::make_shared<Impl>(ioc, std::move(log))) {
  const tcp::endpoint endpoint(net::ip::make_address(address), port);
  impl_->acceptor.open(endpoint.protocol());
  impl_->acceptor.set_option(net::socket_base::reuse_address(true));
  impl_->acceptor.bind(endpoint);
  impl_->acceptor.listen();
  port_ = impl_->acceptor.local_endpoint().port();
  impl_->accept();
}

RosbridgeServer::~RosbridgeServer() {
  impl_->stopped = true;
  beast::error_code ignored;
  impl_->acceptor.close(ignored);
  drop_clients();
}

void RosbridgeServer::advertise(const std::string& topic, const std::string& type) { impl_->topics[topic].type = type; }

void RosbridgeServer::subscribe(const std::string& topic, const std::string& type, TopicHandler handler) {
  auto& t = impl_->topics[topic];
  t.type = type;
  t.handler = std::move(handler);
}

void RosbridgeServer::add_service(const std::string& name, ServiceHandler handler) {
  impl_->services[name] = std::move(handler);
}

void RosbridgeServer::publish(const std::string& topic, const json& msg) {
  impl_->deliver(topic, std::make_shared<const std::string>(publish_op(topic, msg).dump()));
}

void RosbridgeServer::send_raw(const std::string& text) {
  auto frame = std::make_shared<const std::string>(text);
  for (auto& w : impl_->sessions)
    if (auto s = w.lock()) s->send(frame, false);
}

void RosbridgeServer::drop_clients() {
  for (auto& w : impl_->sessions)
    if (auto s = w.lock()) s->drop();
  impl_->sessions.clear();
}

std::size_t RosbridgeServer::clients() const {
  std::size_t n = 0;
  for (const auto& w : impl_->sessions) n += w.expired() ? 0U : 1U;
  return n;
}

void RosbridgeServer::add_action(const std::string& name, const std::string& type, ActionHandlers handlers) {
  auto& a = impl_->actions[name];
  a.type = type;
  a.handlers = std::move(handlers);
}

std::size_t RosbridgeServer::goals(const std::string& action) const {
  auto it = impl_->actions.find(action);
  return it == impl_->actions.end() ? 0 : it->second.goals;
}

std::size_t RosbridgeServer::cancels(const std::string& action) const {
  auto it = impl_->actions.find(action);
  return it == impl_->actions.end() ? 0 : it->second.cancels;
}

std::size_t RosbridgeServer::received(const std::string& topic) const {
  auto it = impl_->topics.find(topic);
  return it == impl_->topics.end() ? 0 : it->second.received;
}

}  // namespace sanrl::robot_bridge
