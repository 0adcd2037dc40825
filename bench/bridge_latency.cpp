// Bridge latency: from an /odom message arriving at the bridge to the /cmd_vel it leads to
// leaving it (written to the socket), over loopback, at 60 Hz odometry with 15 other
// topics publishing alongside; and the bridge's CPU use.
//   sanrl_bridge_latency [SECONDS_PER_CASE]
// The robot (a rosbridge server) runs in a child process, so the parent's CPU time is the
// bridge's alone. Cases:
//   quiet       only the bridge's three topics
//   alongside   15 more topics at 60 Hz, streamed to a second client (a dashboard)
//   same-socket the 15 topics also written to the bridge's own connection, which has to
//               read past them (rosbridge would not send them; the worst case)
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast.hpp>

#include "bench/measure.hpp"
#include "robot_bridge/robot_link.hpp"
#include "robot_bridge/robot_world.hpp"
#include "robot_bridge/rosbridge.hpp"
#include "robot_bridge/rosbridge_server.hpp"
#include "sim/map.hpp"

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using namespace sanrl::robot_bridge;
using Clock = std::chrono::steady_clock;

namespace {

using nlohmann::json;

constexpr int k_rate = 60;
constexpr int k_other_topics = 15;

Stamp wall_stamp() {
  const auto ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  return {ns / 1'000'000'000, static_cast<std::uint32_t>(ns % 1'000'000'000)};
}

// A laser scan of 360 ranges, as a typical extra topic (about 4 KB of JSON).
nlohmann::json scan_message(std::uint32_t seq) {
  std::vector<double> ranges(360);
  for (std::size_t i = 0; i < ranges.size(); ++i) ranges[i] = 3.0 + 0.001 * static_cast<double>((i + seq) % 1000);
  return {{"header", {{"stamp", stamp_json(wall_stamp(), StampStyle::ros2)}, {"frame_id", "laser"}}},
          {"angle_min", -3.14159}, {"angle_max", 3.14159}, {"angle_increment", 0.01745}, {"range_min", 0.1},
          {"range_max", 30.0}, {"ranges", ranges}};
}

// The robot: /odom, enemies, health and 15 scans at 60 Hz; a dashboard client may subscribe
// to the scans; same_socket also writes them raw to every client.
[[noreturn]] void robot_process(int port_pipe, bool others, bool same_socket) {
  net::io_context ioc(1);
  RosbridgeServer server(ioc, "127.0.0.1", 0);
  server.advertise("/odom", "nav_msgs/Odometry");
  server.advertise("/sanrl/enemies", "geometry_msgs/PoseArray");
  server.advertise("/sanrl/health", "std_msgs/Float32");
  for (int i = 0; i < k_other_topics; ++i) server.advertise("/scan" + std::to_string(i), "sensor_msgs/LaserScan");
  server.subscribe("/cmd_vel", "geometry_msgs/Twist", [](const nlohmann::json&) {});
  server.add_service("/sanrl/reset", [](const nlohmann::json&) -> std::pair<bool, nlohmann::json> {
    return {true, {{"success", true}}};
  });
  const unsigned short port = server.port();
  if (::write(port_pipe, &port, sizeof port) != sizeof port) std::_Exit(1);
  net::steady_timer timer(ioc);
  auto next = Clock::now();
  std::uint32_t seq = 0;
  std::function<void()> tick = [&] {
    next += std::chrono::microseconds(1'000'000 / k_rate);
    timer.expires_at(next);
    timer.async_wait([&](boost::system::error_code ec) {
      if (ec) return;
      const Stamp stamp = wall_stamp();
      ++seq;
      server.publish("/odom", odometry_message({}, {}, stamp, StampStyle::ros2, seq));
      server.publish("/sanrl/enemies", pose_array_message({}, stamp, StampStyle::ros2, seq));
      server.publish("/sanrl/health", float32_message(1.0));
      if (others) {
        const auto scan = scan_message(seq);
        for (int i = 0; i < k_other_topics; ++i) {
          const std::string topic = "/scan" + std::to_string(i);
          server.publish(topic, scan);
          if (same_socket) server.send_raw(publish_op(topic, scan).dump());
        }
      }
      tick();
    });
  };
  tick();
  ioc.run();
  std::_Exit(0);
}

