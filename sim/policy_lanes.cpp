#include "sim/policy_lanes.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

namespace sanrl::sim {
namespace {

// As in navigation_world.cpp: simulated times are multiples of the tick.
constexpr double k_time_epsilon = 1e-9;
// agent::EpisodeLimits' default guard.
constexpr std::size_t k_max_ticks = 10'000'000;

}  // namespace

PolicyLanes::PolicyLanes(const NavigationWorld& world, std::array<std::size_t, 2> behaviour_when, std::size_t lanes)
    : behaviour_when_(behaviour_when), lanes_(std::max<std::size_t>(lanes, 1)) {
  if (!supports(world)) throw std::invalid_argument("PolicyLanes: the map's turns are too large for the lanes");
  for (const auto b : behaviour_when)
    if (b > k_hide) throw std::out_of_range("PolicyLanes: no behaviour " + std::to_string(b));
  const Map& map = world.map_;
  start_ = map.start;
  target_ = map.target;
  start_heading_ = {world.start_heading_.cos, world.start_heading_.sin};
  target_radius2_ = world.target_radius2_;
  sensor_range2_ = world.sensor_range2_;
  tick_ = map.tick;
  time_limit_ = map.time_limit;
  idle_time_ = map.idle_time;
  speed_ = map.robot.speed;
  hit_damage_ = map.robot.hit_damage;
  hit_slowdown_ = map.robot.hit_slowdown;
  turn_limit_ = world.turn_limit_;
  beta_ = world.beta_;
  for (std::size_t i = 0; i < map.enemies.size(); ++i) {
    const Enemy& e = map.enemies[i];
    enemies_.push_back({e.position, e.fire_range, world.fire_range2_[i], e.fire_interval, e.hit_k, e.hit_p_max});
  }
  distance2_.assign(lanes_ * enemies_.size(), 0.0);
  next_shot_.assign(lanes_ * enemies_.size(), 0.0);
  rng_.resize(lanes_);
}

// NavigationWorld::reset, then the first decision of run_episode_on.
void PolicyLanes::reset(Lane& lane, std::size_t episode, std::uint64_t seed) {
  const std::size_t slot = lane.slot;
  lane = Lane{};
  lane.slot = slot;
  lane.episode = episode;
  lane.position = start_;
  lane.heading = start_heading_;
  lane.step = speed_ * lane.speed_factor * tick_;
  rng_[slot].reseed(seed);
  std::fill_n(next_shot_.begin() + static_cast<std::ptrdiff_t>(slot * enemies_.size()), enemies_.size(), 0.0);
  sense(lane);
  decide(lane);
}

void PolicyLanes::sense(Lane& lane) {
  const auto distance2 = [&](const Vec2& p) {
    const double dx = p.x - lane.position.x, dy = p.y - lane.position.y;
    return dx * dx + dy * dy;
  };
  lane.at_target = distance2(target_) <= target_radius2_;
  bool visible = false;
  double* d2 = distance2_.data() + lane.slot * enemies_.size();
  for (std::size_t i = 0; i < enemies_.size(); ++i) {
    d2[i] = distance2(enemies_[i].position);
    visible = visible || d2[i] <= sensor_range2_;
  }
  lane.enemy = visible;
}

// The policy's decision in the sensed state, and NavigationWorld::start.
void PolicyLanes::decide(Lane& lane) {
  lane.state_at_target = lane.at_target;
  lane.state_enemy = lane.enemy;
  if (lane.enemy && !lane.at_target && lane.decisions < 64) lane.enemy_decisions |= std::uint64_t{1} << lane.decisions;
  ++lane.decisions;
  const std::size_t b = behaviour_when_[lane.enemy ? 1 : 0];
  lane.behaviour = static_cast<std::uint8_t>(b);
  lane.executable = b == k_go_to_target ? !lane.at_target : lane.enemy;
  lane.started = lane.time;
  lane.halted = false;
}

// NavigationWorld::move on the unit-vector path.
void PolicyLanes::move(Lane& lane) const {
  if (lane.behaviour == k_none || !lane.executable) return;  // nothing runs, or idling: stand still
  Rotation turn;
  if (lane.behaviour == k_go_to_target) {
    turn = turn_toward(lane.heading, {target_.x - lane.position.x, target_.y - lane.position.y}, turn_limit_);
  } else {
    Vec2 repulsion;
    double nearest2 = std::numeric_limits<double>::infinity(), fire_range = 0;
    const double* d2s = distance2_.data() + lane.slot * enemies_.size();
    for (std::size_t i = 0; i < enemies_.size(); ++i) {
      const double d2 = d2s[i];
      if (d2 > sensor_range2_) continue;
      if (d2 > 0) {
        const double inverse = 1 / d2;
        repulsion.x += (lane.position.x - enemies_[i].position.x) * inverse;
        repulsion.y += (lane.position.y - enemies_[i].position.y) * inverse;
      }
      if (d2 < nearest2) {
        nearest2 = d2;
        fire_range = enemies_[i].fire_range;
      }
    }
    const Vec2 u = hide_direction(lane.heading, repulsion, nearest2, fire_range, beta_);
    turn = turn_toward_unit(lane.heading, u, turn_limit_);
  }
  arc_step(lane.position, lane.heading, turn, lane.step);
}

bool PolicyLanes::after_move(Lane& lane) {
  ++lane.ticks;
  if (lane.ticks > k_max_ticks) throw std::runtime_error("episode exceeded its tick limit");
  lane.time = static_cast<double>(lane.ticks) * tick_;
  sense(lane);

  // NavigationWorld::shoot.
  const double* d2 = distance2_.data() + lane.slot * enemies_.size();
  double* next_shot = next_shot_.data() + lane.slot * enemies_.size();
  for (std::size_t i = 0; i < enemies_.size(); ++i) {
    const EnemyData& e = enemies_[i];
    if (!(d2[i] <= e.fire_range2) || lane.time + k_time_epsilon < next_shot[i]) continue;
    const double d = std::sqrt(d2[i]);
    const double p_hit = d > 0 ? std::min(e.hit_p_max, e.hit_k / d) : e.hit_p_max;
    const bool hit = rng_[lane.slot].bernoulli(p_hit);
    next_shot[i] = lane.time + e.fire_interval;
    if (hit) {
      ++lane.hits;
      lane.health -= hit_damage_;
      lane.speed_factor *= hit_slowdown_;
      lane.step = speed_ * lane.speed_factor * tick_;
    }
  }

  // The end of the episode, as NavigationWorld::tick decides it.
  if (lane.health < 0 || lane.at_target || lane.time + k_time_epsilon >= time_limit_) return true;

  if (lane.behaviour != k_none && !lane.halted) {
    const bool done = !lane.executable ? lane.time - lane.started + k_time_epsilon >= idle_time_
                      : lane.behaviour == k_go_to_target ? lane.at_target
                                                         : !lane.enemy;
    if (done) {
      lane.halted = true;
      lane.behaviour = k_none;
    }
  }
  // run_ticks_on: a decision when the behaviour halted or the sensed state changed.
  if (lane.halted || lane.at_target != lane.state_at_target || lane.enemy != lane.state_enemy) decide(lane);
  return false;
}

void PolicyLanes::run(std::span<const std::uint64_t> world_seeds, std::span<LaneEpisode> out) {
  if (out.size() < world_seeds.size()) throw std::invalid_argument("PolicyLanes::run: too few results");
  const std::size_t n = world_seeds.size();
  std::vector<Lane> lanes(std::min(lanes_, n));
  std::size_t next = 0;
  for (std::size_t l = 0; l < lanes.size(); ++l) {
    lanes[l].slot = l;
    reset(lanes[l], next, world_seeds[next]);
    ++next;
  }
  std::size_t active = lanes.size();
  while (active > 0) {
    // All moves first: the lanes' chains are independent, so they overlap.
    for (std::size_t l = 0; l < active; ++l) move(lanes[l]);
    for (std::size_t l = 0; l < active;) {
      Lane& lane = lanes[l];
      if (!after_move(lane)) {
        ++l;
        continue;
      }
      const Outcome outcome = lane.health < 0 ? Outcome::dead
                              : lane.at_target ? Outcome::reached
                                               : Outcome::timeout;
      out[lane.episode] = {outcome, lane.time, lane.health, lane.decisions, lane.hits, lane.ticks,
                           lane.enemy_decisions};
      if (next < n) {
        reset(lane, next, world_seeds[next]);
        ++next;
        ++l;
      } else {
        // No episode left for this lane: the last active lane takes its place (its move of
        // this round is done; its after_move is still to come, at index l).
        --active;
        std::swap(lane, lanes[active]);
      }
    }
  }
}

}  // namespace sanrl::sim
