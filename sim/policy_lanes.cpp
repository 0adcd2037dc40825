#include "sim/policy_lanes.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <emmintrin.h>
#include <limits>
#include <stdexcept>

namespace sanrl::sim {
namespace {

// As in navigation_world.cpp: simulated times are multiples of the tick.
constexpr double k_time_epsilon = 1e-9;
// agent::EpisodeLimits' default guard.
constexpr std::size_t k_max_ticks = 10'000'000;

// Two lanes' doubles in one SSE2 register, with the arithmetic the scalar step uses: each
// operation is the same IEEE operation on both, so a lane gets the doubles it would alone.
struct Pair {
  __m128d v;
};
struct Mask {
  __m128d v;  // all ones where true
};
Pair splat(double a) { return {_mm_set1_pd(a)}; }
Pair load(const double* p) { return {_mm_loadu_pd(p)}; }
void store(double* p, Pair a) { _mm_storeu_pd(p, a.v); }
Pair operator+(Pair a, Pair b) { return {_mm_add_pd(a.v, b.v)}; }
Pair operator-(Pair a, Pair b) { return {_mm_sub_pd(a.v, b.v)}; }
Pair operator*(Pair a, Pair b) { return {_mm_mul_pd(a.v, b.v)}; }
Pair operator+(double a, Pair b) { return splat(a) + b; }
Pair operator-(double a, Pair b) { return splat(a) - b; }
Pair operator*(double a, Pair b) { return splat(a) * b; }
Pair operator*(Pair a, double b) { return a * splat(b); }
Pair negate(Pair a) { return {_mm_xor_pd(a.v, _mm_set1_pd(-0.0))}; }  // exact, as unary minus
Pair select(Mask m, Pair a, Pair b) { return {_mm_or_pd(_mm_and_pd(m.v, a.v), _mm_andnot_pd(m.v, b.v))}; }

}  // namespace

PolicyLanes::PolicyLanes(const NavigationWorld& world, std::array<std::size_t, 2> behaviour_when)
    : behaviour_when_(behaviour_when) {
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
  distance2_.assign(enemies_.size(), Doubles{});
  next_shot_.assign(enemies_.size(), Doubles{});
  // Lanes without an episode stand at the start (they are stepped with the others, unused).
  x_.fill(start_.x);
  y_.fill(start_.y);
  hx_.fill(start_heading_.x);
  hy_.fill(start_heading_.y);
}

// NavigationWorld::reset, then the first decision of run_episode_on.
void PolicyLanes::reset(std::size_t l, std::size_t episode, std::uint64_t seed) {
  Lane& lane = lanes_[l];
  lane = Lane{};
  lane.active = true;
  lane.episode = episode;
  x_[l] = start_.x;
  y_[l] = start_.y;
  hx_[l] = start_heading_.x;
  hy_[l] = start_heading_.y;
  step_[l] = speed_ * lane.speed_factor * tick_;
  ticks_[l] = 0;
  for (auto& next_shot : next_shot_) next_shot[l] = 0;  // loaded: the first shot may come at once
  rng_[l].reseed(seed);
  sense_scalar(l);
  decide(l);
}

void PolicyLanes::sense_scalar(std::size_t l) {
  const auto distance2 = [&](const Vec2& p) {
    const double dx = p.x - x_[l], dy = p.y - y_[l];
    return dx * dx + dy * dy;
  };
  at_[l] = distance2(target_) <= target_radius2_ ? 1 : 0;
  bool visible = false;
  for (std::size_t i = 0; i < enemies_.size(); ++i) {
    distance2_[i][l] = distance2(enemies_[i].position);
    visible = visible || distance2_[i][l] <= sensor_range2_;
  }
  visible_[l] = visible ? 1 : 0;
}

unsigned PolicyLanes::sense_all() {
  const Pair one = splat(1), tick = splat(tick_), epsilon = splat(k_time_epsilon);
  unsigned attention = 0;
  for (std::size_t l = 0; l < k_lanes; l += 2) {
    const Pair x = load(&x_[l]), y = load(&y_[l]);
    const Pair ticks = load(&ticks_[l]) + one;
    store(&ticks_[l], ticks);
    const Pair time = ticks * tick;
    const Pair dx = splat(target_.x) - x, dy = splat(target_.y) - y;
    const Mask at{_mm_cmple_pd((dx * dx + dy * dy).v, splat(target_radius2_).v)};
    store(&at_[l], Pair{_mm_and_pd(at.v, one.v)});
    Mask visible{_mm_setzero_pd()}, due{_mm_setzero_pd()};
    for (std::size_t i = 0; i < enemies_.size(); ++i) {
      const EnemyData& e = enemies_[i];
      const Pair ex = splat(e.position.x) - x, ey = splat(e.position.y) - y;
      const Pair d2 = ex * ex + ey * ey;
      store(&distance2_[i][l], d2);
      visible.v = _mm_or_pd(visible.v, _mm_cmple_pd(d2.v, splat(sensor_range2_).v));
      // As NavigationWorld::shoot: in range, and the reload done.
      const __m128d reloaded = _mm_cmpnlt_pd((time + epsilon).v, load(&next_shot_[i][l]).v);
      due.v = _mm_or_pd(due.v, _mm_and_pd(_mm_cmple_pd(d2.v, splat(e.fire_range2).v), reloaded));
    }
    const Pair visible_01{_mm_and_pd(visible.v, one.v)};
    store(&visible_[l], visible_01);
    // Nothing happens on this tick when no shot is due, the robot is not at the target, the
    // time limit is ahead, the state is the one decided in, and the behaviour runs on
    // (GoToTarget, or Hide with an enemy in sight): the rest of tick would change nothing.
    const __m128d runs_on = _mm_or_pd(_mm_cmpneq_pd(load(&go_[l]).v, _mm_setzero_pd()),
                                      _mm_and_pd(_mm_cmpneq_pd(load(&hide_[l]).v, _mm_setzero_pd()), visible.v));
    __m128d quiet = _mm_andnot_pd(_mm_or_pd(due.v, at.v), runs_on);
    quiet = _mm_and_pd(quiet, _mm_cmplt_pd((time + epsilon).v, splat(time_limit_).v));
    quiet = _mm_and_pd(quiet, _mm_cmpeq_pd(load(&at_[l]).v, load(&state_at_[l]).v));
    quiet = _mm_and_pd(quiet, _mm_cmpeq_pd(visible_01.v, load(&state_enemy_[l]).v));
    quiet = _mm_and_pd(quiet, _mm_cmple_pd(ticks.v, splat(static_cast<double>(k_max_ticks)).v));
    attention |= static_cast<unsigned>(~_mm_movemask_pd(quiet) & 3) << l;
  }
  return attention;
}

// The policy's decision in the sensed state, and NavigationWorld::start.
void PolicyLanes::decide(std::size_t l) {
  Lane& lane = lanes_[l];
  const bool at = at_[l] != 0, enemy = visible_[l] != 0;
  lane.state_at_target = at;
  lane.state_enemy = enemy;
  if (enemy && !at && lane.decisions < 64) lane.enemy_decisions |= std::uint64_t{1} << lane.decisions;
  ++lane.decisions;
  const std::size_t b = behaviour_when_[enemy ? 1 : 0];
  lane.behaviour = static_cast<std::uint8_t>(b);
  lane.executable = b == k_go_to_target ? !at : enemy;
  lane.started = ticks_[l] * tick_;
  lane.halted = false;
  go_[l] = lane.behaviour == k_go_to_target && lane.executable ? 1 : 0;
  hide_[l] = lane.behaviour == k_hide && lane.executable ? 1 : 0;
  state_at_[l] = at ? 1 : 0;
  state_enemy_[l] = enemy ? 1 : 0;
}

// The direction Hide steers lanes l and l + 1 (NavigationWorld::move, hide_direction): around
// the fire circle of the nearest enemy seen, away from them all; from the distances the last
// sensing left.
template <class Pair>
std::pair<Pair, Pair> PolicyLanes::hide_direction_pair(std::size_t l, Pair x, Pair y, Pair hx, Pair hy) const {
  const Pair zero{_mm_setzero_pd()}, one = splat(1);
  Pair repulsion_x = zero, repulsion_y = zero, nearest2 = splat(std::numeric_limits<double>::infinity()),
       fire_range = zero;
  for (std::size_t i = 0; i < enemies_.size(); ++i) {
    const EnemyData& e = enemies_[i];
    const Pair d2 = load(&distance2_[i][l]);
    const __m128d seen = _mm_cmpngt_pd(d2.v, splat(sensor_range2_).v);  // not beyond the range
    const Mask repels{_mm_and_pd(seen, _mm_cmpgt_pd(d2.v, zero.v))};
    const Pair inverse{_mm_div_pd(one.v, d2.v)};
    repulsion_x = select(repels, repulsion_x + (x - splat(e.position.x)) * inverse, repulsion_x);
    repulsion_y = select(repels, repulsion_y + (y - splat(e.position.y)) * inverse, repulsion_y);
    const Mask nearer{_mm_and_pd(seen, _mm_cmplt_pd(d2.v, nearest2.v))};
    nearest2 = select(nearer, d2, nearest2);
    fire_range = select(nearer, splat(e.fire_range), fire_range);
  }
  // hide_direction: toward the enemies, against their repulsion (straight ahead when it is 0).
  const Pair r2 = repulsion_x * repulsion_x + repulsion_y * repulsion_y;
  const Mask no_repulsion{_mm_cmpeq_pd(r2.v, zero.v)};
  const Pair inverse = select(no_repulsion, zero, Pair{_mm_div_pd(one.v, _mm_sqrt_pd(r2.v))});
  const Pair toward_x = select(no_repulsion, hx, negate(repulsion_x) * inverse);
  const Pair toward_y = select(no_repulsion, hy, negate(repulsion_y) * inverse);
  // The tangent to the fire circle of the nearest (90° on or inside it), turned outward by β.
  const Pair tiny = splat(1e-24);
  const Pair nearest2_ = select(Mask{_mm_cmplt_pd(nearest2.v, tiny.v)}, tiny, nearest2);  // std::max
  const Pair fire2 = fire_range * fire_range;
  const Pair inverse_d{_mm_div_pd(one.v, _mm_sqrt_pd(nearest2_.v))};
  const Mask inside{_mm_cmpge_pd(fire2.v, nearest2_.v)};
  const Pair tangent_cos = select(inside, zero, Pair{_mm_sqrt_pd((nearest2_ - fire2).v)} * inverse_d);
  const Pair tangent_sin = select(inside, one, fire_range * inverse_d);
  const Pair offset_cos = tangent_cos * beta_.cos - tangent_sin * beta_.sin;
  const Pair offset_sin = tangent_sin * beta_.cos + tangent_cos * beta_.sin;
  // The side nearer the heading: left when the enemies are to its right, or dead ahead.
  const Mask go_left{_mm_cmple_pd((hx * toward_y - hy * toward_x).v, zero.v)};
  const Pair side_sin = select(go_left, offset_sin, negate(offset_sin));
  return {toward_x * offset_cos - toward_y * side_sin, toward_x * side_sin + toward_y * offset_cos};
}

// NavigationWorld::move, two lanes at a time (SSE2): the direction each behaviour steers
// (GoToTarget: the target's; Hide: hide_direction's), then turn_toward_unit and arc_step. The
// same operations as the scalar step, in the same order, so the same doubles; its branches
// become selects, and a lane that does not move keeps its pose.
void PolicyLanes::moves() {
  const Rotation max = turn_limit_.max_step;
  const Pair zero{_mm_setzero_pd()}, one = splat(1), max_cos = splat(max.cos), max_sin = splat(max.sin),
             right_sin = splat(-max.sin);
  for (std::size_t l = 0; l < k_lanes; l += 2) {
    const Pair x = load(&x_[l]), y = load(&y_[l]), hx = load(&hx_[l]), hy = load(&hy_[l]), step = load(&step_[l]);
    const Mask go{_mm_cmpneq_pd(load(&go_[l]).v, zero.v)}, hide{_mm_cmpneq_pd(load(&hide_[l]).v, zero.v)};
    const Mask moving{_mm_or_pd(go.v, hide.v)};
    if (_mm_movemask_pd(moving.v) == 0) continue;
    // turn_toward toward the target (a zero direction reads as east).
    const Pair dx = splat(target_.x) - x, dy = splat(target_.y) - y;
    const Pair length2 = dx * dx + dy * dy;
    const Pair inverse{_mm_div_pd(one.v, _mm_sqrt_pd(length2.v))};
    Pair ux = dx * inverse, uy = dy * inverse;
    // The rare cases are selected only where they occur: the selects cost as much as the rest.
    const Mask zero_length{_mm_cmpeq_pd(length2.v, zero.v)};
    if (_mm_movemask_pd(zero_length.v) != 0) {
      ux = select(zero_length, one, ux);
      uy = select(zero_length, zero, uy);
    }
    if (_mm_movemask_pd(hide.v) != 0) {
      const auto [hide_x, hide_y] = hide_direction_pair(l, x, y, hx, hy);
      ux = select(hide, hide_x, ux);
      uy = select(hide, hide_y, uy);
    }
    // turn_toward_unit: within one tick's reach, or the largest step to the side it lies on.
    const Pair onto_cos = hx * ux + hy * uy, onto_sin = hx * uy - hy * ux;
    const Mask within{_mm_cmpge_pd(onto_cos.v, max_cos.v)};
    Pair turn_cos = onto_cos, turn_sin = onto_sin;
    if (_mm_movemask_pd(within.v) != 3) {
      const Mask left{_mm_or_pd(_mm_cmpge_pd(onto_sin.v, zero.v),
                                _mm_and_pd(_mm_cmplt_pd(onto_cos.v, zero.v), _mm_cmpgt_pd(onto_sin.v, splat(-k_behind).v)))};
      turn_cos = select(within, onto_cos, max_cos);
      turn_sin = select(within, onto_sin, select(left, max_sin, right_sin));
    }
    // arc_step.
    const Pair q = 0.5 * (1 - turn_cos);
    const Pair along = step * arc_f(q), across = step * turn_sin * arc_g(q);
    const Pair new_x = x + (along * hx - across * hy), new_y = y + (along * hy + across * hx);
    Pair new_hx = hx * turn_cos - hy * turn_sin, new_hy = hx * turn_sin + hy * turn_cos;
    const Pair fix = 0.5 * (3 - (new_hx * new_hx + new_hy * new_hy));
    new_hx = new_hx * fix;
    new_hy = new_hy * fix;
    if (_mm_movemask_pd(moving.v) == 3) {
      store(&x_[l], new_x);
      store(&y_[l], new_y);
      store(&hx_[l], new_hx);
      store(&hy_[l], new_hy);
    } else {
      store(&x_[l], select(moving, new_x, x));
      store(&y_[l], select(moving, new_y, y));
      store(&hx_[l], select(moving, new_hx, hx));
      store(&hy_[l], select(moving, new_hy, hy));
    }
  }
}

bool PolicyLanes::settle(std::size_t l) {
  Lane& lane = lanes_[l];
  const bool at = at_[l] != 0, enemy = visible_[l] != 0;
  const double time = ticks_[l] * tick_;
  if (ticks_[l] > static_cast<double>(k_max_ticks)) throw std::runtime_error("episode exceeded its tick limit");
  // NavigationWorld::shoot.
  for (std::size_t i = 0; i < enemies_.size(); ++i) {
    const EnemyData& e = enemies_[i];
    const double d2 = distance2_[i][l];
    double& next_shot = next_shot_[i][l];
    if (!(d2 <= e.fire_range2) || time + k_time_epsilon < next_shot) continue;
    const double d = std::sqrt(d2);
    const double p_hit = d > 0 ? std::min(e.hit_p_max, e.hit_k / d) : e.hit_p_max;
    const bool hit = rng_[l].bernoulli(p_hit);
    next_shot = time + e.fire_interval;
    if (hit) {
      ++lane.hits;
      lane.health -= hit_damage_;
      lane.speed_factor *= hit_slowdown_;
      step_[l] = speed_ * lane.speed_factor * tick_;
    }
  }

  // The end of the episode, as NavigationWorld::tick decides it.
  if (lane.health < 0 || at || time + k_time_epsilon >= time_limit_) return true;

  if (lane.behaviour != k_none && !lane.halted) {
    const bool done = !lane.executable ? time - lane.started + k_time_epsilon >= idle_time_
                      : lane.behaviour == k_go_to_target ? at
                                                         : !enemy;
    if (done) {
      lane.halted = true;
      lane.behaviour = k_none;
      go_[l] = 0;
      hide_[l] = 0;
    }
  }
  // run_ticks_on: a decision when the behaviour halted or the sensed state changed.
  if (lane.halted || at != lane.state_at_target || enemy != lane.state_enemy) decide(l);
  return false;
}

void PolicyLanes::run(std::span<const std::uint64_t> world_seeds, std::span<LaneEpisode> out) {
  if (out.size() < world_seeds.size()) throw std::invalid_argument("PolicyLanes::run: too few results");
  const std::size_t n = world_seeds.size();
  std::size_t next = 0, active = 0;
  for (std::size_t l = 0; l < k_lanes; ++l) {
    lanes_[l].active = false;
    go_[l] = 0;
    hide_[l] = 0;
    if (next < n) {
      reset(l, next, world_seeds[next]);
      ++next;
      ++active;
    }
  }
  while (active > 0) {
    moves();
    for (unsigned attention = sense_all(); attention != 0; attention &= attention - 1) {
      const auto l = static_cast<std::size_t>(std::countr_zero(attention));
      if (!lanes_[l].active || !settle(l)) continue;
      const Lane& lane = lanes_[l];
      const bool at = at_[l] != 0;
      const Outcome outcome = lane.health < 0 ? Outcome::dead : at ? Outcome::reached : Outcome::timeout;
      out[lane.episode] = {outcome,    ticks_[l] * tick_, lane.health, lane.decisions, lane.hits,
                           static_cast<std::size_t>(ticks_[l]), lane.enemy_decisions};
      if (next < n) {
        reset(l, next, world_seeds[next]);
        ++next;
      } else {  // no episode left for this lane
        lanes_[l].active = false;
        go_[l] = 0;
        hide_[l] = 0;
        --active;
      }
    }
  }
}

}  // namespace sanrl::sim
