#include "sim/navigation_world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace sanrl::sim {
namespace {

constexpr double k_degree = std::numbers::pi / 180;
// Simulated times are multiples of the tick; this absorbs their rounding when they are
// compared with a reload or an idle time.
constexpr double k_time_epsilon = 1e-9;

// The largest x with √x <= r. A squared distance compared with it decides exactly what the
// distance compared with r decides (√ is correctly rounded, so monotone), where r·r, rounded,
// may fall an ulp to either side and flip a robot standing exactly on a range.
double square_bound(double r) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  double x = r * r;
  if (!std::isfinite(x)) return x;
  while (x > 0 && std::sqrt(x) > r) x = std::nextafter(x, 0.0);
  for (double up = std::nextafter(x, inf); std::sqrt(up) <= r; up = std::nextafter(x, inf)) x = up;
  return x;
}

}  // namespace

const char* to_string(Outcome o) {
  switch (o) {
    case Outcome::running: return "running";
    case Outcome::reached: return "reached";
    case Outcome::dead: return "dead";
    case Outcome::timeout: return "timeout";
  }
  return "?";
}

std::optional<double> straight_line_time(const Map& map) {
  Map empty = map;
  empty.enemies.clear();
  NavigationWorld world(std::move(empty), 0.0);
  world.reset(0);
  world.start(k_go_to_target);
  while (!world.episode_over()) world.tick();
  if (world.outcome() != Outcome::reached) return std::nullopt;
  return world.time();
}

NavigationWorld::NavigationWorld(Map map, double min_time) : map_(std::move(map)), min_time_(min_time) {
  target_radius2_ = square_bound(map_.target_radius);
  sensor_range2_ = square_bound(map_.robot.sensor_range);
  for (const auto& e : map_.enemies) fire_range2_.push_back(square_bound(e.fire_range));
  const double max_turn_rate = map_.robot.max_turn_rate * k_degree;
  turn_limit_ = TurnLimit::of(max_turn_rate, map_.tick);
  vector_turns_ = max_turn_rate * map_.tick <= k_max_vector_turn;
  beta_ = rotation(map_.robot.hide_beta * k_degree);
  start_heading_ = rotation(map_.heading * k_degree);
  reset(0);
}

NavigationWorld::NavigationWorld(Map map) : NavigationWorld(std::move(map), 0.0) {
  const auto t = straight_line_time(map_);
  if (!t) throw std::invalid_argument("map \"" + map_.name + "\": GoToTarget cannot reach the target in time");
  min_time_ = *t;
}

void NavigationWorld::reset(std::uint64_t episode_seed) {
  rng_.reseed(episode_seed);
  pose_ = {map_.start, map_.heading * k_degree};
  heading_ = {start_heading_.cos, start_heading_.sin};
  heading_stale_ = false;
  health_ = 1;
  speed_factor_ = 1;
  time_ = 0;
  ticks_ = 0;
  hits_ = 0;
  outcome_ = Outcome::running;
  behaviour_.reset();
  behaviour_executable_ = true;
  behaviour_started_ = 0;
  halted_ = false;
  in_range_.assign(map_.enemies.size(), 0);
  next_shot_.assign(map_.enemies.size(), 0.0);  // loaded: the first shot may come at once
  shots_.clear();
  enemy_distance2_.assign(map_.enemies.size(), 0.0);  // sized once: sense() only writes it
  sense();
}

const Pose& NavigationWorld::pose() const {
  if (heading_stale_) {
    pose_.heading = std::atan2(heading_.y, heading_.x);
    if (pose_.heading == -std::numbers::pi) pose_.heading = std::numbers::pi;  // into (−π, π], as wrap_angle
    heading_stale_ = false;
  }
  return pose_;
}

void NavigationWorld::sense() {
  // Squared distances: a range is only compared with them.
  const auto distance2 = [&](const Vec2& p) {
    const double dx = p.x - pose_.position.x, dy = p.y - pose_.position.y;
    return dx * dx + dy * dy;
  };
  at_target_ = distance2(map_.target) <= target_radius2_;
  enemy_visible_ = false;
  for (std::size_t i = 0; i < map_.enemies.size(); ++i) {
    enemy_distance2_[i] = distance2(map_.enemies[i].position);
    enemy_visible_ = enemy_visible_ || enemy_distance2_[i] <= sensor_range2_;
  }
}

