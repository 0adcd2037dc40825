#include "agent/episode.hpp"

namespace sanrl::agent {

// The loop itself is run_episode_on (episode.hpp), here over the virtual interfaces.

EpisodeResult run_episode(Policy& learner, World& world, const WorldBinding& binding, std::uint64_t episode_seed,
                          EpisodeMode mode, EpisodeObserver* observer, EpisodeLimits limits) {
  return run_episode_on(learner, world, binding, episode_seed, mode, observer, limits);
}

}  // namespace sanrl::agent
