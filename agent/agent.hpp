#pragma once
// An agent: a learner over a network, with its seed and the count of episodes it has run.
// Episode k is seeded with mix_seed(seed, k), so a run is a deterministic function of the
// agent's seed (and of the priorities it ran under).
#include <cstdint>
#include <memory>
#include <utility>

#include "agent/episode.hpp"
#include "agent/learner.hpp"

namespace sanrl::agent {

class Agent {
 public:
  // first_episode: the index of the next episode (an agent restored from storage, or a
  // policy replayed on another agent's episode seeds).
  Agent(std::unique_ptr<Learner> learner, std::uint64_t seed, std::uint64_t first_episode = 0)
      : learner_(std::move(learner)), seed_(seed), episodes_(first_episode) {}

  EpisodeResult run_episode(World& world, const WorldBinding& binding, EpisodeMode mode,
                            EpisodeObserver* observer = nullptr) {
    return agent::run_episode(*learner_, world, binding, mix_seed(seed_, episodes_++), mode, observer);
  }

  [[nodiscard]] Learner& learner() { return *learner_; }
  [[nodiscard]] const Learner& learner() const { return *learner_; }
  [[nodiscard]] std::uint64_t seed() const { return seed_; }
  [[nodiscard]] std::uint64_t episodes() const { return episodes_; }

 private:
  std::unique_ptr<Learner> learner_;
  std::uint64_t seed_;
  std::uint64_t episodes_;
};

}  // namespace sanrl::agent
