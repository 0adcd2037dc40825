#include "cli/commands.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <cstring>
#include <fstream>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spread_trace.hpp"
#include "agent/spreading.hpp"
#include "common/flags.hpp"
#include "common/read_file.hpp"
#include "common/version.hpp"
#include "experiments/evaluate.hpp"
#include "experiments/parallel.hpp"
#include "experiments/reproduce.hpp"
#include "sim/map.hpp"
#include "sim/policies.hpp"

namespace sanrl::cli {
namespace po = boost::program_options;
using nlohmann::ordered_json;

namespace {

constexpr const char* k_overview = R"(sanrl: spreading activation networks with reinforcement learning (SAN-RL)

Usage: sanrl <command> [options]

Commands:
  spread     run spreading cycles of a network in a given state and print them as JSON
  evaluate   measure a fixed policy (always-go, hide-when-enemy) on a map
  reproduce  run the paper's experiments and write a report with figures

Run 'sanrl <command> --help' for a command's options.
Options:
  -h, --help     print this help
  --version      print the version
)";

// A seed: an integer from 0 to 2^64 - 1, as digits (program_options would read "-5" into an
// unsigned as 2^64 - 5).
std::uint64_t parse_seed(const std::string& option, const std::string& text) {
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || text.empty())
    throw UsageError(option + ": expected an integer from 0 to 18446744073709551615, got \"" + text + "\"");
  return v;
}

// --threads: 1 to k_max_threads, as digits. The result is the same for any count; only the
// wall time changes.
std::size_t parse_threads(const std::string& text) {
  std::size_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || text.empty() || v < 1 ||
      v > experiments::k_max_threads)
    throw UsageError("--threads: must be an integer from 1 to " + std::to_string(experiments::k_max_threads) +
                     ", got \"" + text + "\"");
  return v;
}

constexpr const char* k_threads_help =
    "threads to run on, 1 to 256 (default: the machine's cores); the result is the same for any count";

// A network file, or the name of a built-in network ("navigation").
agent::Network load_network(const std::string& path) {
  const auto builtin = sim::builtin_network_json(path);
  const bool is_file = builtin.empty() || std::filesystem::exists(path);
  auto network = agent::parse_network(is_file ? read_option_file("--network", path) : std::string(builtin));
  if (!network) throw UsageError(path + ": " + network.error().what());
  return std::move(network).value();
}

using sim::load_map;  // --map, shared with sanrl-simbot

// Parses a subcommand's options; returns false when --help was printed.
bool parse_options(const std::vector<std::string>& args, const po::options_description& desc,
                   po::variables_map& vm, std::ostream& out, const char* usage) {
  po::store(parse_flags(args, desc), vm);  // no subcommand takes a bare argument
  if (vm.count("help")) {
    out << usage << "\n" << desc;
    return false;
  }
  po::notify(vm);
  return true;
}

