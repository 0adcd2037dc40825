#pragma once
// An agent: a policy over a network (a learner, or a scripted policy), with its seed and the
// count of episodes it has run.
// Episode k is seeded with mix_seed(seed, k), so a run is a deterministic function of the
// agent's seed (and of the priorities it ran under).
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <utility>

#include "agent/episode.hpp"
#include "agent/learner.hpp"

namespace sanrl::agent {

class Agent {
 public:
  // first_episode: the index of the next episode (an agent restored from storage, or a
  // policy replayed on another agent's episode seeds).
  Agent(std::unique_ptr<Policy> policy, std::uint64_t seed, std::uint64_t first_episode = 0)
      : policy_(std::move(policy)),
        learner_(dynamic_cast<Learner*>(policy_.get())),
        seed_(seed),
        episodes_(first_episode) {}

  EpisodeResult run_episode(World& world, const WorldBinding& binding, EpisodeMode mode,
                            EpisodeObserver* observer = nullptr) {
    return agent::run_episode(*policy_, world, binding, mix_seed(seed_, episodes_++), mode, observer);
  }

  [[nodiscard]] Policy& policy() { return *policy_; }
  [[nodiscard]] const Policy& policy() const { return *policy_; }
  // The policy as the learner it is; std::logic_error for a scripted one.
  [[nodiscard]] Learner& learner() { return *checked(); }
  [[nodiscard]] const Learner& learner() const { return *checked(); }
  [[nodiscard]] std::uint64_t seed() const { return seed_; }
  [[nodiscard]] std::uint64_t episodes() const { return episodes_; }

 private:
  [[nodiscard]] Learner* checked() const {
    if (!learner_) throw std::logic_error("this agent's policy does not learn");
    return learner_;
  }

  std::unique_ptr<Policy> policy_;
  Learner* learner_;  // policy_ when it learns
  std::uint64_t seed_;
  std::uint64_t episodes_;
};

}  // namespace sanrl::agent
