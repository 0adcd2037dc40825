#include "robot_bridge/simbot.hpp"

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <optional>

#include <boost/asio.hpp>
#include <boost/program_options.hpp>

#include "agent/network.hpp"
#include "common/flags.hpp"
#include "common/read_file.hpp"
#include "common/usage_error.hpp"
#include "common/version.hpp"
#include "robot_bridge/robot_names.hpp"
#include "robot_bridge/rosbridge.hpp"
#include "robot_bridge/rosbridge_server.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {
namespace net = boost::asio;
namespace po = boost::program_options;
using Clock = std::chrono::steady_clock;

constexpr const char* k_usage = R"(sanrl-simbot: a world served as a robot over rosbridge v2

Usage: sanrl-simbot [--map NAME|FILE] [options]
       sanrl-simbot --domain NAME | --world FILE --network NAME|FILE [--time-scale K] [options]

With --map (the default, map "paper"), the navigation world: it publishes /odom
(nav_msgs/Odometry), /sanrl/enemies (geometry_msgs/PoseArray: the enemies within the robot's
sensor range, in the odometry frame) and /sanrl/health (std_msgs/Float32) every tick, and
drives the robot from /cmd_vel (geometry_msgs/Twist), in real time.

With --domain (a built-in symbolic world: office, jobs) or --world (a symbolic world file, with
the network it is written for), a symbolic world: every tick it publishes each condition C on
/sanrl/conditions/C (std_msgs/Bool), each quantity Q on /sanrl/quantities/Q
(std_msgs/Float64) and its time on /clock (rosgraph_msgs/Clock); each module M is the ROS 2
action /sanrl/modules/M (sanrl_msgs/action/RunModule, an empty goal), which runs for the
module's duration with feedback {elapsed} and then succeeds (status 4, result {success: true})
with the module's success rate, or is aborted (6). One module runs at a time: a goal for
another aborts the running one; a cancel, or its client going, cancels it (5). Events change
the condition topics. --time-scale K runs the world K times faster than real time.

Service /sanrl/reset (args {} or {"seed": N}) starts a new episode (the map's start, or the
world's initial state and events seeded by N).

Options)";

void log_line(const std::string& message) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  char stamp[32];
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);
  std::fprintf(stderr, "%s.%03dZ sanrl-simbot %s\n", stamp, static_cast<int>(ms), message.c_str());
}

Stamp wall_stamp() {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  return {ns / 1'000'000'000, static_cast<std::uint32_t>(ns % 1'000'000'000)};
}

// /sanrl/reset's args: {} (or none) leaves seed as it is, {"seed": N} sets it; why not, otherwise.
std::optional<std::string> read_reset_seed(const json& args, std::uint64_t& seed) {
  if (!args.is_object() && !args.is_array() && !args.is_null()) return "args: expected an object";
  if (args.is_object() && args.contains("seed")) {
    if (!args["seed"].is_number_unsigned()) return "args.seed: expected a non-negative integer";
    seed = args["seed"].get<std::uint64_t>();
  }
  return std::nullopt;
}

struct Options {
  std::string address = "127.0.0.1";
  unsigned short port = 9090;
  std::string map = "paper";
  std::string domain, world, network;  // a symbolic world instead of the map
  double time_scale = 1;    // symbolic worlds: simulated seconds per real second
  double rate = 0;          // Hz; 0: one tick of the map
  double cmd_timeout = 1;   // s without /cmd_vel before the robot stops (0: never)
  std::string stamps = "ros2";
  bool verbose = false;
};

