#pragma once
// One episode of an agent in a world: decisions at the start, whenever the discrete state
// changes, and when the running behaviour halts; the behaviour runs tick by tick between.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "agent/learner.hpp"
#include "agent/random.hpp"
#include "agent/world.hpp"

namespace sanrl::agent {

struct EpisodeResult {
  double reward = 0;               // combined under the priorities the episode ran with
  std::vector<double> components;  // by goal index
  std::string outcome;             // World::outcome_name() at the end ("" when cancelled)
  double duration = 0;             // World::time() at the end, s
  std::size_t decisions = 0;
  std::size_t wasted_decisions = 0;  // decisions for a module that was not executable
  std::size_t explored_decisions = 0;
  // Decisions where a module was executable and none was chosen (the paper's SAN-RL when no
  // activation reaches θ within the cycle bound); the sound learners take the most active.
  std::size_t undecided = 0;
  std::size_t fallbacks = 0;  // decisions taken so, by the most active executable module
  std::size_t overruled = 0;  // decisions where known values overruled the network
  std::size_t ticks = 0;
  bool cancelled = false;  // stopped by the observer: no reward, no update (Learner::discard_episode)
};

// Watches an episode (the daemon's stream, a trajectory recorder); default: nothing.
class EpisodeObserver {
 public:
  virtual ~EpisodeObserver() = default;
  virtual void on_decision(const State& /*s*/, const Decision& /*d*/, std::span<const double> /*activation*/) {}
  virtual void on_tick(const World& /*world*/) {}
  // Checked after every tick: true abandons the episode (a cancelled run, a shutdown).
  [[nodiscard]] virtual bool cancelled() const { return false; }
};

struct EpisodeLimits {
  std::size_t max_ticks = 10'000'000;  // a guard against a world that never ends
};

// The world and the learner each get their own stream from episode_seed, so an episode is
// a function of the seed and the Q-table it starts from.
EpisodeResult run_episode(Policy& policy, World& world, const WorldBinding& binding, std::uint64_t episode_seed,
                          EpisodeMode mode, EpisodeObserver* observer = nullptr, EpisodeLimits limits = {});

// The same loop over the concrete types of the policy and the world. With a final world (the
// navigation world) every per-tick call is direct and may be inlined: the simulator's own
// loops (evaluate, reproduce) run it so; run_episode is it over the virtual interfaces.
template <class P, class W>
EpisodeResult run_episode_on(P& learner, W& world, const WorldBinding& binding, std::uint64_t episode_seed,
                             EpisodeMode mode, EpisodeObserver* observer = nullptr, EpisodeLimits limits = {});

// ---- implementation ----

template <class W>
State sense_state(const WorldBinding& binding, const W& world) {
  State s(binding.condition.size());
  sense_into(binding, world, s);
  return s;
}

// One decision of the loop: the learner is told what has accrued and decides in s; the world
// starts the chosen behaviour, or stops when nothing is chosen (counted as undecided when a
// module was executable: in s, or with truths, by the executability gate at them).
template <class P, class W>
void decide_in(P& learner, W& world, const WorldBinding& binding, const State& s, std::vector<double>& accrued,
               EpisodeResult& result, EpisodeObserver* observer, std::span<const double> truths = {}) {
  for (std::size_t g = 0; g < accrued.size(); ++g) accrued[g] = world.reward_accrued(binding.component[g]);
  learner.note_accrued(accrued);
  if (auto d = learner.decide(s)) {
    ++result.decisions;
    if (!d->executable) ++result.wasted_decisions;
    if (d->explored) ++result.explored_decisions;
    if (d->fallback) ++result.fallbacks;
    if (d->overruled) ++result.overruled;
    if (observer) observer->on_decision(s, *d, learner.activation());
    world.start(binding.behaviour[d->module]);
    return;
  }
  // Nothing chosen: wait for the state to change. Counted when something could have run.
  const auto& net = learner.network();
  for (std::size_t x = 0; x < net.modules.size(); ++x) {
    bool executable = true;
    if (truths.empty()) {
      executable = net.executable(x, s);
    } else {
      double e = 1;
      for (auto j : net.modules[x].pre) e *= is_negated(j) ? 1.0 - truths[condition_of(j)] : truths[condition_of(j)];
      executable = e >= net.params.executability;
    }
    if (executable) {
      ++result.undecided;
      break;
    }
  }
  world.stop();
}

// The end of the loop: the components read, combined under the priorities of the moment, and
// handed to the learner (which updates, in training).
template <class P, class W>
void end_episode_in(P& learner, const W& world, const WorldBinding& binding, EpisodeResult& result) {
  for (auto c : binding.component) result.components.push_back(world.reward_component(c));
  result.reward = combine_reward(result.components, learner.priorities());
  result.outcome = world.outcome_name();
  result.duration = world.time();
  learner.end_episode(result.reward, result.components);
}

// The loop of a network with continuous conditions (docs/algorithm.md §6), tick by tick: a
// decision is due at the start, when the behaviour halts, when the discretised state changes,
// when a truth has moved by more than truth_step since the last decision, and decision_period s
// after it. The learner is told the truths before each decision.
template <class P, class W>
EpisodeResult run_continuous_episode_on(P& learner, W& world, const WorldBinding& binding, std::uint64_t episode_seed,
                                        EpisodeMode mode, EpisodeObserver* observer, EpisodeLimits limits) {
  EpisodeResult result;
  world.reset(mix_seed(episode_seed, 0));
  learner.begin_episode(mix_seed(episode_seed, 1), mode);
  const auto& p = learner.network().params;

  std::vector<double> truths, decided;
  sense_truths(binding, world, truths);
  State state(truths.size()), sensed(truths.size());
  discretise(truths, state);
  std::vector<double> accrued(binding.component.size(), 0.0);
  double decided_at = 0;
  bool must_decide = true;
  bool over = world.episode_over();
  while (!over) {
    if (must_decide) {
      learner.note_truths(truths);
      decide_in(learner, world, binding, state, accrued, result, observer, truths);
      decided = truths;
      decided_at = world.time();
      must_decide = false;
    }
    world.tick();
    if (++result.ticks > limits.max_ticks) throw std::runtime_error("episode exceeded its tick limit");
    if (observer) {
      observer->on_tick(world);
      if (observer->cancelled()) {
        result.cancelled = true;
        learner.discard_episode();
        return result;
      }
    }
    over = world.episode_over();
    if (over) break;
    sense_truths(binding, world, truths);
    discretise(truths, sensed);
    must_decide = world.halted() || sensed != state ||
                  (p.decision_period > 0 && world.time() - decided_at >= p.decision_period - 1e-9);
    for (std::size_t c = 0; c < truths.size() && !must_decide; ++c)
      must_decide = std::abs(truths[c] - decided[c]) > p.truth_step;
    if (must_decide) std::swap(state, sensed);
  }

  end_episode_in(learner, world, binding, result);
  return result;
}

template <class P, class W>
EpisodeResult run_episode_on(P& learner, W& world, const WorldBinding& binding, std::uint64_t episode_seed,
                             EpisodeMode mode, EpisodeObserver* observer, EpisodeLimits limits) {
  if (binding.continuous()) return run_continuous_episode_on(learner, world, binding, episode_seed, mode, observer, limits);
  EpisodeResult result;
  world.reset(mix_seed(episode_seed, 0));
  learner.begin_episode(mix_seed(episode_seed, 1), mode);

  State state = sense_state(binding, world);
  std::vector<double> accrued(binding.component.size(), 0.0);
  bool must_decide = true;
  // Only a tick changes the world: episode_over is asked once before the first and once
  // after each.
  bool over = world.episode_over();
  while (!over) {
    if (must_decide) {
      decide_in(learner, world, binding, state, accrued, result, observer);
      must_decide = false;
    }
    if (!observer) {
      // Nobody watches the ticks: the world runs them to the next decision on its own.
      over = world.run_ticks(binding, state, result.ticks, limits.max_ticks);
      must_decide = true;
      continue;
    }
    world.tick();
    if (++result.ticks > limits.max_ticks) throw std::runtime_error("episode exceeded its tick limit");
    observer->on_tick(world);
    if (observer->cancelled()) {
      result.cancelled = true;
      learner.discard_episode();  // and its history is dropped at the next begin_episode
      return result;
    }
    over = world.episode_over();
    if (over) break;
    must_decide = world.halted() || sensed_differs(binding, world, state);
    if (must_decide) sense_into(binding, world, state);
  }

  end_episode_in(learner, world, binding, result);
  return result;
}

}  // namespace sanrl::agent
