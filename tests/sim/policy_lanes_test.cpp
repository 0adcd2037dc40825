// The lanes (sim/policy_lanes.hpp) against the one-episode path: every episode's outcome,
// time, health, decisions, hits and ticks, bit for bit, whatever lane ran it and whenever
// its neighbours ended.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "agent/random.hpp"
#include "sim/policy_lanes.hpp"
#include "tests/sim/sim_helpers.hpp"

namespace sanrl::sim {
namespace {

using test::PolicyHarness;

// Four enemies around the line, a tight time limit and heavy hits: always-go's episodes end
// by death or at the target, after very different numbers of ticks; hide-when-enemy's at the
// time limit.
Map crowded_map() {
  Map m = test::open_map();
  m.name = "crowded";
  m = test::with_enemy(m, {6, 1.5});
  m = test::with_enemy(m, {10, -2});
  m = test::with_enemy(m, {14, 0.5});
  m = test::with_enemy(m, {10, 2});
  m.enemies[1].hit_p_max = 0.6;
  m.enemies[1].hit_k = 3;
  m.enemies[2].fire_interval = 0.5;
  m.robot.hit_damage = 0.35;
  m.time_limit = 11;
  return m;
}

// The target next to the start: every episode is over within a few ticks.
Map short_map() {
  Map m = test::with_enemy(test::open_map(), {1, 1});
  m.name = "short";
  m.target = {0.6, 0};
  return m;
}

void expect_lanes_match(FixedPolicyKind kind, const Map& map, std::size_t episodes, std::uint64_t seed) {
  SCOPED_TRACE(map.name + " " + std::string(to_string(kind)) + " " + std::to_string(episodes) + " episodes");
  PolicyHarness h(kind, map);
  ASSERT_TRUE(PolicyLanes::supports(h.world));
  const std::array<std::size_t, 2> when{k_go_to_target,
                                        kind == FixedPolicyKind::hide_when_enemy ? k_hide : k_go_to_target};
  std::vector<std::uint64_t> seeds;
  for (std::size_t i = 0; i < episodes; ++i) seeds.push_back(agent::mix_seed(agent::mix_seed(seed, i), 0));
  std::vector<LaneEpisode> lanes(episodes);
  PolicyLanes(h.world, when).run(seeds, lanes);

  std::size_t outcomes[4] = {};
  std::size_t min_ticks = static_cast<std::size_t>(-1), max_ticks = 0;
  for (std::size_t i = 0; i < episodes; ++i) {
    const auto r = h.run(agent::mix_seed(seed, i));
    const LaneEpisode& e = lanes[i];
    ASSERT_EQ(e.outcome, h.world.outcome()) << "episode " << i;
    ASSERT_EQ(e.time, h.world.time()) << "episode " << i;
    ASSERT_EQ(e.health, h.world.health()) << "episode " << i;
    ASSERT_EQ(e.decisions, r.decisions) << "episode " << i;
    ASSERT_EQ(e.hits, h.world.hits()) << "episode " << i;
    ASSERT_EQ(e.ticks, h.world.ticks()) << "episode " << i;
    for (std::size_t c = 0; c < 2; ++c)
      ASSERT_EQ(NavigationWorld::final_reward_component(c, e.outcome, e.time, e.health, h.world.min_time()),
                h.world.reward_component(c));
    ++outcomes[static_cast<int>(e.outcome)];
    min_ticks = std::min(min_ticks, e.ticks);
    max_ticks = std::max(max_ticks, e.ticks);
  }
  EXPECT_EQ(outcomes[static_cast<int>(Outcome::running)], 0u);
  if (map.name == "crowded" && episodes > 100) {  // the map does what it is for
    if (kind == FixedPolicyKind::always_go) {
      EXPECT_GT(outcomes[static_cast<int>(Outcome::dead)], 0u);
      EXPECT_GT(outcomes[static_cast<int>(Outcome::reached)], 0u);
      EXPECT_GT(max_ticks, 4 * min_ticks);
    } else {
      EXPECT_GT(outcomes[static_cast<int>(Outcome::timeout)], 0u);  // Hide circles till the limit
    }
  }
}

TEST(PolicyLanes, BuiltInMapsMatchTheOneEpisodePath) {
  for (const auto& name : builtin_map_names())
    for (const auto kind : {FixedPolicyKind::always_go, FixedPolicyKind::hide_when_enemy})
      expect_lanes_match(kind, *builtin_map(name), 301, 2002);
}

TEST(PolicyLanes, SeveralEnemiesAndUnequalEpisodesMatch) {
  for (const auto kind : {FixedPolicyKind::always_go, FixedPolicyKind::hide_when_enemy}) {
    expect_lanes_match(kind, crowded_map(), 997, 7);
    expect_lanes_match(kind, short_map(), 203, 11);
  }
}

TEST(PolicyLanes, FewerEpisodesThanLanes) {
  for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{3}})
    expect_lanes_match(FixedPolicyKind::hide_when_enemy, crowded_map(), n, 5);
}

}  // namespace
}  // namespace sanrl::sim
