#pragma once
// A rosbridge v2 server over Beast WebSocket: what rosbridge_server offers a robot's
// non-ROS clients, for sanrl-simbot, the bridge's fault tests and its benchmark. Topics
// the server publishes reach the clients subscribed to them, honouring each subscription's
// throttle_rate and queue_length as rosbridge does; topics clients publish reach the
// server's handlers and the other subscribed clients; services answer call_service; actions
// take goals (send_action_goal, cancel_action_goal) and answer with action_feedback and one
// action_result, as rosbridge 2.x does. Everything runs on the io_context given (one thread).
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <boost/asio.hpp>

#include <nlohmann/json.hpp>

#include "robot_bridge/rosbridge.hpp"

namespace sanrl::robot_bridge {

// A goal a client sent to one of the server's actions, answered through it on the server's
// thread: feedback (sent only if the client asked for it) while it runs, then one result.
// Anything after the result, or after the client has gone, is dropped.
class ActionGoal {
 public:
  using Send = std::function<void(const nlohmann::json& op)>;
  ActionGoal(std::string action, std::string id, nlohmann::json args, bool feedback, Send send)
      : action_(std::move(action)), id_(std::move(id)), args_(std::move(args)), feedback_(feedback),
        send_(std::move(send)) {}

  [[nodiscard]] const std::string& action() const { return action_; }
  [[nodiscard]] const std::string& id() const { return id_; }
  [[nodiscard]] const nlohmann::json& args() const { return args_; }
  [[nodiscard]] bool done() const { return done_; }
  [[nodiscard]] bool cancel_requested() const { return cancel_requested_; }

  void feedback(const nlohmann::json& values);
  // The final status (succeeded, canceled or aborted) with the action's result message.
  void finish(GoalStatus status, const nlohmann::json& values);
  // The goal could not be run at all (result false): why, as rosbridge says it.
  void refuse(const std::string& why);

 private:
  friend class RosbridgeServer;
  std::string action_, id_;
  nlohmann::json args_;
  bool feedback_ = false, done_ = false, cancel_requested_ = false;
  Send send_;
};

class RosbridgeServer {
 public:
  using json = nlohmann::json;
  using TopicHandler = std::function<void(const nlohmann::json& msg)>;
  // Returns {result, values}: values is the response object, or an error text when false.
  using ServiceHandler = std::function<std::pair<bool, nlohmann::json>(const nlohmann::json& args)>;
  using Logger = std::function<void(const std::string&)>;
  using GoalPtr = std::shared_ptr<ActionGoal>;
  struct ActionHandlers {
    std::function<void(const GoalPtr&)> on_goal;  // a new goal: finish it now or keep it
    // A goal not yet done is to be cancelled: the client asked (cancel_action_goal), or the
    // client went away (a robot that lost its bridge stops what it does). Finish it canceled.
    std::function<void(const GoalPtr&)> on_cancel;
  };

  RosbridgeServer(boost::asio::io_context& ioc, const std::string& address, unsigned short port, Logger log = {});
  ~RosbridgeServer();
  RosbridgeServer(const RosbridgeServer&) = delete;
  RosbridgeServer& operator=(const RosbridgeServer&) = delete;

  // Port actually bound (0 asks the system for one).
  [[nodiscard]] unsigned short port() const { return port_; }

  // A topic the server publishes, with its type (clients subscribing with another type are refused).
  void advertise(const std::string& topic, const std::string& type);
  // A topic the server listens to; handler gets each message clients publish there.
  void subscribe(const std::string& topic, const std::string& type, TopicHandler handler);
  void add_service(const std::string& name, ServiceHandler handler);
  // An action (its type in either spelling: sanrl_msgs/action/RunModule or sanrl_msgs/RunModule).
  void add_action(const std::string& name, const std::string& type, ActionHandlers handlers);

  // Publishes msg on topic (serialized once) to every client subscribed.
  void publish(const std::string& topic, const nlohmann::json& msg);
  // Sends text as is to every client (fault tests: malformed frames).
  void send_raw(const std::string& text);
  // Drops every connection at once, as a crashed robot would (fault tests).
  void drop_clients();
  [[nodiscard]] std::size_t clients() const;
  // Messages received on topic from clients so far.
  [[nodiscard]] std::size_t received(const std::string& topic) const;
  // Goals sent to action so far, and cancels asked of it.
  [[nodiscard]] std::size_t goals(const std::string& action) const;
  [[nodiscard]] std::size_t cancels(const std::string& action) const;

 private:
  class Session;
  struct Impl;
  friend class Session;

  std::shared_ptr<Impl> impl_;
  unsigned short port_ = 0;
};


}  // namespace sanrl::robot_bridge