// The world, ticked by a timer: each tick integrates the last /cmd_vel and publishes
// what the robot senses.
class Simbot {
 public:
  Simbot(net::io_context& ioc, const Options& o, sim::Map map)
      : world_(std::move(map)),
        server_(ioc, o.address, o.port, o.verbose ? RosbridgeServer::Logger(log_line) : RosbridgeServer::Logger{}),
        timer_(ioc),
        period_(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(world_.map().tick))),
        cmd_timeout_(o.cmd_timeout),
        style_(o.stamps == "ros1" ? StampStyle::ros1 : StampStyle::ros2) {
    server_.advertise("/odom", "nav_msgs/Odometry");
    server_.advertise("/sanrl/enemies", "geometry_msgs/PoseArray");
    server_.advertise("/sanrl/health", "std_msgs/Float32");
    server_.subscribe("/cmd_vel", "geometry_msgs/Twist", [this](const json& msg) {
      auto twist = parse_twist(msg);
      if (!twist) {
        log_line("/cmd_vel: ignored a message of the wrong shape: " + twist.error().what());
        return;
      }
      command_ = twist.value();
      last_command_ = Clock::now();
    });
    server_.add_service("/sanrl/reset", [this](const json& args) -> std::pair<bool, json> {
      std::uint64_t seed = episode_;
      if (auto bad = read_reset_seed(args, seed)) return {false, *bad};
      world_.reset(seed);
      command_ = {};
      ++episode_;
      publish();  // the new pose at once, so the client need not wait a tick
      log_line("reset: episode " + std::to_string(episode_) + " (seed " + std::to_string(seed) + ")");
      return {true, json{{"success", true}, {"message", "episode " + std::to_string(episode_)}}};
    });
    world_.reset(0);
    next_ = Clock::now();
    schedule();
  }

  unsigned short port() const { return server_.port(); }

 private:
  void schedule() {
    next_ += period_;
    timer_.expires_at(next_);
    timer_.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      if (Clock::now() - next_ > 10 * period_) next_ = Clock::now();  // fell behind (suspended): do not race
      step();
      schedule();
    });
  }

  void step() {
    if (cmd_timeout_ > 0 && std::chrono::duration<double>(Clock::now() - last_command_).count() > cmd_timeout_)
      command_ = {};  // a base controller's watchdog: no fresh command, no motion
    applied_ = world_.episode_over() ? sim::VelocityCommand{} : command_;
    world_.drive(applied_);
    world_.tick();
    publish();
  }

  void publish() {
    const Stamp stamp = wall_stamp();
    ++seq_;
    server_.publish("/odom", odometry_message(world_.pose(), applied_, stamp, style_, seq_));
    std::vector<sim::Vec2> seen;
    for (const auto& e : world_.percept().enemies) seen.push_back(e);
    server_.publish("/sanrl/enemies", pose_array_message(seen, stamp, style_, seq_));
    server_.publish("/sanrl/health", float32_message(world_.health()));
  }

  sim::NavigationWorld world_;
  RosbridgeServer server_;
  net::steady_timer timer_;
  Clock::duration period_;
  Clock::time_point next_;
  double cmd_timeout_;
  StampStyle style_;
  sim::VelocityCommand command_, applied_;
  Clock::time_point last_command_{};
  std::uint64_t episode_ = 0;
  std::uint32_t seq_ = 0;
};

// A symbolic world, ticked by a timer (every tick / time_scale real seconds): each tick the
// running module advances, events fire, and every condition, quantity and the clock are
// published (robot_names.hpp). Its episode never ends by itself: the bridge keeps the episode's
// clock and the goals' rewards, as with the navigation world's robot.
class SymbolicBot {
 public:
  SymbolicBot(net::io_context& ioc, const Options& o, sim::SymbolicDomain domain)
      : world_(live(std::move(domain))),
        server_(ioc, o.address, o.port, o.verbose ? RosbridgeServer::Logger(log_line) : RosbridgeServer::Logger{}),
        timer_(ioc),
        period_(std::chrono::duration_cast<Clock::duration>(
            std::chrono::duration<double>(world_.domain().tick / o.time_scale))),
        verbose_(o.verbose) {
    const auto& net = world_.domain().network;
    for (const auto& c : net.conditions) server_.advertise(condition_topic(c), std::string(k_bool_type));
    for (const auto& q : world_.domain().quantities) server_.advertise(quantity_topic(q.name), std::string(k_float64_type));
    server_.advertise("/clock", std::string(k_clock_type));
    for (std::size_t m = 0; m < net.modules.size(); ++m) {
      RosbridgeServer::ActionHandlers handlers;
      handlers.on_goal = [this, m](const RosbridgeServer::GoalPtr& goal) { on_goal(m, goal); };
      handlers.on_cancel = [this](const RosbridgeServer::GoalPtr& goal) { on_cancel(goal); };
      server_.add_action(module_action(net.modules[m].name), std::string(k_run_module_type), std::move(handlers));
    }
    server_.add_service("/sanrl/reset", [this](const json& args) -> std::pair<bool, json> {
      std::uint64_t seed = episode_;
      if (auto bad = read_reset_seed(args, seed)) return {false, *bad};
      end_goal(GoalStatus::aborted, "the episode was reset");
      world_.reset(seed);
      ++episode_;
      publish();
      log_line("reset: episode " + std::to_string(episode_) + " (seed " + std::to_string(seed) + ")");
      return {true, json{{"success", true}, {"message", "episode " + std::to_string(episode_)}}};
    });
    next_ = Clock::now();
    schedule();
  }

