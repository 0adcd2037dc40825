// Every core, the same result (experiments/parallel.hpp): the pool runs each item once, keeps
// the slots in index order, hands each thread a state of its own and rethrows the failing
// item's exception; and the experiments built on it give the same bits for any thread count.
#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "experiments/evaluate.hpp"
#include "experiments/learning_curve.hpp"
#include "experiments/parallel.hpp"
#include "experiments/render/render.hpp"
#include "experiments/reproduce.hpp"
#include "sim/map.hpp"
#include "sim/symbolic_world.hpp"

namespace {

using namespace sanrl::experiments;
namespace agent = sanrl::agent;
namespace sim = sanrl::sim;

TEST(Parallel, EveryItemOnceAndTheResultsInIndexOrder) {
  for (const std::size_t threads : {0U, 1U, 2U, 7U}) {
    std::vector<std::atomic<int>> runs(100);
    const auto squares = parallel_map<std::size_t>(100, threads, [&](std::size_t i) {
      ++runs[i];
      return i * i;
    });
    for (std::size_t i = 0; i < 100; ++i) {
      EXPECT_EQ(runs[i], 1) << i;
      EXPECT_EQ(squares[i], i * i) << i;
    }
  }
  EXPECT_TRUE(parallel_map<int>(0, 4, [](std::size_t) { return 1; }).empty());
  EXPECT_GE(default_threads(), 1U);
  EXPECT_LE(default_threads(), k_max_threads);
}

TEST(Parallel, EachThreadHasAStateOfItsOwn) {
  std::mutex m;
  std::map<std::thread::id, int> state_of;  // the state each thread's items saw
  std::set<int> states_seen;
  std::atomic<int> states{0};
  parallel_for(
      40, 3, [&] { return ++states; },
      [&](int& state, std::size_t) {
        const std::scoped_lock lock(m);
        const auto [it, first] = state_of.emplace(std::this_thread::get_id(), state);
        EXPECT_EQ(it->second, state) << "a thread keeps its state";
        if (first) {
          EXPECT_TRUE(states_seen.insert(state).second) << "no two threads share one";
        }
      });
  EXPECT_LE(states, 3);
  EXPECT_GE(states, 1);
}

TEST(Parallel, TheFailingItemsExceptionComesBack) {
  for (const std::size_t threads : {1U, 4U}) {
    try {
      parallel_for(50, threads, [](std::size_t i) {
        if (i == 17) throw std::runtime_error("item 17");
      });
      ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 17");
    }
  }
  EXPECT_THROW(parallel_for(5, 2, []() -> int { throw std::length_error("no state"); }, [](int, std::size_t) {}),
               std::length_error);
}

// The episodes of a fixed policy in blocks over threads: slot i is episode i, seeded
// mix_seed(seed, i), whatever thread ran its block. More episodes than one block.
TEST(Parallel, AFixedPolicysEpisodesAreTheSameForAnyThreadCount) {
  const auto paper = *sim::builtin_map("paper");
  const std::size_t n = 2 * k_policy_block + 100;
  const auto one = run_policy(paper, sim::FixedPolicyKind::hide_when_enemy, n, 3, 1);
  const auto three = run_policy(paper, sim::FixedPolicyKind::hide_when_enemy, n, 3, 3);
  ASSERT_EQ(one.size(), n);
  ASSERT_EQ(three.size(), n);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(one[i].components, three[i].components) << i;
    EXPECT_EQ(one[i].time, three[i].time) << i;
    EXPECT_EQ(one[i].hits, three[i].hits) << i;
  }
  const auto a = to_json(evaluate_policy(paper, "always-go", {1.0, 1.2}, n, 8, 1));
  const auto b = to_json(evaluate_policy(paper, "always-go", {1.0, 1.2}, n, 8, 2));
  EXPECT_EQ(a.dump(), b.dump());
}

TEST(Parallel, TrainingRunsAreTheSameOnThreadsAsOneAfterAnother) {
  const auto domain = sim::builtin_symbolic_domain("jobs").value();
  const auto net = std::make_shared<const agent::SpreadingNetwork>(domain.network);
  sim::SymbolicWorld world(domain);
  const auto binding = agent::WorldBinding::bind(net->network(), world).value();
  const auto params = agent::default_params(agent::LearnerKind::san_rl);
  const CurveSchedule schedule{20, 5, 2};
  const auto in_turn = train_runs(agent::LearnerKind::san_rl, net, params, 3, 42, world, binding, schedule);
  std::vector<std::vector<double>> tested(3);  // a hook writes its own run's slot
  CurveHooks hooks;
  hooks.block_test = [&](agent::Agent& a, agent::World& w, std::size_t r, std::size_t b) {
    tested[r].push_back(mean_test_reward(a.learner(), w, binding, domain.network.default_priorities(), r * 100 + b, 3));
    return tested[r].back();
  };
  const WorldFactory make = [&]() -> std::unique_ptr<agent::World> {
    return std::make_unique<sim::SymbolicWorld>(domain);
  };
  const auto threaded = train_runs(agent::LearnerKind::san_rl, net, params, 3, 42, make, binding, schedule, {}, 2);
  ASSERT_EQ(threaded.size(), 3U);
  for (std::size_t r = 0; r < 3; ++r) {
    EXPECT_EQ(threaded[r].block_means, in_turn[r].block_means) << r;
    EXPECT_EQ(threaded[r].wasted, in_turn[r].wasted) << r;
    EXPECT_EQ(threaded[r].decisions, in_turn[r].decisions) << r;
  }
  const auto with_hook = train_runs(agent::LearnerKind::san_rl, net, params, 3, 42, make, binding, {20, 5, 0}, hooks, 3);
  for (std::size_t r = 0; r < 3; ++r) EXPECT_EQ(with_hook[r].block_means, tested[r]) << r;
}

// A whole study (jobs: the cheapest domain) rendered: the same report with 1 and 3 threads.
TEST(Parallel, AStudysReportIsTheSameForAnyThreadCount) {
  ReproduceOptions o;
  o.runs = 3;
  o.train_episodes = 20;
  o.study_episodes = 3;
  auto with = [&](std::size_t threads) {
    o.threads = threads;
    return reproduce({"jobs", {}, false, true, {}}, o);
  };
  const auto one = with(1), three = with(3);
  EXPECT_EQ(one.report.dump(), three.report.dump());
  ASSERT_EQ(one.files.size(), three.files.size());
  for (std::size_t f = 0; f < one.files.size(); ++f) EXPECT_EQ(one.files[f], three.files[f]) << one.files[f].first;
}

}  // namespace
