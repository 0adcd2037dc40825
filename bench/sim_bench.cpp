// Simulator throughput with the SAN-RL agent deciding, single thread: ticks/s and
// episodes/s on the built-in maps, training and greedy test episodes. The BM_*Paper runs go
// through agent::Agent, over the virtual World as the daemon and `reproduce` run; the
// *Direct variant runs the same episodes through run_episode_on over the concrete world (the
// loop `evaluate` uses), to show what the virtual calls per tick cost. The *Continuous runs are
// the same on navigation-continuous (docs/algorithm.md §6): truths sensed every tick and
// decisions also on their moves, beside the boolean network's figures; *ContinuousLinear with
// values: linear (a weight vector per module over the truths' features).
#include <memory>

#include <benchmark/benchmark.h>

#include "agent/agent.hpp"
#include "agent/episode.hpp"
#include "agent/network.hpp"
#include "agent/spreading.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"

namespace {

using namespace sanrl;

void run_episodes(benchmark::State& state, const char* map_name, agent::LearnerKind kind, agent::EpisodeMode mode,
                  bool direct = false, const char* network = "navigation",
                  agent::ValueKind values = agent::ValueKind::table) {
  auto net = std::make_shared<const agent::SpreadingNetwork>(
      agent::parse_network(sim::builtin_network_json(network)).value());
  sim::NavigationWorld world(*sim::builtin_map(map_name));
  const auto binding = agent::WorldBinding::bind(net->network(), world).value();
  agent::LearnerParams params;
  params.values = values;
  agent::Agent a(agent::make_learner(kind, net, params, 7), 7);
  // Learn a little first, so test episodes run a learned policy.
  for (int e = 0; e < 50; ++e) a.run_episode(world, binding, agent::EpisodeMode::train);
  std::size_t ticks = 0, episodes = 0, decisions = 0;
  std::uint64_t k = 1000;
  for (auto _ : state) {
    const auto r = direct ? agent::run_episode_on(a.policy(), world, binding, agent::mix_seed(7, k++), mode)
                          : a.run_episode(world, binding, mode);
    ticks += r.ticks;
    decisions += r.decisions;
    ++episodes;
    benchmark::DoNotOptimize(r.reward);
  }
  state.counters["ticks_per_s"] = benchmark::Counter(static_cast<double>(ticks), benchmark::Counter::kIsRate);
  state.counters["episodes_per_s"] = benchmark::Counter(static_cast<double>(episodes), benchmark::Counter::kIsRate);
  state.counters["ticks_per_episode"] = static_cast<double>(ticks) / static_cast<double>(episodes);
  state.counters["decisions_per_episode"] = static_cast<double>(decisions) / static_cast<double>(episodes);
}

void BM_SanRlTrainPaper(benchmark::State& s) { run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::train); }
void BM_SanRlTrainPaperDirect(benchmark::State& s) {
  run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::train, true);
}
void BM_SanRlTestPaper(benchmark::State& s) { run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::test); }
void BM_SanRlTestFig6(benchmark::State& s) { run_episodes(s, "fig6", agent::LearnerKind::san_rl, agent::EpisodeMode::test); }
void BM_QLearningTrainPaper(benchmark::State& s) {
  run_episodes(s, "paper", agent::LearnerKind::q_learning, agent::EpisodeMode::train);
}
void BM_SanRlTrainPaperContinuous(benchmark::State& s) {
  run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::train, false, "navigation-continuous");
}
void BM_SanRlTestPaperContinuous(benchmark::State& s) {
  run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::test, false, "navigation-continuous");
}
void BM_SanRlTestFig6Continuous(benchmark::State& s) {
  run_episodes(s, "fig6", agent::LearnerKind::san_rl, agent::EpisodeMode::test, false, "navigation-continuous");
}
void BM_SanRlTrainPaperContinuousLinear(benchmark::State& s) {
  run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::train, false, "navigation-continuous",
               agent::ValueKind::linear);
}
void BM_SanRlTestPaperContinuousLinear(benchmark::State& s) {
  run_episodes(s, "paper", agent::LearnerKind::san_rl, agent::EpisodeMode::test, false, "navigation-continuous",
               agent::ValueKind::linear);
}
BENCHMARK(BM_SanRlTrainPaper);
BENCHMARK(BM_SanRlTrainPaperContinuous);
BENCHMARK(BM_SanRlTestPaperContinuous);
BENCHMARK(BM_SanRlTestFig6Continuous);
BENCHMARK(BM_SanRlTrainPaperContinuousLinear);
BENCHMARK(BM_SanRlTestPaperContinuousLinear);
BENCHMARK(BM_SanRlTrainPaperDirect);
BENCHMARK(BM_SanRlTestPaper);
BENCHMARK(BM_SanRlTestFig6);
BENCHMARK(BM_QLearningTrainPaper);

}  // namespace

BENCHMARK_MAIN();