  unsigned short port() const { return server_.port(); }

 private:
  // The world as a robot lives it: no horizon of its own (1e15 ticks, the most a world counts:
  // 158,000 years at 200 ticks a second).
  static sim::SymbolicDomain live(sim::SymbolicDomain d) {
    d.horizon = d.tick * 1e15;
    d.until = sim::Until::horizon;
    return d;
  }

  void schedule() {
    next_ += period_;
    timer_.expires_at(next_);
    timer_.async_wait([this](boost::system::error_code ec) {
      if (ec) return;
      if (Clock::now() - next_ > 10 * period_) next_ = Clock::now();  // fell behind (suspended): do not race
      step();
      schedule();
    });
  }

  void step() {
    world_.tick();
    if (goal_) {
      if (world_.halted()) {
        const auto end = world_.last_end();
        const bool ok = end == sim::ModuleEnd::succeeded;
        end_goal(ok ? GoalStatus::succeeded : GoalStatus::aborted, sim::to_string(end));
      } else {
        goal_->feedback(json{{"elapsed", world_.running_for()}});
      }
    }
    publish();
  }

  void on_goal(std::size_t m, const RosbridgeServer::GoalPtr& goal) {
    const auto& name = world_.domain().network.modules[m].name;
    if (!goal->args().empty())
      return goal->refuse("args: the goal of " + std::string(k_run_module_type) + " has no fields, got " +
                          goal->args().dump());
    // A new goal of the module already running (a decision forced by an event) continues its
    // run, as in the world; one of another module stops it.
    const bool same = goal_ && goal_module_ == m;
    end_goal(GoalStatus::aborted, "preempted by a goal of " + name, !same);
    world_.start(m);
    goal_ = goal;
    goal_module_ = m;
    if (verbose_) log_line("goal " + goal->id() + ": " + name);
    goal->feedback(json{{"elapsed", world_.running_for()}});  // accepted
  }

  void on_cancel(const RosbridgeServer::GoalPtr& goal) {
    if (goal != goal_) {
      goal->finish(GoalStatus::canceled, result(false, "canceled"));
      return;
    }
    world_.stop();
    end_goal(GoalStatus::canceled, "canceled");
  }

  // The running goal, if any, ends with status; its module stops (stop_module) unless it ended.
  void end_goal(GoalStatus status, const std::string& message, bool stop_module = true) {
    if (!goal_) return;
    auto goal = std::move(goal_);
    goal_.reset();
    if (stop_module && !world_.halted()) world_.stop();
    if (verbose_)
      log_line("goal " + goal->id() + ": " + world_.domain().network.modules[goal_module_].name + " " +
               to_string(status) + " (" + message + ")");
    goal->finish(status, result(status == GoalStatus::succeeded, message));
  }

  static json result(bool success, const std::string& message) {
    return json{{"success", success}, {"message", message}};
  }

  void publish() {
    const auto& net = world_.domain().network;
    for (std::size_t c = 0; c < net.conditions.size(); ++c)
      server_.publish(condition_topic(net.conditions[c]), json{{"data", world_.condition(c)}});
    const auto& quantities = world_.domain().quantities;
    for (std::size_t q = 0; q < quantities.size(); ++q)
      server_.publish(quantity_topic(quantities[q].name), json{{"data", world_.sensor(q)}});
    // Rounded, not truncated: 32.4 s is 32 s 400000000 ns, not 399999999.
    const double t = world_.time();
    auto sec = static_cast<std::int64_t>(std::floor(t));
    auto nanosec = std::llround((t - static_cast<double>(sec)) * 1e9);
    if (nanosec >= 1'000'000'000) {
      ++sec;
      nanosec = 0;
    }
    server_.publish("/clock",
                    json{{"clock", stamp_json({sec, static_cast<std::uint32_t>(nanosec)}, StampStyle::ros2)}});
  }

