#include "experiments/learning_curve.hpp"

#include "agent/episode.hpp"
#include "agent/random.hpp"
#include "experiments/parallel.hpp"
#include "experiments/priority_guard.hpp"

namespace sanrl::experiments {

using agent::EpisodeMode;

TrainingRun train_run(std::unique_ptr<agent::Agent> a, agent::World& world, const agent::WorldBinding& binding,
                      const CurveSchedule& s, std::size_t run, const CurveHooks& hooks) {
  TrainingRun out;
  const std::size_t blocks = s.block ? s.train_episodes / s.block : 0;
  out.block_means.assign(blocks, 0.0);
  for (std::size_t e = 0; e < s.train_episodes; ++e) {
    const auto t = a->run_episode(world, binding, EpisodeMode::train);
    out.wasted += static_cast<double>(t.wasted_decisions);
    out.decisions += static_cast<double>(t.decisions);
    out.undecided += static_cast<double>(t.undecided);
    if (s.tests_per_episode > 0) {
      double test = 0;
      for (std::size_t k = 0; k < s.tests_per_episode; ++k) test += a->run_episode(world, binding, EpisodeMode::test).reward;
      out.block_means[e / s.block] += test / static_cast<double>(s.tests_per_episode * s.block);
    }
    if ((e + 1) % s.block == 0) {
      const auto b = e / s.block;
      if (hooks.block_test) out.block_means[b] = hooks.block_test(*a, world, run, b);
      if (hooks.on_block_end) hooks.on_block_end(*a, run, b);
    }
  }
  out.agent = std::move(a);
  return out;
}

namespace {

TrainingRun train_run_r(agent::LearnerKind kind, const std::shared_ptr<const agent::SpreadingNetwork>& net,
                        const agent::LearnerParams& params, std::uint64_t stream_seed, std::size_t r,
                        agent::World& world, const agent::WorldBinding& binding, const CurveSchedule& schedule,
                        const CurveHooks& hooks) {
  const auto seed = agent::mix_seed(stream_seed, r);
  auto a = std::make_unique<agent::Agent>(agent::make_learner(kind, net, params, seed), seed);
  return train_run(std::move(a), world, binding, schedule, r, hooks);
}

}  // namespace

std::vector<TrainingRun> train_runs(agent::LearnerKind kind, const std::shared_ptr<const agent::SpreadingNetwork>& net,
                                    const agent::LearnerParams& params, std::size_t runs, std::uint64_t stream_seed,
                                    agent::World& world, const agent::WorldBinding& binding,
                                    const CurveSchedule& schedule, const CurveHooks& hooks) {
  std::vector<TrainingRun> out;
  for (std::size_t r = 0; r < runs; ++r)
    out.push_back(train_run_r(kind, net, params, stream_seed, r, world, binding, schedule, hooks));
  return out;
}

std::vector<TrainingRun> train_runs(agent::LearnerKind kind, const std::shared_ptr<const agent::SpreadingNetwork>& net,
                                    const agent::LearnerParams& params, std::size_t runs, std::uint64_t stream_seed,
                                    const WorldFactory& make_world, const agent::WorldBinding& binding,
                                    const CurveSchedule& schedule, const CurveHooks& hooks, std::size_t threads) {
  return parallel_map<TrainingRun>(runs, threads, [&](std::size_t r) {
    const auto world = make_world();
    return train_run_r(kind, net, params, stream_seed, r, *world, binding, schedule, hooks);
  });
}

std::vector<Estimate> curve_over_runs(const std::vector<TrainingRun>& runs) {
  std::vector<Estimate> curve;
  const std::size_t blocks = runs.empty() ? 0 : runs.front().block_means.size();
  for (std::size_t b = 0; b < blocks; ++b) {
    std::vector<double> values;
    for (const auto& run : runs) values.push_back(run.block_means[b]);
    curve.push_back(estimate_of(values));
  }
  return curve;
}

std::optional<std::size_t> episodes_to(const std::vector<double>& block_values, double threshold, std::size_t block) {
  for (std::size_t b = 0; b < block_values.size(); ++b)
    if (block_values[b] >= threshold) return (b + 1) * block;
  return std::nullopt;
}

std::optional<std::size_t> episodes_to(const std::vector<Estimate>& curve, double threshold, std::size_t block) {
  for (std::size_t b = 0; b < curve.size(); ++b)
    if (curve[b].mean >= threshold) return (b + 1) * block;
  return std::nullopt;
}

double mean_test_reward(agent::Policy& policy, agent::World& world, const agent::WorldBinding& binding,
                        const std::vector<double>& priorities, std::uint64_t seed, std::size_t n) {
  const ScopedPriorities at(policy, priorities);
  double sum = 0;
  for (std::size_t e = 0; e < n; ++e)
    sum += agent::run_episode(policy, world, binding, agent::mix_seed(seed, e), EpisodeMode::test).reward;
  return sum / static_cast<double>(n);
}

}  // namespace sanrl::experiments
