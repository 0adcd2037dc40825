#pragma once
// A rosbridge v2 server over Beast WebSocket: what rosbridge_server offers a robot's
// non-ROS clients, for sanrl-simbot, the bridge's fault tests and its benchmark. Topics
// the server publishes reach the clients subscribed to them, honouring each subscription's
// throttle_rate and queue_length as rosbridge does; topics clients publish reach the
// server's handlers and the other subscribed clients; services answer call_service.
// Everything runs on the io_context given (one thread).
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <boost/asio.hpp>

#include <nlohmann/json.hpp>

namespace sanrl::robot_bridge {

class RosbridgeServer {
 public:
  using json = nlohmann::json;
  using TopicHandler = std::function<void(const nlohmann::json& msg)>;
  // Returns {result, values}: values is the response object, or an error text when false.
  using ServiceHandler = std::function<std::pair<bool, nlohmann::json>(const nlohmann::json& args)>;
  using Logger = std::function<void(const std::string&)>;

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

  // Publishes msg on topic (serialized once) to every client subscribed.
  void publish(const std::string& topic, const nlohmann::json& msg);
  // Sends text as is to every client (fault tests: malformed frames).
  void send_raw(const std::string& text);
  // Drops every connection at once, as a crashed robot would (fault tests).
  void drop_clients();
  [[nodiscard]] std::size_t clients() const;
  // Messages received on topic from clients so far.
  [[nodiscard]] std::size_t received(const std::string& topic) const;

 private:
  class Session;
  struct Impl;
  friend class Session;

  std::shared_ptr<Impl> impl_;
  unsigned short port_ = 0;
};

// "nav_msgs/Odometry" and ROS 2's "nav_msgs/msg/Odometry" name the same type.
bool same_ros_type(const std::string& a, const std::string& b);

}  // namespace sanrl::robot_bridge
