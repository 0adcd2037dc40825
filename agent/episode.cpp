#include "agent/episode.hpp"

#include <stdexcept>

#include "agent/random.hpp"

namespace sanrl::agent {

EpisodeResult run_episode(Policy& learner, World& world, const WorldBinding& binding, std::uint64_t episode_seed,
                          EpisodeMode mode, EpisodeObserver* observer, EpisodeLimits limits) {
  EpisodeResult result;
  world.reset(mix_seed(episode_seed, 0));
  learner.begin_episode(mix_seed(episode_seed, 1), mode);

  State state = binding.sense(world);
  std::vector<double> accrued(binding.component.size(), 0.0);
  bool must_decide = true;
  while (!world.episode_over()) {
    if (must_decide) {
      for (std::size_t g = 0; g < accrued.size(); ++g) accrued[g] = world.reward_accrued(binding.component[g]);
      learner.note_accrued(accrued);
      if (auto d = learner.decide(state)) {
        ++result.decisions;
        if (!d->executable) ++result.wasted_decisions;
        if (d->explored) ++result.explored_decisions;
        if (d->fallback) ++result.fallbacks;
        if (d->overruled) ++result.overruled;
        if (observer) observer->on_decision(state, *d, learner.activation());
        world.start(binding.behaviour[d->module]);
      } else {
        // Nothing chosen: wait for the state to change. Counted when something could have run.
        const auto& net = learner.network();
        for (std::size_t x = 0; x < net.modules.size(); ++x)
          if (net.executable(x, state)) {
            ++result.undecided;
            break;
          }
        world.stop();
      }
      must_decide = false;
    }
    world.tick();
    if (++result.ticks > limits.max_ticks) throw std::runtime_error("episode exceeded its tick limit");
    if (observer) {
      observer->on_tick(world);
      if (observer->cancelled()) {
        result.cancelled = true;
        learner.discard_episode();  // and its history is dropped at the next begin_episode
        return result;
      }
    }
    if (world.episode_over()) break;
    State next = binding.sense(world);
    must_decide = world.halted() || next != state;
    state = std::move(next);
  }

  for (auto c : binding.component) result.components.push_back(world.reward_component(c));
  result.reward = combine_reward(result.components, learner.priorities());
  result.outcome = world.outcome_name();
  result.duration = world.time();
  learner.end_episode(result.reward, result.components);
  return result;
}

}  // namespace sanrl::agent