double NavigationWorld::sensor(std::size_t i) const {
  switch (i) {
    case k_enemy_distance: {
      double nearest2 = -1;
      for (double d2 : enemy_distance2_) nearest2 = nearest2 < 0 ? d2 : std::min(nearest2, d2);
      return nearest2 < 0 ? k_no_enemy_distance : std::sqrt(nearest2);
    }
    case k_in_fire_range:
      for (std::size_t e = 0; e < enemy_distance2_.size(); ++e)
        if (enemy_distance2_[e] <= fire_range2_[e]) return 1;
      return 0;
    case k_health: return health_;
    case k_target_distance: {
      const double dx = map_.target.x - pose_.position.x, dy = map_.target.y - pose_.position.y;
      return std::sqrt(dx * dx + dy * dy);
    }
    case k_time_left: return std::max(0.0, map_.time_limit - time_);
    default: throw std::out_of_range("NavigationWorld: no sensor " + std::to_string(i));
  }
}

bool NavigationWorld::executable(std::size_t behaviour) const {
  return behaviour == k_go_to_target ? !at_target_ : enemy_visible_;
}

void NavigationWorld::start(std::size_t behaviour) {
  if (behaviour > k_hide) throw std::out_of_range("NavigationWorld: no behaviour " + std::to_string(behaviour));
  behaviour_ = behaviour;
  behaviour_executable_ = executable(behaviour);
  behaviour_started_ = time_;
  halted_ = false;
}

void NavigationWorld::stop() {
  behaviour_.reset();
  halted_ = false;
}

Percept NavigationWorld::percept() const {
  Percept p{pose(), map_.target, {}};
  for (std::size_t i = 0; i < map_.enemies.size(); ++i)
    if (enemy_distance2_[i] <= sensor_range2_) p.enemies.push_back(map_.enemies[i].position);
  return p;
}

void NavigationWorld::move() {
  if (external_ || !vector_turns_) {
    // The controllers' angle form, integrated exactly.
    pose_ = integrate(pose(), command(), map_.tick);
    heading_ = {std::cos(pose_.heading), std::sin(pose_.heading)};
    return;
  }
  if (!behaviour_ || !behaviour_executable_) return;  // nothing runs, or idling: stand still
  Rotation turn;
  if (*behaviour_ == k_go_to_target) {
    turn = turn_toward(heading_, {map_.target.x - pose_.position.x, map_.target.y - pose_.position.y}, turn_limit_);
  } else {
    // Hide steers around the fire circle of the nearest enemy it sees, away from them all.
    Vec2 repulsion;
    double nearest2 = std::numeric_limits<double>::infinity(), fire_range = 0;
    for (std::size_t i = 0; i < map_.enemies.size(); ++i) {
      const double d2 = enemy_distance2_[i];
      if (d2 > sensor_range2_) continue;
      if (d2 > 0) {
        const double inverse = 1 / d2;
        repulsion.x += (pose_.position.x - map_.enemies[i].position.x) * inverse;
        repulsion.y += (pose_.position.y - map_.enemies[i].position.y) * inverse;
      }
      if (d2 < nearest2) {
        nearest2 = d2;
        fire_range = map_.enemies[i].fire_range;
      }
    }
    const Vec2 u = hide_direction(heading_, repulsion, nearest2, fire_range, beta_);
    turn = turn_toward_unit(heading_, u, turn_limit_);
  }
  arc_step(pose_.position, heading_, turn, map_.robot.speed * speed_factor_ * map_.tick);
  heading_stale_ = true;
}

