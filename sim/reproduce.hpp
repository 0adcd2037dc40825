#pragma once
// `sanrl reproduce`: the paper's experiments (§4) on the built-in network and maps, as a
// report (JSON), a CSV per curve, SVG figures and a Markdown page setting each result
// beside the paper's claim. Pure computation: the caller writes the files.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/learner.hpp"

namespace sanrl::sim {

struct ReproduceOptions {
  std::size_t runs = 30;               // independent runs of each learner
  std::uint64_t seed = 1;
  std::size_t train_episodes = 200;    // paper §4.2
  std::size_t tests_per_episode = 10;  // greedy test episodes after each training episode
  std::size_t block = 10;              // training episodes per point of Figure 4
  std::size_t policy_episodes = 20000; // per fixed policy, for their levels
  std::size_t before_episodes = 100;   // per run, with an empty Q-table
  std::size_t transfer_episodes = 20;  // per run, on fig6
  std::size_t sweep_episodes = 20;     // per run and priority
  std::size_t study_episodes = 50;     // per run and priority in the study of every learner
  agent::LearnerParams learner;        // γ, α, ε
  std::optional<double> omega;         // ω, the value-function weight; default: the network's
  std::function<void(const std::string&)> progress;  // a line of progress, for stderr
};

struct ReproduceOutput {
  nlohmann::ordered_json report;                            // report.json
  std::vector<std::pair<std::string, std::string>> files;  // other files: name, contents
};

ReproduceOutput reproduce(const ReproduceOptions& options);

// The office domain (the built-in symbolic world `office`): SAN-RL, Q-learning and
// san-rl-vector learning at equal priorities (curves, episodes to 95 % of the best observed
// return, decisions wasted on modules that cannot run), then reconfigured without retraining:
// the urgent package (deliver_mail raised) and a sweep of each goal's priority, with regret
// against the better of two scripted errand orders. Uses runs, seed, train_episodes,
// tests_per_episode, block, sweep_episodes and learner.
ReproduceOutput reproduce_office(const ReproduceOptions& options);

}  // namespace sanrl::sim
