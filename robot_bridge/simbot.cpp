#include "robot_bridge/simbot.hpp"

#include <chrono>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <optional>

#include <boost/asio.hpp>
#include <boost/program_options.hpp>

#include "common/usage_error.hpp"
#include "common/flags.hpp"
#include "common/version.hpp"
#include "robot_bridge/rosbridge.hpp"
#include "robot_bridge/rosbridge_server.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"

namespace sanrl::robot_bridge {

using nlohmann::json;
namespace {
namespace net = boost::asio;
namespace po = boost::program_options;
using Clock = std::chrono::steady_clock;

constexpr const char* k_usage = R"(sanrl-simbot: the navigation world served as a robot over rosbridge v2

Usage: sanrl-simbot [options]

Publishes /odom (nav_msgs/Odometry), /sanrl/enemies (geometry_msgs/PoseArray: the enemies
within the robot's sensor range, in the odometry frame) and /sanrl/health (std_msgs/Float32)
every tick, and drives the robot from /cmd_vel (geometry_msgs/Twist), in real time.
Service /sanrl/reset (args {} or {"seed": N}) starts a new episode at the map's start.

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

struct Options {
  std::string address = "127.0.0.1";
  unsigned short port = 9090;
  std::string map = "paper";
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
      : ioc_(ioc),
        world_(std::move(map)),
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
      if (!args.is_object() && !args.is_array() && !args.is_null()) return {false, "args: expected an object"};
      if (args.is_object() && args.contains("seed")) {
        if (!args["seed"].is_number_unsigned()) return {false, "args.seed: expected a non-negative integer"};
        seed = args["seed"].get<std::uint64_t>();
      }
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

  net::io_context& ioc_;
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

}  // namespace

int run_simbot(int argc, char** argv) {
  Options o;
  po::options_description desc(k_usage);
  desc.add_options()("help,h", "print this help")("version", "print the version")(
      "address", po::value(&o.address)->default_value(o.address), "address to listen on")(
      "port", po::value(&o.port)->default_value(o.port), "port to listen on (0: any free port, printed)")(
      "map", po::value(&o.map)->default_value(o.map), "built-in map name or map JSON file")(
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
    boost::system::error_code bad_address;
    (void)net::ip::make_address(o.address, bad_address);
    if (bad_address) throw UsageError("--address: invalid address \"" + o.address + "\"");
    sim::Map map = sim::load_map(o.map);
    if (o.rate > 0) map.tick = 1.0 / o.rate;
    map.time_limit = 1e9;  // the bridge keeps the episode's clock; the robot just lives on

    net::io_context ioc(1);
    std::optional<Simbot> served;
    try {
      served.emplace(ioc, o, std::move(map));
    } catch (const boost::system::system_error& e) {  // the address is not this machine's, the port is taken
      throw std::runtime_error("cannot listen on " + o.address + ":" + std::to_string(o.port) + ": " +
                               e.code().message());
    }
    Simbot& bot = *served;
    net::signal_set signals(ioc, SIGINT, SIGTERM);
    signals.async_wait([&](boost::system::error_code, int) { ioc.stop(); });
    log_line("serving map \"" + o.map + "\" as a rosbridge v2 robot on ws://" + o.address + ":" +
             std::to_string(bot.port()));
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
