// Latency of a robot world that binds a network (bound_world.hpp), over loopback, with ten
// conditions bound to std_msgs/Bool topics at 50 Hz and the world looking at them every 20 ms:
//   condition → decision  from the robot publishing a changed condition to the world's tick
//                         that sees it (where the agent decides; its own compute, a few µs in
//                         sanrl_bench, is not included)
//   decision → goal       from the world starting a module to its ROS 2 action goal arriving
//                         at the robot
//   stop → cancel         from the world stopping the module to the cancel arriving at the robot
// and the bridge's CPU (the link's thread and the world's loop) over the run.
//   sanrl_bound_latency [SECONDS]
// The robot (a rosbridge server) runs in a child process, so the parent's CPU time is the
// bridge's alone; it writes when each thing happened (CLOCK_MONOTONIC, which steady_clock reads
// in both processes) to a file the parent reads at the end.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>
#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "robot_bridge/bound_world.hpp"
#include "bench/measure.hpp"
#include "robot_bridge/robot_link.hpp"
#include "robot_bridge/rosbridge_server.hpp"

namespace net = boost::asio;
using namespace sanrl::robot_bridge;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

namespace {

constexpr int k_signals = 10;
constexpr int k_rate = 50;                                  // Hz, each signal
constexpr auto k_flip = std::chrono::milliseconds(300);    // C0 changes this often
constexpr auto k_stop_after = std::chrono::milliseconds(150);

double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

// The robot: ten Bool topics at 50 Hz, /c0 flipping every 300 ms; actions /work and /rest whose
// goals run until cancelled. Each flip, goal and cancel is written down with its time.
[[noreturn]] void robot_process(int port_pipe, const std::string& events_path) {
  std::FILE* events = std::fopen(events_path.c_str(), "w");
  if (!events) std::_Exit(1);
  net::io_context ioc(1);
  RosbridgeServer server(ioc, "127.0.0.1", 0);
  for (int i = 0; i < k_signals; ++i) server.advertise("/c" + std::to_string(i), "std_msgs/Bool");
  for (const char* action : {"/work", "/rest"}) {
    RosbridgeServer::ActionHandlers h;
    h.on_goal = [events](const RosbridgeServer::GoalPtr&) {
      std::fprintf(events, "goal %.9f\n", now_s());
      std::fflush(events);
    };
    h.on_cancel = [events](const RosbridgeServer::GoalPtr& g) {
      std::fprintf(events, "cancel %.9f\n", now_s());
      std::fflush(events);
      g->finish(GoalStatus::canceled, json::object());
    };
    server.add_action(action, "bench_msgs/action/Task", std::move(h));
  }
  server.add_service("/sanrl/reset", [](const json&) -> std::pair<bool, json> { return {true, json::object()}; });
  const unsigned short port = server.port();
  if (::write(port_pipe, &port, sizeof port) != sizeof port) std::_Exit(1);
  net::steady_timer timer(ioc);
  auto next = Clock::now();
  auto flip_at = Clock::now() + std::chrono::seconds(1);
  bool c0 = false;
  std::function<void()> tick = [&] {
    next += std::chrono::microseconds(1'000'000 / k_rate);
    timer.expires_at(next);
    timer.async_wait([&](boost::system::error_code ec) {
      if (ec) return;
      if (Clock::now() >= flip_at) {
        c0 = !c0;
        flip_at += k_flip;
        std::fprintf(events, "flip %.9f %d\n", now_s(), c0 ? 1 : 0);
        std::fflush(events);
      }
      for (int i = 0; i < k_signals; ++i) server.publish("/c" + std::to_string(i), {{"data", i == 0 ? c0 : i % 2 == 0}});
      tick();
    });
  };
  tick();
  ioc.run();
  std::_Exit(0);
}

using sanrl::bench::cpu_seconds;
using sanrl::bench::percentile;

void print(const char* what, const std::vector<double>& v) {
  std::printf("%-22s %5zu samples  p50 %7.2f ms  p99 %7.2f ms  max %7.2f ms\n", what, v.size(), percentile(v, 0.5) * 1e3,
              percentile(v, 0.99) * 1e3, percentile(v, 1.0) * 1e3);
}

}  // namespace

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 30.0;
  if (!(seconds > 0 && seconds <= 3600)) {
    std::fprintf(stderr, "sanrl_bound_latency: SECONDS must be between 0 and 3600\n");
    return 2;
  }
  char events_path[] = "/tmp/sanrl_bound_latency_XXXXXX";
  const int events_fd = ::mkstemp(events_path);
  if (events_fd < 0) return 1;
  ::close(events_fd);
  int fds[2];
  if (::pipe(fds) != 0) return 1;
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(fds[0]);
    robot_process(fds[1], events_path);
  }
  ::close(fds[1]);
  unsigned short port = 0;
  if (::read(fds[0], &port, sizeof port) != sizeof port) return 1;
  ::close(fds[0]);

  json network = {{"name", "bench"}, {"conditions", json::array()},
                  {"modules", {{{"name", "Work"}, {"pre", {"C0"}}, {"add", {"C1"}}},
                               {{"name", "Rest"}, {"pre", json::array()}, {"add", {"C0"}}}}},
                  {"goals", {{{"name", "work"}, {"literal", "C1"}}}}};
  json conditions = json::array();
  for (int i = 0; i < k_signals; ++i) {
    const auto name = "C" + std::to_string(i);
    network["conditions"].push_back(name);
    conditions.push_back({{"name", name}, {"topic", "/c" + std::to_string(i)}, {"type", "std_msgs/Bool"}, {"max_age", 1.0}});
  }
  const json doc = {{"kind", "robot"}, {"url", "ws://127.0.0.1:" + std::to_string(port)}, {"clock", ""},
                    {"tick", 1.0 / k_rate}, {"horizon", 10000}, {"conditions", conditions},
                    {"modules", {{{"name", "Work"}, {"action", "/work"}, {"action_type", "bench_msgs/action/Task"}},
                                 {{"name", "Rest"}, {"action", "/rest"}, {"action_type", "bench_msgs/action/Task"}}}}};
  auto net = sanrl::agent::network_from_json(network);
  if (!net) {
    std::fprintf(stderr, "network: %s\n", net.error().what().c_str());
    return 1;
  }
  auto settings = parse_bound_robot_world(doc, "world", &net.value());
  if (!settings) {
    std::fprintf(stderr, "world: %s\n", settings.error().what().c_str());
    return 1;
  }

  std::vector<double> seen, started, stopped;  // when the parent saw a flip, started a goal, stopped it
  std::vector<int> seen_value;                 // what it saw
  double cpu = 0, wall = 0;
  std::size_t ticks = 0;
  {
    RobotLink link(settings.value().link, {});
    BoundRobotWorld world(link, settings.value(), [] { return false; });
    while (link.status().state != LinkState::connected) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    world.reset(1);
    bool last = world.condition(0);
    std::optional<Clock::time_point> stop_at;
    const double cpu0 = cpu_seconds();
    const auto t0 = Clock::now();
    while (Clock::now() - t0 < std::chrono::duration<double>(seconds)) {
      world.tick();
      ++ticks;
      if (world.condition(0) != last) {
        last = world.condition(0);
        seen.push_back(now_s());
        seen_value.push_back(last ? 1 : 0);
        if (stop_at) {  // a stop due in the same look comes first, so each goal has its own cancel
          stopped.push_back(now_s());
          world.stop();
          stop_at.reset();
        }
        started.push_back(now_s());
        world.start(last ? 0 : 1);  // the decision: Work once C0 holds, else Rest
        stop_at = Clock::now() + k_stop_after;
      } else if (stop_at && Clock::now() >= *stop_at) {
        stopped.push_back(now_s());
        world.stop();
        stop_at.reset();
      }
    }
    if (stop_at) {  // the last goal is stopped too, so every goal has its stop
      stopped.push_back(now_s());
      world.stop();
    }
    wall = std::chrono::duration<double>(Clock::now() - t0).count();
    cpu = cpu_seconds() - cpu0;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last cancels land
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);

  std::vector<double> flips, goals, cancels;
  std::vector<int> flip_value;
  std::ifstream in(events_path);
  std::string kind;
  double t = 0;
  while (in >> kind >> t) {
    if (kind == "flip") {
      int v = 0;
      in >> v;
      flips.push_back(t);
      flip_value.push_back(v);
    } else {
      (kind == "goal" ? goals : cancels).push_back(t);
    }
  }
  std::remove(events_path);

  // Each change the world saw, from the flip that set the value it saw (the latest such before
  // it); a flip undone before the world looked is never seen, and counted as missed.
  std::vector<double> to_decision;
  std::size_t matched = 0;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    const auto it = std::upper_bound(flips.begin(), flips.end(), seen[i]);
    for (auto k = static_cast<std::ptrdiff_t>(it - flips.begin()) - 1; k >= 0; --k)
      if (flip_value[static_cast<std::size_t>(k)] == seen_value[i]) {
        to_decision.push_back(seen[i] - flips[static_cast<std::size_t>(k)]);
        ++matched;
        break;
      }
  }
  std::size_t flips_in_run = 0;
  for (double f : flips)
    if (!seen.empty() && f <= seen.back()) ++flips_in_run;
  std::vector<double> to_goal, to_cancel;
  // The reset's goals: none; each start sends one goal, each stop one cancel, in order.
  for (std::size_t i = 0; i < std::min(started.size(), goals.size()); ++i) to_goal.push_back(goals[i] - started[i]);
  for (std::size_t i = 0; i < std::min(stopped.size(), cancels.size()); ++i) to_cancel.push_back(cancels[i] - stopped[i]);

  std::printf("%d Bool signals at %d Hz, the world looking every %.0f ms, %.0f s, loopback\n", k_signals, k_rate,
              1000.0 / k_rate, seconds);
  print("condition -> decision", to_decision);
  print("decision -> goal", to_goal);
  print("stop -> cancel", to_cancel);
  std::printf("%-22s %zu goals for %zu starts, %zu cancels for %zu stops, %zu of %zu flips seen, %zu ticks\n", "counts",
              goals.size(), started.size(), cancels.size(), stopped.size(), matched, flips_in_run, ticks);
  std::printf("%-22s %.1f %% of a core (%.3f s CPU over %.1f s)\n", "bridge CPU", 100 * cpu / wall, cpu, wall);
  return goals.size() == started.size() && cancels.size() == stopped.size() ? 0 : 1;
}