// A second client of the robot, subscribed to the 15 scans (reads and drops them), in its
// own process so that its CPU time is not counted as the bridge's.
void dashboard(unsigned short port, double seconds, std::size_t& frames) {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  ws.handshake("127.0.0.1", "/");
  for (int i = 0; i < k_other_topics; ++i)
    ws.write(net::buffer(subscribe_op("/scan" + std::to_string(i), "sensor_msgs/LaserScan", 0, 1).dump()));
  beast::flat_buffer buffer;
  const auto t0 = Clock::now();
  while (Clock::now() - t0 < std::chrono::duration<double>(seconds)) {
    beast::error_code ec;
    beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(1));
    ws.read(buffer, ec);
    if (ec) break;
    ++frames;
    buffer.consume(buffer.size());
  }
}

using sanrl::bench::cpu_seconds;
using sanrl::bench::percentile;

void run_case(const char* name, bool others, bool same_socket, double seconds) {
  int fds[2];
  if (::pipe(fds) != 0) return;
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(fds[0]);
    robot_process(fds[1], others, same_socket);
  }
  ::close(fds[1]);
  unsigned short port = 0;
  if (::read(fds[0], &port, sizeof port) != sizeof port) return;
  ::close(fds[0]);

  int dash_fds[2] = {-1, -1};
  pid_t dash = -1;
  if (others) {
    if (::pipe(dash_fds) != 0) return;
    dash = ::fork();
    if (dash == 0) {
      ::close(dash_fds[0]);
      std::size_t frames = 0;
      dashboard(port, seconds + 0.5, frames);
      if (::write(dash_fds[1], &frames, sizeof frames) != sizeof frames) std::_Exit(1);
      std::_Exit(0);
    }
    ::close(dash_fds[1]);
  }

  std::mutex mutex;
  std::vector<double> latencies;
  RobotWorldSettings s;
  s.link.url = "ws://127.0.0.1:" + std::to_string(port);
  s.control_rate = k_rate;  // one command per odometry message
  RobotLink::Handlers h;
  h.on_command_latency = [&](double v) {
    std::lock_guard lock(mutex);
    latencies.push_back(v);
  };
  std::size_t refused = 0;
  h.on_fault = [&](std::string_view, const std::string&) { ++refused; };
  {
    RobotLink link(s.link, h);
    sanrl::sim::Map task = *sanrl::sim::builtin_map("paper");
    task.time_limit = 1e9;
    RobotWorld world(link, s, task, 8.0, [] { return false; });
    while (link.status().state != LinkState::connected) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    world.reset(1);
    world.start(0);  // GoToTarget: the robot stands at the start, so every tick commands it
    {
      std::lock_guard lock(mutex);
      latencies.clear();
    }
    const double cpu0 = cpu_seconds();
    const auto t0 = Clock::now();
    std::size_t ticks = 0;
    while (Clock::now() - t0 < std::chrono::duration<double>(seconds)) {
      world.tick();
      ++ticks;
    }
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu = cpu_seconds() - cpu0;
    std::lock_guard lock(mutex);
    std::printf("%-12s commands %6zu (%5.1f/s)  latency p50 %7.1f us  p99 %7.1f us  max %8.1f us  bridge CPU %5.1f %% of a core%s\n",
                name, latencies.size(), static_cast<double>(latencies.size()) / wall, percentile(latencies, 0.5) * 1e6,
                percentile(latencies, 0.99) * 1e6, percentile(latencies, 1.0) * 1e6, 100 * cpu / wall,
                refused ? "  (frames refused!)" : "");
    (void)ticks;
  }
  std::size_t dashboard_frames = 0;
  if (others) {
    if (::read(dash_fds[0], &dashboard_frames, sizeof dashboard_frames) != sizeof dashboard_frames) dashboard_frames = 0;
    ::close(dash_fds[0]);
    ::waitpid(dash, nullptr, 0);
  }
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  if (others)
    std::printf("%-12s dashboard client received %zu scan messages (%.0f/s)\n", "", dashboard_frames,
                static_cast<double>(dashboard_frames) / seconds);
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  std::printf("odometry at %d Hz, control at %d Hz, %g s per case, loopback\n", k_rate, k_rate, seconds);
  run_case("quiet", false, false, seconds);
  run_case("alongside", true, false, seconds);
  run_case("same-socket", true, true, seconds);
  return 0;
}
