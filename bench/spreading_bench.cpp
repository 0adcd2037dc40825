// The cost of spreading activation (docs/algorithm.md §2) and of a decision on random
// networks of N modules with about 10 module-to-module links each, against the floor one
// cycle cannot beat: a sparse matrix-vector product (CSR, double) over the same links, the
// network's successor, predecessor and conflictor links as an N×N matrix. A second floor
// puts as many nonzeros at random positions (the floor the first figures were measured by).
//
// Items processed are link traversals: links per cycle times cycles (the floor: nonzeros).
// Run with the console output, the binary ends with the ratio of each benchmark to the floor
// in the same run (CPU time; medians when --benchmark_repetitions is given).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_set>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <benchmark/benchmark.h>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spreading.hpp"
#include "agent/state.hpp"
#include "bench/network_generator.hpp"

namespace {

using namespace sanrl;

constexpr std::uint64_t k_seed = 20020101;
constexpr double k_epsilon = 0.1;
constexpr std::uint64_t k_state_attempts = 100;

using FloorMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// One network size: the network, a situation in which a decision can be made, and the
// floor matrix. Built once per N and shared by the benchmarks (they are called many times).
struct BenchCase {
  std::shared_ptr<const agent::SpreadingNetwork> network;
  agent::State state;
  std::vector<double> priorities;
  std::size_t links = 0;  // 2·successor + conflictor: every module-to-module link
  double links_per_module = 0;
  FloorMatrix floor;   // the network's links
  FloorMatrix random;  // as many nonzeros at random positions
};

// The first state (seeded) in which the selector can choose a module.
agent::State decidable_state(const std::shared_ptr<const agent::SpreadingNetwork>& network,
                             const std::vector<double>& priorities) {
  for (std::uint64_t attempt = 0; attempt < k_state_attempts; ++attempt) {
    auto s = bench::random_state(network->network(), agent::mix_seed(k_seed, 1 + attempt));
    agent::ActionSelector probe(network);
    probe.situate(s, priorities);
    agent::Rng rng(agent::mix_seed(k_seed, 1000 + attempt));
    if (probe.decide(k_epsilon, rng)) return s;
  }
  throw std::runtime_error("no state in which a module can be chosen");
}

// n×n, exactly `nonzeros` distinct random positions (Floyd's sampling; at most n²).
FloorMatrix random_sparse(std::size_t n, std::size_t nonzeros, std::uint64_t seed) {
  agent::Rng rng(seed);
  const std::uint64_t cells = static_cast<std::uint64_t>(n) * n;
  const std::uint64_t k = std::min<std::uint64_t>(nonzeros, cells);
  std::unordered_set<std::uint64_t> chosen;
  chosen.reserve(static_cast<std::size_t>(k));
  for (std::uint64_t j = cells - k; j < cells; ++j) {
    const auto t = rng.below(j + 1);
    chosen.insert(chosen.contains(t) ? j : t);
  }
  std::vector<std::uint64_t> cells_sorted(chosen.begin(), chosen.end());
  std::sort(cells_sorted.begin(), cells_sorted.end());  // the hash order is not portable
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(cells_sorted.size());
  for (auto cell : cells_sorted)
    triplets.emplace_back(static_cast<int>(cell / n), static_cast<int>(cell % n), rng.uniform());
  FloorMatrix a(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  a.setFromTriplets(triplets.begin(), triplets.end());
  a.makeCompressed();
  return a;
}

// The network's module-to-module links as an N×N matrix, row y holding the modules y takes
// activation from: x for a successor link x -> y (j ∈ a_x ∩ c_y), its predecessor link the
// other way, and x for a conflictor link x -> y (j ∈ c_x ∩ d_y). Links of two kinds between
// the same pair share one nonzero, so the floor has at most as many nonzeros as links.
FloorMatrix link_matrix(const agent::Network& net, std::uint64_t seed) {
  const std::size_t literals = 2 * net.conditions.size();
  std::vector<std::vector<std::uint32_t>> in_pre(literals), in_add(literals), in_del(literals);
  for (std::size_t x = 0; x < net.modules.size(); ++x) {
    for (auto j : net.modules[x].pre) in_pre[j].push_back(static_cast<std::uint32_t>(x));
    for (auto j : net.modules[x].add) in_add[j].push_back(static_cast<std::uint32_t>(x));
    for (auto j : net.modules[x].del) in_del[j].push_back(static_cast<std::uint32_t>(x));
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> cells;  // (row, column)
  for (std::size_t j = 0; j < literals; ++j) {
    for (auto x : in_add[j])
      for (auto y : in_pre[j])
        if (x != y) {
          cells.emplace_back(y, x);  // successor x -> y
          cells.emplace_back(x, y);  // predecessor y -> x
        }
    for (auto x : in_pre[j])
      for (auto y : in_del[j])
        if (x != y) cells.emplace_back(y, x);  // conflictor x -> y
  }
  std::sort(cells.begin(), cells.end());
  cells.erase(std::unique(cells.begin(), cells.end()), cells.end());
  agent::Rng rng(seed);
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(cells.size());
  for (auto [row, column] : cells)
    triplets.emplace_back(static_cast<int>(row), static_cast<int>(column), rng.uniform());
  const auto n = static_cast<Eigen::Index>(net.modules.size());
  FloorMatrix a(n, n);
  a.setFromTriplets(triplets.begin(), triplets.end());
  a.makeCompressed();
  return a;
}

const BenchCase& bench_case(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<BenchCase>> cases;
  auto& slot = cases[n];
  if (!slot) {
    auto c = std::make_unique<BenchCase>();
    bench::GeneratorParams params;
    params.modules = n;
    params.seed = k_seed;
    c->network = std::make_shared<const agent::SpreadingNetwork>(bench::random_network(params));
    c->priorities = c->network->network().default_priorities();
    c->state = decidable_state(c->network, c->priorities);
    c->links = 2 * c->network->successor_links() + c->network->conflictor_links();
    c->links_per_module = static_cast<double>(c->links) / static_cast<double>(n);
    c->floor = link_matrix(c->network->network(), agent::mix_seed(k_seed, 5));
    c->random = random_sparse(n, c->links, agent::mix_seed(k_seed, 2));
    slot = std::move(c);
  }
  return *slot;
}

void add_link_counters(benchmark::State& st, const BenchCase& c) {
  st.counters["links"] = static_cast<double>(c.links);
  st.counters["links_per_module"] = c.links_per_module;
}

std::size_t modules_of(const benchmark::State& st) { return static_cast<std::size_t>(st.range(0)); }

void BM_SpreadCycle(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  agent::ActionSelector selector(c.network);
  selector.situate(c.state, c.priorities);
  for (auto _ : st) {
    selector.spread_cycle();
    benchmark::DoNotOptimize(selector.activation().data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(c.links));
  add_link_counters(st, c);
}

// Each condition's truth drawn in (0, 1), so that both of its literals spread.
std::vector<double> fractional_truths(const BenchCase& c) {
  agent::Rng rng(agent::mix_seed(k_seed, 5));
  std::vector<double> truths(c.network->network().conditions.size());
  for (auto& t : truths) t = 0.05 + 0.9 * rng.uniform();
  return truths;
}

// The same cycle situated with truths (docs/algorithm.md §6): every weight is a
// multiplication; beside BM_SpreadCycle, what continuous conditions cost a cycle.
void BM_SpreadCycleTruths(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  agent::ActionSelector selector(c.network);
  selector.situate_truths(fractional_truths(c), c.priorities);
  for (auto _ : st) {
    selector.spread_cycle();
    benchmark::DoNotOptimize(selector.activation().data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(c.links));
  add_link_counters(st, c);
}

// What fixing a decision's inputs costs, boolean and with truths (every decision pays it once).
void BM_Situate(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  agent::ActionSelector selector(c.network);
  for (auto _ : st) {
    selector.situate(c.state, c.priorities);
    benchmark::ClobberMemory();
  }
  add_link_counters(st, c);
}
void BM_SituateTruths(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  agent::ActionSelector selector(c.network);
  const auto truths = fractional_truths(c);
  for (auto _ : st) {
    selector.situate_truths(truths, c.priorities);
    benchmark::ClobberMemory();
  }
  add_link_counters(st, c);
}

// One decision from the activations the previous one left, as an agent runs.
void BM_Decision(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  agent::ActionSelector selector(c.network);
  selector.situate(c.state, c.priorities);
  agent::Rng rng(agent::mix_seed(k_seed, 3));
  std::int64_t cycles = 0;
  for (auto _ : st) {
    auto selection = selector.decide(k_epsilon, rng);
    if (!selection) {
      st.SkipWithError("no module was chosen");
      break;
    }
    cycles += static_cast<std::int64_t>(selection->cycles);
    benchmark::DoNotOptimize(selection);
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(cycles * static_cast<std::int64_t>(c.links));
  st.counters["cycles_per_decision"] = benchmark::Counter(static_cast<double>(cycles), benchmark::Counter::kAvgIterations);
  add_link_counters(st, c);
}

void sparse_mat_vec(benchmark::State& st, const BenchCase& c, const FloorMatrix& a) {
  const auto n = a.rows();
  agent::Rng rng(agent::mix_seed(k_seed, 4));
  Eigen::VectorXd x(n), y = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = rng.uniform();
  for (auto _ : st) {
    y.noalias() = a * x;
    benchmark::DoNotOptimize(y.data());
    benchmark::ClobberMemory();
  }
  st.SetItemsProcessed(st.iterations() * static_cast<std::int64_t>(a.nonZeros()));
  st.counters["nonzeros"] = static_cast<double>(a.nonZeros());
  add_link_counters(st, c);
}

void BM_SparseMatVecFloor(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  sparse_mat_vec(st, c, c.floor);
}

void BM_SparseMatVecRandom(benchmark::State& st) {
  const auto& c = bench_case(modules_of(st));
  sparse_mat_vec(st, c, c.random);
}

void module_counts(benchmark::internal::Benchmark* b) {
  for (std::int64_t n : {10, 100, 1000, 10000}) b->Arg(n);
}

// The console output, then per N each benchmark's CPU time over the floor's in this run.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& run : runs) {
      if (run.error_occurred) continue;
      const bool median = run.run_type == Run::RT_Aggregate && run.aggregate_name == "median";
      if (run.run_type == Run::RT_Aggregate && !median) continue;
      auto& slot = cpu_seconds_[run.run_name.args][run.run_name.function_name];
      // A median replaces the repetitions it summarises.
      if (median || !slot.from_median)
        slot = {run.GetAdjustedCPUTime() / benchmark::GetTimeUnitMultiplier(run.time_unit), median};
    }
  }

  void Finalize() override {
    ConsoleReporter::Finalize();
    std::printf("\nCPU time per benchmark / BM_SparseMatVecFloor (the same links), same run:\n");
    for (const auto& [args, times] : cpu_seconds_) {
      auto floor = times.find("BM_SparseMatVecFloor");
      if (floor == times.end()) continue;
      for (const auto& [name, time] : times)
        if (name != floor->first)
          std::printf("  N=%-6s %-22s %6.2f\n", args.c_str(), name.c_str(), time.seconds / floor->second.seconds);
    }
  }

 private:
  struct Time {
    double seconds = 0;
    bool from_median = false;
  };
  std::map<std::string, std::map<std::string, Time>> cpu_seconds_;
};

}  // namespace

BENCHMARK(BM_SpreadCycle)->Apply(module_counts);
BENCHMARK(BM_Decision)->Apply(module_counts);
BENCHMARK(BM_SpreadCycleTruths)->Apply(module_counts);
BENCHMARK(BM_Situate)->Apply(module_counts);
BENCHMARK(BM_SituateTruths)->Apply(module_counts);
BENCHMARK(BM_SparseMatVecFloor)->Apply(module_counts);
BENCHMARK(BM_SparseMatVecRandom)->Apply(module_counts);

int main(int argc, char** argv) {
  // Other formats (bench/ratios.sh reads JSON) stay as the library writes them. Looked for
  // before Initialize, which takes the library's flags out of argv.
  bool console = true;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg(argv[i]);
    if (arg.starts_with("--benchmark_format=") && arg != "--benchmark_format=console") console = false;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  if (console) {
    RatioReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  benchmark::Shutdown();
  return 0;
}
