#pragma once
// The settings every experiment of `sanrl reproduce` reads, and what a reproduction writes.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/learner.hpp"

namespace sanrl::experiments {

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
  std::size_t continuous_train_episodes = 2000;  // per run in the continuous comparison (issue 18)
  agent::LearnerParams learner;        // γ, α, ε
  std::optional<double> omega;         // ω, the value-function weight; default: the network's
  std::function<void(const std::string&)> progress;  // a line of progress, for stderr
  // Threads the runs and blocks of episodes split over (experiments/parallel.hpp); the result
  // is the same for any count, so the report does not record it.
  std::size_t threads = 1;

  void note_progress(const std::string& line) const {
    if (progress) progress(line);
  }
  // std::invalid_argument unless there is a run and the blocks divide the training.
  void check() const {
    if (runs == 0) throw std::invalid_argument("runs must be at least 1");
    if (block == 0 || train_episodes % block != 0)
      throw std::invalid_argument("train_episodes must be a multiple of block");
  }
};

using File = std::pair<std::string, std::string>;  // name, contents

struct ReproduceOutput {
  nlohmann::ordered_json report;  // report.json
  std::vector<File> files;        // the other files
};

}  // namespace sanrl::experiments