  sim::SymbolicWorld world_;
  RosbridgeServer server_;
  net::steady_timer timer_;
  Clock::duration period_;
  Clock::time_point next_;
  bool verbose_;
  RosbridgeServer::GoalPtr goal_;
  std::size_t goal_module_ = 0;
  std::uint64_t episode_ = 0;
};

// --domain, or --world with --network: the symbolic world, its names checked as ROS names.
sim::SymbolicDomain load_symbolic(const Options& o, bool builtin_domain) {
  std::optional<sim::SymbolicDomain> domain;
  if (builtin_domain) {
    domain = sim::builtin_symbolic_domain(o.domain);
    if (!domain) {
      std::string names;
      for (const auto& n : sim::builtin_symbolic_names()) names += (names.empty() ? "" : ", ") + n;
      throw UsageError("--domain: unknown domain \"" + o.domain + "\" (built in: " + names + ")");
    }
  } else {
    const auto builtin = sim::builtin_network_json(o.network);
    const auto symbolic = sim::builtin_symbolic_network(o.network);
    const bool is_file = (builtin.empty() && symbolic.empty()) || std::filesystem::exists(o.network);
    auto network = agent::parse_network(is_file ? read_option_file("--network", o.network)
                                                : std::string(builtin.empty() ? symbolic : builtin));
    if (!network) throw UsageError("--network: " + o.network + ": " + network.error().what());
    auto parsed = sim::parse_symbolic_domain(read_option_file("--world", o.world), network.value());
    if (!parsed) throw UsageError("--world: " + o.world + ": " + parsed.error().what());
    domain = std::move(parsed).value();
  }
  const auto& net = domain->network;
  auto check = [&](const std::string& option, const std::string& what, const std::string& name) {
    if (auto problem = ros_name_problem(name); !problem.empty())
      throw UsageError(option + ": " + what + " \"" + name + "\" cannot be served as a ROS name: " + problem);
  };
  const std::string network_option = builtin_domain ? "--domain" : "--network";
  for (const auto& c : net.conditions) check(network_option, "condition", c);
  for (const auto& m : net.modules) check(network_option, "module", m.name);
  for (const auto& q : domain->quantities) check(builtin_domain ? "--domain" : "--world", "quantity", q.name);
  // A tick is a timer's period: at most an hour of real time (a longer one would overflow it).
  const double period = domain->tick / o.time_scale;
  if (!(period <= 3600))
    throw UsageError("--time-scale: a tick of " + std::to_string(domain->tick) + " s at " +
                     std::to_string(o.time_scale) + "x is " + std::to_string(period) +
                     " s of real time; at most 3600 s");
  return std::move(*domain);
}

}  // namespace

