#pragma once
// The learning-curve runner every domain shares: a learner trained for a number of episodes,
// its greedy test reward recorded per block of training episodes, over independent runs
// seeded alike for every learner (run r of each learner starts from the same seed).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "agent/agent.hpp"
#include "agent/learner.hpp"
#include "experiments/estimate.hpp"

namespace sanrl::experiments {

struct CurveSchedule {
  std::size_t train_episodes = 0;
  std::size_t block = 1;              // training episodes per point of the curve
  std::size_t tests_per_episode = 0;  // greedy tests after each training episode, averaged into its block
};

// One run of one learner.
struct TrainingRun {
  std::unique_ptr<agent::Agent> agent;  // as trained, for the reconfiguration that follows
  std::vector<double> block_means;      // the test reward of each block
  double wasted = 0, decisions = 0, undecided = 0;  // summed over the training episodes
};

// A fresh world of an experiment's kind: each run, on whichever thread, trains in its own.
using WorldFactory = std::function<std::unique_ptr<agent::World>()>;

// Hooks at each block's end, after its last training episode: `block_test` gives the block's
// value (seeded tests of the caller's own, in the run's world; it replaces the per-episode
// tests' mean), then `on_block_end` looks at the agent (e.g. its greedy choice in some
// state). Runs on several threads call them at once, each for its own run: a hook writes
// only what belongs to its run.
using BlockTest = std::function<double(agent::Agent&, agent::World&, std::size_t run, std::size_t block)>;
using BlockEnd = std::function<void(agent::Agent&, std::size_t run, std::size_t block)>;

struct CurveHooks {
  BlockTest block_test;
  BlockEnd on_block_end;
};

// Trains one run: each training episode is followed by schedule.tests_per_episode greedy
// test episodes (the agent's own episode seeds), and the hooks run at each block's end.
TrainingRun train_run(std::unique_ptr<agent::Agent> a, agent::World& world, const agent::WorldBinding& binding,
                      const CurveSchedule& schedule, std::size_t run, const CurveHooks& hooks = {});

// `runs` runs of a learner, run r seeded mix_seed(stream_seed, r), one after another in `world`.
std::vector<TrainingRun> train_runs(agent::LearnerKind kind, const std::shared_ptr<const agent::SpreadingNetwork>& net,
                                    const agent::LearnerParams& params, std::size_t runs, std::uint64_t stream_seed,
                                    agent::World& world, const agent::WorldBinding& binding,
                                    const CurveSchedule& schedule, const CurveHooks& hooks = {});
// The same runs over up to `threads` threads, each in a world of its own from make_world
// (the binding serves them all: it maps names, and every world of a kind has the same).
// Run r is the same for any count.
std::vector<TrainingRun> train_runs(agent::LearnerKind kind, const std::shared_ptr<const agent::SpreadingNetwork>& net,
                                    const agent::LearnerParams& params, std::size_t runs, std::uint64_t stream_seed,
                                    const WorldFactory& make_world, const agent::WorldBinding& binding,
                                    const CurveSchedule& schedule, const CurveHooks& hooks, std::size_t threads);

// The curve: each block's mean over the runs, with its interval.
std::vector<Estimate> curve_over_runs(const std::vector<TrainingRun>& runs);

// The last training episode of the first block at or above `threshold`; nullopt if none.
std::optional<std::size_t> episodes_to(const std::vector<double>& block_values, double threshold, std::size_t block);
std::optional<std::size_t> episodes_to(const std::vector<Estimate>& curve, double threshold, std::size_t block);

// The mean reward of n seeded test episodes (episode e seeded mix_seed(seed, e)) at the
// given priorities; the policy's own priorities are back afterwards.
double mean_test_reward(agent::Policy& policy, agent::World& world, const agent::WorldBinding& binding,
                        const std::vector<double>& priorities, std::uint64_t seed, std::size_t n);

}  // namespace sanrl::experiments