int spread(const std::vector<std::string>& args, std::ostream& out) {
  std::string network_path, state_text, priorities_text, readings_text;
  long long cycles = 10;
  std::string seed_text = "0";
  po::options_description desc("Options");
  desc.add_options()("help,h", "print this help")(
      "network", po::value(&network_path)->required(), "network file (JSON, docs/algorithm.md §1)")(
      "state", po::value(&state_text)->required(),
      "the state: true conditions, comma-separated ('Enemy' or 'Enemy,!AtTarget'); the others are false. "
      "Truths in [0, 1] are given as 'EnemyNear=0.7,HealthLow=0.2' (docs/algorithm.md §6)")(
      "readings", po::value(&readings_text),
      "sensor readings SENSOR=VALUE,...: each sets the truths of the conditions that read it, through "
      "their activators (a condition given in --state too is an error)")(
      "priorities", po::value(&priorities_text), "goal priorities NAME=VALUE,... (default: the network's)")(
      "cycles", po::value(&cycles)->default_value(10), "spreading cycles to run, 1 to 100000")(
      "seed", po::value(&seed_text)->default_value(seed_text), "seed of the tie-breaking RNG");
  po::variables_map vm;
  if (!parse_options(args, desc, vm, out,
                     "Usage: sanrl spread --network FILE --state LITERALS [--readings SENSOR=VALUE,...] "
                     "[--priorities NAME=VALUE,...] [--cycles K]\n\nRuns K spreading cycles from rest (no value function, epsilon 0) and prints "
                     "each cycle's activations (after step 8), threshold and selected module as JSON.\n"))
    return k_exit_ok;
  if (cycles < 1 || cycles > agent::k_max_spread_cycles) throw UsageError("--cycles: must be between 1 and 100000");
  const auto seed = parse_seed("--seed", seed_text);

  auto network = load_network(network_path);
  // Truths or readings take the truth-valued spreading; a list of literals alone, the boolean
  // one (the two agree bit for bit on 0 and 1).
  const bool truths = state_text.find('=') != std::string::npos || vm.count("readings");
  std::optional<agent::State> state;
  std::vector<double> truth;
  if (truths) {
    std::vector<bool> given;
    auto parsed = agent::parse_truths(network, state_text, &given);
    if (!parsed) throw UsageError("--state: " + parsed.error().what());
    truth = std::move(parsed).value();
    if (auto e = agent::apply_readings(network, readings_text, truth, &given)) throw UsageError("--readings: " + e->what());
  } else {
    auto parsed = agent::parse_state(network, state_text);
    if (!parsed) throw UsageError("--state: " + parsed.error().what());
    state = std::move(parsed).value();
  }
  auto priorities = agent::parse_priorities(network, priorities_text);
  if (!priorities) throw UsageError("--priorities: " + priorities.error().what());

  agent::SpreadQuery query{std::move(state), std::move(truth), std::move(priorities).value(), cycles, seed};
  (void)agent::write_spread(out, std::make_shared<const agent::SpreadingNetwork>(std::move(network)), query);
  return k_exit_ok;
}

int evaluate(const std::vector<std::string>& args, std::ostream& out) {
  std::string map_name, policy_name, priorities_text;
  long long episodes = 10000;
  std::string seed_text = "1", threads_text = std::to_string(experiments::default_threads());
  po::options_description desc("Options");
  desc.add_options()("help,h", "print this help")("map", po::value(&map_name)->required(),
                                                   "a built-in map (paper, fig6, ambush, lookout) or a map file")(
      "policy", po::value(&policy_name)->required(), "always-go | hide-when-enemy")(
      "episodes", po::value(&episodes)->default_value(10000), "test episodes, 1 to 10000000")(
      "priorities", po::value(&priorities_text), "goal priorities NAME=VALUE,... (default 1.0 each)")(
      "seed", po::value(&seed_text)->default_value(seed_text), "episode i is seeded from (seed, i)")(
      "threads", po::value(&threads_text)->default_value(threads_text), k_threads_help);
  po::variables_map vm;
  if (!parse_options(args, desc, vm, out,
                     "Usage: sanrl evaluate --map paper|FILE --policy always-go|hide-when-enemy --episodes N "
                     "[--priorities reach_target=1.1,stay_safe=1.0] [--seed S] [--threads N]\n\nRuns a fixed policy "
                     "of the paper's Figure 5 on a map and prints its mean reward (95 % CI), reward components, death and reach "
                     "rates and mean time as JSON.\n"))
    return k_exit_ok;
  if (episodes < 1 || episodes > 10'000'000) throw UsageError("--episodes: must be between 1 and 10000000");
  const auto seed = parse_seed("--seed", seed_text);
  const auto threads = parse_threads(threads_text);
  const auto policy = sim::fixed_policy_from_string(policy_name);
  if (!policy) throw UsageError("--policy: unknown policy \"" + policy_name + "\" (use always-go or hide-when-enemy)");
  const auto map = load_map(map_name);
  const auto network = load_network("navigation");
  auto priorities = agent::parse_priorities(network, priorities_text);
  if (!priorities) throw UsageError("--priorities: " + priorities.error().what());
  const auto result =
      experiments::evaluate_policy(map, *policy, priorities.value(), static_cast<std::size_t>(episodes), seed,
                                   threads);
  out << experiments::to_json(result).dump(2) << "\n";
  return k_exit_ok;
}