int run_simbot(int argc, char** argv) {
  Options o;
  po::options_description desc(k_usage);
  desc.add_options()("help,h", "print this help")("version", "print the version")(
      "address", po::value(&o.address)->default_value(o.address), "address to listen on")(
      "port", po::value(&o.port)->default_value(o.port), "port to listen on (0: any free port, printed)")(
      "map", po::value(&o.map)->default_value(o.map), "built-in map name or map JSON file")(
      "domain", po::value(&o.domain), "a built-in symbolic world served instead of a map: office, jobs")(
      "world", po::value(&o.world), "a symbolic world file served instead of a map (with --network)")(
      "network", po::value(&o.network), "the network --world is written for: a built-in name or a network file")(
      "time-scale", po::value(&o.time_scale)->default_value(o.time_scale),
      "symbolic worlds: run K times faster than real time (0.01 to 1000)")(
      "rate", po::value(&o.rate)->default_value(o.rate), "ticks (and odometry messages) per second; 0: the map's tick")(
      "cmd-timeout", po::value(&o.cmd_timeout)->default_value(o.cmd_timeout),
      "seconds without /cmd_vel before the robot stops; 0: never")(
      "stamps", po::value(&o.stamps)->default_value(o.stamps), "header stamps: ros2 (sec, nanosec) or ros1 (secs, nsecs)")(
      "verbose", po::bool_switch(&o.verbose), "log every connection and subscription");
  try {
    po::variables_map vm;
    po::store(parse_flags(std::vector<std::string>(argv + 1, argv + argc), desc), vm);
    if (vm.count("help")) {
      std::cout << desc << "\n";
      return 0;
    }
    if (vm.count("version")) {
      std::cout << "sanrl-simbot " << k_version << "\n";
      return 0;
    }
    po::notify(vm);
    // Written so that NaN fails them too.
    if (!(o.rate >= 0 && o.rate <= 1000)) throw UsageError("--rate: must be between 0 and 1000");
    if (!(o.cmd_timeout >= 0 && o.cmd_timeout <= 3600)) throw UsageError("--cmd-timeout: must be between 0 and 3600");
    if (o.stamps != "ros1" && o.stamps != "ros2") throw UsageError("--stamps: expected ros1 or ros2");
    const bool symbolic = vm.count("domain") || vm.count("world");
    if (vm.count("domain") && vm.count("world")) throw UsageError("--world: cannot be combined with --domain");
    if (vm.count("network") && !vm.count("world")) throw UsageError("--network: only with --world");
    if (vm.count("world") && !vm.count("network"))
      throw UsageError("--world: needs --network, the network the world is written for");
    if (symbolic && !vm["map"].defaulted())
      throw UsageError(std::string(vm.count("domain") ? "--domain" : "--world") + ": cannot be combined with --map");
    if (!(o.time_scale >= 0.01 && o.time_scale <= 1000)) throw UsageError("--time-scale: must be between 0.01 and 1000");
    if (!symbolic && !vm["time-scale"].defaulted()) throw UsageError("--time-scale: only with --domain or --world");
    if (symbolic && !vm["rate"].defaulted()) throw UsageError("--rate: only with --map (a symbolic world ticks as it says)");
    boost::system::error_code bad_address;
    (void)net::ip::make_address(o.address, bad_address);
    if (bad_address) throw UsageError("--address: invalid address \"" + o.address + "\"");
    net::io_context ioc(1);
    std::optional<Simbot> served_map;
    std::optional<SymbolicBot> served_world;
    std::string what;
    try {
      if (symbolic) {
        const bool builtin_domain = vm.count("domain") > 0;
        auto domain = load_symbolic(o, builtin_domain);
        what = (builtin_domain ? "domain \"" + o.domain : "world \"" + o.world) + "\"";
        served_world.emplace(ioc, o, std::move(domain));
      } else {
        sim::Map map = sim::load_map(o.map);
        if (o.rate > 0) map.tick = 1.0 / o.rate;
        map.time_limit = 1e9;  // the bridge keeps the episode's clock; the robot just lives on
        what = "map \"" + o.map + "\"";
        served_map.emplace(ioc, o, std::move(map));
      }
    } catch (const boost::system::system_error& e) {  // the address is not this machine's, the port is taken
      throw std::runtime_error("cannot listen on " + o.address + ":" + std::to_string(o.port) + ": " +
                               e.code().message());
    }
    const unsigned short port = served_map ? served_map->port() : served_world->port();
    net::signal_set signals(ioc, SIGINT, SIGTERM);
    signals.async_wait([&](boost::system::error_code, int) { ioc.stop(); });
    log_line("serving " + what + " as a rosbridge v2 robot on ws://" + o.address + ":" + std::to_string(port));
    ioc.run();
    log_line("stopped");
    return 0;
  } catch (const po::error& e) {
    std::cerr << "sanrl-simbot: " << e.what() << "\n";
    return k_exit_usage;
  } catch (const UsageError& e) {
    std::cerr << "sanrl-simbot: " << e.what() << "\n";
    return k_exit_usage;
  } catch (const std::exception& e) {
    std::cerr << "sanrl-simbot: " << e.what() << "\n";
    return k_exit_failure;
  }
}

}  // namespace sanrl::robot_bridge
