#pragma once
// Maps and runners shared by the sim suites.
#include <cmath>
#include <cstddef>
#include <memory>
#include <vector>

#include "agent/episode.hpp"
#include "agent/network.hpp"
#include "agent/spreading.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "sim/policies.hpp"

namespace sanrl::sim::test {

// Start (0, 0) heading east, target (20, 0), the defaults of map.hpp, no enemies.
inline Map open_map() {
  Map m;
  m.name = "open";
  m.target = {20, 0};
  return m;
}

inline Map with_enemy(Map m, Vec2 at) {
  Enemy e;
  e.position = at;
  m.enemies.push_back(e);
  return m;
}

inline double distance(const Vec2& a, const Vec2& b) { return std::hypot(a.x - b.x, a.y - b.y); }

inline std::shared_ptr<const agent::SpreadingNetwork> navigation_network() {
  return std::make_shared<const agent::SpreadingNetwork>(
      agent::parse_network(builtin_network_json("navigation")).value());
}

// Ticks the world with one behaviour running (or none) until it halts, the episode ends, or
// max_ticks pass; returns the ticks run.
inline std::size_t run_until_halted(NavigationWorld& w, std::size_t max_ticks = 100'000) {
  std::size_t n = 0;
  while (!w.halted() && !w.episode_over() && n < max_ticks) {
    w.tick();
    ++n;
  }
  return n;
}

// A fixed policy through agent::run_episode, as the learners run.
struct PolicyHarness {
  std::shared_ptr<const agent::SpreadingNetwork> net = navigation_network();
  FixedPolicy policy;
  NavigationWorld world;
  agent::WorldBinding binding;

  PolicyHarness(FixedPolicyKind kind, Map map)
      : policy(net, kind), world(std::move(map)), binding(agent::WorldBinding::bind(net->network(), world).value()) {}

  agent::EpisodeResult run(std::uint64_t seed, agent::EpisodeObserver* observer = nullptr) {
    return agent::run_episode(policy, world, binding, seed, agent::EpisodeMode::test, observer);
  }
};

}  // namespace sanrl::sim::test