int reproduce(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  experiments::ReproduceOptions options;
  long long runs = 30;
  // Read signed, then checked: program_options reads "-1" into an unsigned as 2^64 - 1.
  long long policy_episodes = static_cast<long long>(options.policy_episodes);
  long long study_episodes = static_cast<long long>(options.study_episodes);
  long long train_episodes = static_cast<long long>(options.continuous_train_episodes);
  std::string dir = "sanrl-reproduce", domain = "navigation", seed_text = "1", map_name = "paper";
  std::string threads_text = std::to_string(experiments::default_threads());
  bool no_study = false;
  double omega = -1;
  po::options_description desc("Options");
  desc.add_options()("help,h", "print this help")("runs", po::value(&runs)->default_value(30),
                                                   "independent runs of each learner, 1 to 1000")(
      "domain", po::value(&domain)->default_value(domain),
      "navigation (the paper's section 4), office (the office robot of its introduction) or jobs (two jobs, "
      "weighted shortest job first), each with every learner side by side; or navigation-continuous (the "
      "paper's network against navigation-continuous, with table and linear values, and the best fixed policy, "
      "on paper, fig6 and lookout)")(
      "map", po::value(&map_name)->default_value(map_name),
      "navigation: the map the learners train and are reconfigured on, built in (paper, fig6, ambush, lookout) or "
      "a file; the paper's own experiments run on the paper map only. navigation-continuous: the one map compared")(
      "seed", po::value(&seed_text)->default_value(seed_text), "seed of the whole reproduction")(
      "out", po::value(&dir)->default_value(dir), "directory for report.json, report.md, CSVs and SVG figures")(
      "policy-episodes", po::value(&policy_episodes)->default_value(policy_episodes),
      "episodes per fixed policy for their reward levels")(
      "no-study", po::bool_switch(&no_study), "the paper's experiments only (navigation on the paper map, office)")(
      "study-episodes", po::value(&study_episodes)->default_value(study_episodes),
      "test episodes per run and priority vector in the study of every learner (navigation-continuous: per run), "
      "1 to 100000")(
      "train-episodes", po::value(&train_episodes)->default_value(train_episodes),
      "navigation-continuous: training episodes per run, 1 to 1000000")(
      "omega", po::value(&omega), "the value-function weight omega of the network, 0 to 1000000 (default: the "
      "network's, 20): how much the learned values weigh against the goal activations")(
      "threads", po::value(&threads_text)->default_value(threads_text),
      "threads to run on, 1 to 256 (default: the machine's cores): runs and blocks of episodes split over them, "
      "each with its own seeded stream, so the report is the same for any count");
  po::variables_map vm;
  if (!parse_options(args, desc, vm, out,
                     "Usage: sanrl reproduce [--domain navigation|navigation-continuous|office|jobs] [--map NAME|FILE] "
                     "[--runs R] [--seed S] [--omega W] [--threads N] [--out DIR]\n\n"
                     "Reproduces section 4 of the paper (Figures 4-6, reconfiguration 4.4), or with --domain office "
                     "compares the learners on the office robot; then sets every learner side by side (the paper's, "
                     "the sound ones, san-rl-consistent, omega 0) against scripted references over a priority sweep. "
                     "With --domain navigation-continuous it sets continuous conditions (table and linear values) "
                     "beside the paper's network and its best fixed policy on each map. "
                     "Writes DIR/report.json, DIR/report.md, a CSV per curve and SVG figures.\n"))
    return k_exit_ok;
  if (runs < 1 || runs > 1000) throw UsageError("--runs: must be between 1 and 1000");
  if (domain != "navigation" && domain != "navigation-continuous" && domain != "office" && domain != "jobs")
    throw UsageError("--domain: unknown domain \"" + domain +
                     "\" (use navigation, navigation-continuous, office or jobs)");
  const bool continuous = domain == "navigation-continuous";
  const bool map_given = vm.count("map") && !vm["map"].defaulted();
  if (map_given && domain != "navigation" && !continuous)
    throw UsageError("--map: only with --domain navigation or navigation-continuous");
  if (no_study && continuous) throw UsageError("--no-study: navigation-continuous has no study, only its comparison");
  if (continuous && vm.count("policy-episodes") && !vm["policy-episodes"].defaulted())
    throw UsageError("--policy-episodes: navigation-continuous tests the fixed policies on the learners' episodes "
                     "(--study-episodes)");
  if (vm.count("train-episodes") && !vm["train-episodes"].defaulted() && !continuous)
    throw UsageError("--train-episodes: only with --domain navigation-continuous");
  if (train_episodes < 1 || train_episodes > 1'000'000) throw UsageError("--train-episodes: must be between 1 and 1000000");
  // The built-in paper map unless --map names another (a file called "paper" is not it).
  const auto map = map_given ? load_map(map_name) : *sim::builtin_map("paper");
  const bool paper_map =
      domain == "navigation" && (!map_given || (map_name == "paper" && !std::filesystem::exists(map_name)));
  if (no_study && domain != "office" && !paper_map)
    throw UsageError("--no-study: the paper's experiments run on the paper map and the office only");
  if (policy_episodes < 1 || policy_episodes > 10'000'000)
    throw UsageError("--policy-episodes: must be between 1 and 10000000");
  if (study_episodes < 1 || study_episodes > 100'000) throw UsageError("--study-episodes: must be between 1 and 100000");
  options.policy_episodes = static_cast<std::size_t>(policy_episodes);
  options.study_episodes = static_cast<std::size_t>(study_episodes);
  options.continuous_train_episodes = static_cast<std::size_t>(train_episodes);
  if (vm.count("omega")) {
    if (!std::isfinite(omega) || omega < 0 || omega > agent::k_max_weight) throw UsageError("--omega: must be a number from 0 to 1000000");
    options.omega = omega;
  }
  options.seed = parse_seed("--seed", seed_text);
  options.threads = parse_threads(threads_text);
  options.runs = static_cast<std::size_t>(runs);
  options.progress = [&err](const std::string& line) { err << line << std::endl; };

  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw UsageError("--out: cannot create \"" + dir + "\": " + ec.message());
  const auto started = std::chrono::steady_clock::now();
  // The paper's experiments where they apply, then every learner side by side.
  const auto result =
      experiments::reproduce({domain, map, domain == "office" || paper_map, !no_study,
                              continuous && map_given ? std::vector{map} : std::vector<sim::Map>{}},
                             options);
  auto write = [&](const std::string& name, const std::string& contents) {
    const auto path = std::filesystem::path(dir) / name;
    std::ofstream file(path, std::ios::binary);
    file << contents;
    if (!file) throw std::runtime_error("cannot write " + path.string());
  };
  write("report.json", result.report.dump(2) + "\n");
  for (const auto& [name, contents] : result.files) write(name, contents);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  err << "reproduce: wrote " << result.files.size() + 1 << " files to " << dir << " in " << std::fixed
      << std::setprecision(1) << seconds << " s (report.md"
      << (result.report.contains("paper") ? " sets each result beside the paper's claim)" : ")")
      << std::endl;
  return k_exit_ok;
}

}  // namespace

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  if (args.empty()) {
    err << k_overview;
    return k_exit_usage;
  }
  const std::string& command = args.front();
  // What was printed must have arrived: a full disk or a closed pipe is a failure, not a 0.
  const auto written = [&](int code) {
    out.flush();
    if (out) return code;
    err << "sanrl " << command << ": error: cannot write the output (a full disk, or the reader closed it)\n";
    return k_exit_failure;
  };
  if (command == "-h" || command == "--help" || command == "help" || command == "--version") {
    if (args.size() > 1) {
      err << "sanrl " << command << ": unexpected argument \"" << args[1] << "\"\n";
      return k_exit_usage;
    }
    if (command == "--version") {
      out << "sanrl " << k_version << "\n";
    } else {
      out << k_overview;
    }
    return written(k_exit_ok);
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  try {
    int code = k_exit_usage;
    if (command == "spread") {
      code = spread(rest, out);
    } else if (command == "evaluate") {
      code = evaluate(rest, out);
    } else if (command == "reproduce") {
      code = reproduce(rest, out, err);
    } else {
      err << "sanrl: unknown command \"" << command << "\"\n\n" << k_overview;
      return k_exit_usage;
    }
    return written(code);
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