VelocityCommand NavigationWorld::command() {
  if (external_) {
    const double v = map_.robot.speed * speed_factor_, w = map_.robot.max_turn_rate * k_degree;
    return {std::clamp(external_->linear, -v, v), std::clamp(external_->angular, -w, w)};
  }
  if (!behaviour_ || !behaviour_executable_) return {};  // nothing runs, or idling: stand still
  ControllerParams c;
  c.speed = map_.robot.speed * speed_factor_;
  c.max_turn_rate = map_.robot.max_turn_rate * k_degree;
  c.hide_beta = map_.robot.hide_beta * k_degree;
  c.tick = map_.tick;
  percept_.pose = pose();
  percept_.target = map_.target;
  percept_.enemies.clear();
  if (*behaviour_ == k_go_to_target) return go_to_target(percept_, c);
  // Hide steers around the fire circle of the nearest enemy it sees.
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < map_.enemies.size(); ++i) {
    const double d = std::sqrt(enemy_distance2_[i]);
    if (d > map_.robot.sensor_range) continue;
    percept_.enemies.push_back(map_.enemies[i].position);
    if (d < nearest) {
      nearest = d;
      c.fire_range = map_.enemies[i].fire_range;
    }
  }
  return hide(percept_, c);
}

void NavigationWorld::shoot() {
  for (std::size_t i = 0; i < map_.enemies.size(); ++i) {
    const Enemy& e = map_.enemies[i];
    in_range_[i] = enemy_distance2_[i] <= fire_range2_[i] ? 1 : 0;
    if (!in_range_[i] || time_ + k_time_epsilon < next_shot_[i]) continue;
    // A shot: the moment the robot is in range with the enemy's reload done.
    const double d = std::sqrt(enemy_distance2_[i]);
    const double p_hit = d > 0 ? std::min(e.hit_p_max, e.hit_k / d) : e.hit_p_max;
    const std::size_t k = shots_.size();
    const bool hit = forced_hits_ ? k < forced_hits_->size() && (*forced_hits_)[k] : rng_.bernoulli(p_hit);
    shots_.push_back({time_, i, hit, d, p_hit});
    next_shot_[i] = time_ + e.fire_interval;
    if (hit) {
      ++hits_;
      health_ -= map_.robot.hit_damage;
      speed_factor_ *= map_.robot.hit_slowdown;
    }
  }
}

void NavigationWorld::tick() {
  if (episode_over()) return;
  move();
  ++ticks_;
  time_ = static_cast<double>(ticks_) * map_.tick;
  sense();
  shoot();

  if (health_ < 0) {
    outcome_ = Outcome::dead;
  } else if (at_target_) {
    outcome_ = Outcome::reached;
  } else if (time_ + k_time_epsilon >= map_.time_limit) {
    outcome_ = Outcome::timeout;
  }

  if (behaviour_ && !halted_) {
    const bool done = !behaviour_executable_ ? time_ - behaviour_started_ + k_time_epsilon >= map_.idle_time
                                             : !executable(*behaviour_);  // AtTarget, or no enemy left in range
    if (done) {
      halted_ = true;
      behaviour_.reset();
    }
  }
}

bool NavigationWorld::run_ticks(const agent::WorldBinding& binding, agent::State& s, std::size_t& ticks,
                                std::size_t max_ticks) {
  return agent::run_ticks_on(*this, binding, s, ticks, max_ticks);
}

double NavigationWorld::reward_component(std::size_t i) const {
  return final_reward_component(i, outcome_, time_, health_, min_time_);
}

double NavigationWorld::final_reward_component(std::size_t i, Outcome outcome, double time, double health,
                                               double min_time) {
  if (i == k_time_component) {
    if (outcome != Outcome::reached) return -1;
    // At most 0: only a path faster than GoToTarget's own could make it positive.
    return std::clamp(1 - time / min_time, -1.0, 0.0);
  }
  if (outcome == Outcome::dead) return -1;
  return std::clamp(health - 1, -1.0, 0.0);  // health − 1, not −(1 − health): no −0 in the output
}

double NavigationWorld::reward_accrued(std::size_t i) const {
  if (episode_over()) return reward_component(i);
  // Reached this instant, with the health it has now.
  if (i == k_time_component) return std::clamp(1 - time_ / min_time_, -1.0, 0.0);
  return std::clamp(health_ - 1, -1.0, 0.0);
}

}  // namespace sanrl::sim
