#include "cli/commands.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <memory>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spreading.hpp"
#include "cli/version.hpp"

namespace sanrl::cli {
namespace po = boost::program_options;
using nlohmann::ordered_json;

namespace {

// A bad argument or input, reported as "sanrl <command>: <message>" with exit 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

constexpr const char* k_overview = R"(sanrl: spreading activation networks with reinforcement learning (SAN-RL)

Usage: sanrl <command> [options]

Commands:
  spread     run spreading cycles of a network in a given state and print them as JSON

Run 'sanrl <command> --help' for a command's options.
Options:
  -h, --help     print this help
  --version      print the version
)";

std::string read_file(const std::string& option, const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UsageError(option + ": cannot read \"" + path + "\": " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

agent::Network load_network(const std::string& path) {
  auto network = agent::parse_network(read_file("--network", path));
  if (!network) throw UsageError(path + ": " + network.error().what());
  return std::move(network).value();
}

// Parses a subcommand's options; returns false when --help was printed.
bool parse_options(const std::vector<std::string>& args, const po::options_description& desc,
                   po::variables_map& vm, std::ostream& out, const char* usage) {
  po::store(po::command_line_parser(args).options(desc).style(po::command_line_style::unix_style ^
                                                              po::command_line_style::allow_guessing)
                .run(),
            vm);
  if (vm.count("help")) {
    out << usage << "\n" << desc;
    return false;
  }
  po::notify(vm);
  return true;
}

int spread(const std::vector<std::string>& args, std::ostream& out) {
  std::string network_path, state_text, priorities_text;
  long long cycles = 10;
  std::uint64_t seed = 0;
  po::options_description desc("Options");
  desc.add_options()("help,h", "print this help")(
      "network", po::value(&network_path)->required(), "network file (JSON, ALGORITHM.md §1)")(
      "state", po::value(&state_text)->required(),
      "the state: true conditions, comma-separated ('Enemy' or 'Enemy,!AtTarget'); the others are false")(
      "priorities", po::value(&priorities_text), "goal priorities NAME=VALUE,... (default: the network's)")(
      "cycles", po::value(&cycles)->default_value(10), "spreading cycles to run, 1 to 100000")(
      "seed", po::value(&seed)->default_value(0), "seed of the tie-breaking RNG");
  po::variables_map vm;
  if (!parse_options(args, desc, vm, out,
                     "Usage: sanrl spread --network FILE --state LITERALS [--priorities NAME=VALUE,...] "
                     "[--cycles K]\n\nRuns K spreading cycles from rest (no value function, epsilon 0) and prints "
                     "each cycle's activations (after step 8), threshold and selected module as JSON.\n"))
    return k_exit_ok;
  if (cycles < 1 || cycles > 100000) throw UsageError("--cycles: must be between 1 and 100000");

  auto network = load_network(network_path);
  auto state = agent::parse_state(network, state_text);
  if (!state) throw UsageError("--state: " + state.error().what());
  auto priorities = agent::parse_priorities(network, priorities_text);
  if (!priorities) throw UsageError("--priorities: " + priorities.error().what());

  auto shared = std::make_shared<const agent::SpreadingNetwork>(std::move(network));
  const auto& net = shared->network();
  agent::ActionSelector selector(shared);
  selector.situate(state.value(), priorities.value());
  agent::Rng rng(seed);

  ordered_json report;
  report["cycles"] = ordered_json::array();
  for (long long k = 0; k < cycles; ++k) {
    selector.spread_cycle();
    ordered_json activation = ordered_json::object();
    for (std::size_t x = 0; x < net.modules.size(); ++x)
      activation[net.modules[x].name] = selector.activation()[static_cast<Eigen::Index>(x)];
    auto check = selector.check_candidates(0.0, rng);
    ordered_json cycle;
    cycle["activation"] = std::move(activation);
    cycle["theta"] = check.theta;
    cycle["selected"] = check.selected ? ordered_json(net.modules[*check.selected].name) : ordered_json(nullptr);
    report["cycles"].push_back(std::move(cycle));
  }
  out << report.dump() << "\n";
  return k_exit_ok;
}

}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  if (args.empty()) {
    err << k_overview;
    return k_exit_usage;
  }
  const std::string& command = args.front();
  if (command == "-h" || command == "--help" || command == "help") {
    out << k_overview;
    return k_exit_ok;
  }
  if (command == "--version") {
    out << "sanrl " << k_version << "\n";
    return k_exit_ok;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  try {
    if (command == "spread") return spread(rest, out);
    err << "sanrl: unknown command \"" << command << "\"\n\n" << k_overview;
    return k_exit_usage;
  } catch (const UsageError& e) {
    err << "sanrl " << command << ": " << e.what() << "\n";
    return k_exit_usage;
  } catch (const po::error& e) {
    err << "sanrl " << command << ": " << e.what() << " (see 'sanrl " << command << " --help')\n";
    return k_exit_usage;
  } catch (const std::exception& e) {
    err << "sanrl " << command << ": error: " << e.what() << "\n";
    return k_exit_failure;
  }
}

}  // namespace sanrl::cli
