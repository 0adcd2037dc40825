#include "experiments/navigation.hpp"

#include <algorithm>
#include <array>
#include <optional>
#include <cmath>
#include <iterator>
#include <memory>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "agent/agent.hpp"
#include "agent/network.hpp"
#include "agent/spreading.hpp"
#include "experiments/learning_curve.hpp"
#include "experiments/parallel.hpp"
#include "experiments/priority_guard.hpp"
#include "sim/navigation_world.hpp"
#include "sim/policies.hpp"
#include "sim/policy_lanes.hpp"

namespace sanrl::experiments {
namespace {

using agent::EpisodeMode;
using sim::Outcome;

constexpr const char* k_learner_names[] = {"san-rl", "q-learning", "san-rl-vector"};
constexpr const char* k_learner_keys[] = {"san_rl", "q_learning", "san_rl_vector"};
constexpr agent::LearnerKind k_learners[] = {agent::LearnerKind::san_rl, agent::LearnerKind::q_learning,
                                             agent::LearnerKind::san_rl_vector};
constexpr std::size_t k_san = 0, k_vector = 2;
// Seed streams of the experiments, each mixed with the reproduction's seed, so that adding
// an experiment never shifts another's seeds.
constexpr std::uint64_t k_learning_stream = 1, k_before_stream = 2, k_policy_stream = 3, k_figure_stream = 4,
                        k_sweep_stream = 5, k_retrain_stream = 6;
// The sweep: each goal's priority from 0.5 in steps of 0.1, the other at 1.0.
constexpr std::size_t k_steps = 16;

std::unique_ptr<agent::Policy> make_fixed_policy(std::string_view name,
                                                  std::shared_ptr<const agent::SpreadingNetwork> net) {
  return std::make_unique<sim::FixedPolicy>(std::move(net), *sim::fixed_policy_from_string(name));
}

// A navigation world with its binding to the built-in network.
struct BoundWorld {
  sim::NavigationWorld world;
  agent::WorldBinding binding;
  BoundWorld(const sim::Map& map, const agent::Network& net)
      : world(map), binding(agent::WorldBinding::bind(net, world).value()) {}
};

// A fixed policy's test episode on the paper map, with SAN-RL's targets γ^i r of the decisions
// it took in {Enemy} (Figure 5's levels and the discount bias).
struct LevelEpisode {
  PolicyEpisode episode;
  std::vector<double> enemy_targets;
};

// Episodes first..end-1 of a fixed policy's agent seeded agent_seed, as the loop below runs
// them (agent::Agent, a DecisionLog), stepped in lanes (sim::PolicyLanes); nullopt when the
// lanes cannot run them (then that loop does), or an episode took more decisions than the
// lanes record.
std::optional<std::vector<LevelEpisode>> level_in_lanes(std::string_view name,
                                                        const std::shared_ptr<const agent::SpreadingNetwork>& net,
                                                        const BoundWorld& w, std::uint64_t agent_seed,
                                                        std::size_t first, std::size_t end, double gamma,
                                                        const agent::State& enemy_state) {
  const auto policy = make_fixed_policy(name, net);
  const auto& network = policy->network();
  auto conditions = w.binding.condition;
  std::sort(conditions.begin(), conditions.end());
  // The lanes decide on the world's AtTarget and Enemy, and log a decision in {Enemy}.
  if (!sim::PolicyLanes::supports(w.world) || conditions != std::vector<std::size_t>{sim::k_at_target, sim::k_enemy})
    return std::nullopt;
  const agent::State no_enemy(network.conditions.size());
  for (std::size_t c = 0; c < network.conditions.size(); ++c)
    if (enemy_state.condition(c) != (w.binding.condition[c] == sim::k_enemy)) return std::nullopt;
  std::array<std::size_t, 2> when{};
  for (const auto* s : {&no_enemy, &enemy_state}) {
    const auto module = policy->greedy_choice(*s);
    if (!module) return std::nullopt;
    when[s == &enemy_state ? 1 : 0] = w.binding.behaviour[*module];
  }
  // Agent::run_episode seeds episode e mix_seed(agent_seed, e); run_episode the world with stream 0.
  std::vector<std::uint64_t> seeds;
  for (std::size_t e = first; e < end; ++e) seeds.push_back(agent::mix_seed(agent::mix_seed(agent_seed, e), 0));
  std::vector<sim::LaneEpisode> episodes(seeds.size());
  sim::PolicyLanes(w.world, when).run(seeds, episodes);
  const auto priorities = policy->priorities();
  std::vector<LevelEpisode> out;
  for (const auto& e : episodes) {
    if (e.decisions > 64) return std::nullopt;
    LevelEpisode episode{{{}, e.outcome, e.time, e.decisions, e.hits}, {}};
    for (const auto c : w.binding.component)
      episode.episode.components.push_back(
          sim::NavigationWorld::final_reward_component(c, e.outcome, e.time, e.health, w.world.min_time()));
    const double reward = agent::combine_reward(episode.episode.components, priorities);
    for (std::size_t k = 0; k < e.decisions; ++k)
      if ((e.enemy_decisions >> k) & 1)
        episode.enemy_targets.push_back(std::pow(gamma, static_cast<double>(e.decisions - 1 - k)) * reward);
    out.push_back(std::move(episode));
  }
  return out;
}

// An empty Q-table's test episode.
struct BeforeEpisode {
  double reward = 0, wasted = 0, decisions = 0;
  bool reached = false;
};

// Outcomes counted over a run's (or a block's) episodes on fig6.
struct Tally {
  std::size_t reached = 0, dead = 0, episodes = 0;
};

// Records the robot's path and where it was hit.
class TrajectoryRecorder final : public agent::EpisodeObserver {
 public:
  explicit TrajectoryRecorder(const sim::NavigationWorld& world) : world_(world) {}
  void on_tick(const agent::World&) override {
    if (points.empty()) points.push_back(world_.map().start);
    points.push_back(world_.pose().position);
    for (; shots_seen_ < world_.shots().size(); ++shots_seen_)
      if (world_.shots()[shots_seen_].hit) hits.push_back(world_.pose().position);
  }
  [[nodiscard]] Path path() const { return {to_string(world_.outcome()), world_.time(), points, hits}; }
  std::vector<sim::Vec2> points, hits;

 private:
  const sim::NavigationWorld& world_;
  std::size_t shots_seen_ = 0;
};

// The states an episode decided in, to measure what SAN-RL's γ^i update makes of them.
class DecisionLog final : public agent::EpisodeObserver {
 public:
  void on_decision(const agent::State& s, const agent::Decision&, std::span<const double>) override {
    states.push_back(s);
  }
  std::vector<agent::State> states;
};

// What one trained (or retrained) agent does at a point of the sweep.
struct AtPoint {
  double reward = 0, regret = 0;  // means over the run's test episodes
  bool go = false;                // greedy choice in {Enemy} is GoToTarget
};

Reconfigured summarize(const std::vector<AtPoint>& per_run, std::size_t best) {
  Reconfigured result;
  result.best = best;
  std::vector<double> reward, regret;
  std::size_t goes = 0;
  for (const auto& a : per_run) {
    reward.push_back(a.reward);
    regret.push_back(a.regret);
    goes += a.go;
  }
  result.go_rate = wilson(goes, per_run.size());
  result.reward = estimate_of(reward);
  result.regret = estimate_of(regret);
  result.regret_per_run = std::move(regret);
  return result;
}

}  // namespace

const std::array<SweepLearner, k_sweep_learners>& sweep_learners() {
  static const std::array<SweepLearner, k_sweep_learners> learners{{
      {"san-rl", "san-rl (trained at 1:1)", "#1f77b4", false},
      {"san-rl-vector", "san-rl-vector (trained at 1:1)", "#17becf", false},
      {"q-learning", "q-learning (retrained at each point)", "#ff7f0e", true},
      {"san-rl-retrained", "san-rl (retrained at each point)", "#7f7f7f", true},
  }};
  return learners;
}

Estimate PolicyLevel::reward(double p_target, double p_safe) const {
  const double w[] = {p_target, p_safe};  // by goal: reach_target, stay_safe
  return estimate_of(rewards(episodes, w));
}

double PolicyLevel::mean_component(std::size_t goal) const {
  RunningStats s;
  for (const auto& e : episodes) s.add(e.components[goal]);
  return s.mean();
}

std::size_t PolicyLevel::count(Outcome outcome) const {
  return static_cast<std::size_t>(
      std::count_if(episodes.begin(), episodes.end(), [&](const PolicyEpisode& e) { return e.outcome == outcome; }));
}

double PolicyLevel::mean_time() const {
  RunningStats s;
  for (const auto& e : episodes) s.add(e.time);
  return s.mean();
}

double PolicyLevel::mean_decisions() const {
  RunningStats s;
  for (const auto& e : episodes) s.add(static_cast<double>(e.decisions));
  return s.mean();
}

NavigationResult run_navigation(const ReproduceOptions& o) {
  o.check();
  auto parsed = agent::parse_network(sim::builtin_network_json("navigation"));
  if (!parsed) throw std::logic_error("built-in network: " + parsed.error().what());
  if (o.omega) parsed.value().params.omega = *o.omega;
  auto net = std::make_shared<const agent::SpreadingNetwork>(std::move(parsed).value());
  const auto& network = net->network();
  const auto reach = *network.find_goal("reach_target");
  const auto safe = *network.find_goal("stay_safe");
  if (network.goals.size() != 2 || reach != 0 || safe != 1) throw std::logic_error("built-in network: goals out of order");
  const auto go = *network.find_module("GoToTarget");
  const auto enemy_state = agent::parse_state(network, "Enemy").value();
  auto weights = [&](double p_target, double p_safe) {
    std::vector<double> w(network.goals.size(), 1.0);
    w[reach] = p_target;
    w[safe] = p_safe;
    return w;
  };

  NavigationResult result;
  result.options = o;
  result.options.progress = nullptr;
  result.paper_map = *sim::builtin_map("paper");
  result.fig6_map = *sim::builtin_map("fig6");
  BoundWorld paper(result.paper_map, network);
  BoundWorld fig6(result.fig6_map, network);
  result.omega = network.params.omega;
  result.min_time = paper.world.min_time();
  // Every thread runs on worlds of its own; the work splits by run or by block of episodes,
  // each an agent seeded as the one-thread loop seeds it, and is merged in that loop's order.
  auto paper_world = [&] { return BoundWorld(result.paper_map, network); };
  auto fig6_world = [&] { return BoundWorld(result.fig6_map, network); };
  const WorldFactory new_paper_world = [&]() -> std::unique_ptr<agent::World> {
    return std::make_unique<sim::NavigationWorld>(result.paper_map);
  };
  auto blocks_of = [](std::size_t episodes) { return (episodes + k_policy_block - 1) / k_policy_block; };

  // ---- The two fixed policies of Figure 5: their levels, and what γ^i makes of them ----
  auto& levels = result.levels;
  for (std::size_t p = 0; p < 2; ++p) {
    auto& level = levels[p];
    level.name = k_policy_names[p];
    // Episode e of the policy's agent, by blocks: block b's agent starts at its first episode.
    const auto blocks = parallel_map<std::vector<LevelEpisode>>(
        blocks_of(o.policy_episodes), o.threads, paper_world, [&](BoundWorld& w, std::size_t b) {
          const std::size_t first = b * k_policy_block, end = std::min(o.policy_episodes, first + k_policy_block);
          const std::uint64_t agent_seed = agent::mix_seed(o.seed, k_policy_stream);
          if (auto lanes = level_in_lanes(level.name, net, w, agent_seed, first, end, o.learner.gamma, enemy_state))
            return std::move(*lanes);
          agent::Agent policy(make_fixed_policy(level.name, net), agent_seed, first);
          std::vector<LevelEpisode> out;
          for (std::size_t e = first; e < end; ++e) {
            DecisionLog log;
            const auto r = policy.run_episode(w.world, w.binding, EpisodeMode::test, &log);
            LevelEpisode episode{{r.components, w.world.outcome(), w.world.time(), log.states.size(), w.world.hits()},
                                 {}};
            for (std::size_t k = 0; k < log.states.size(); ++k)
              if (log.states[k] == enemy_state)
                episode.enemy_targets.push_back(
                    std::pow(o.learner.gamma, static_cast<double>(log.states.size() - 1 - k)) * r.reward);
            out.push_back(std::move(episode));
          }
          return out;
        });
    for (const auto& block : blocks)
      for (const auto& e : block) {
        level.episodes.push_back(e.episode);
        for (const double target : e.enemy_targets) level.enemy_target.add(target);
      }
    o.note_progress("reproduce: fixed policy " + std::string(k_policy_names[p]) + " evaluated over " +
             std::to_string(o.policy_episodes) + " episodes");
  }
  result.bias.reward_gap = levels[1].reward(1, 1).mean - levels[0].reward(1, 1).mean;
  result.bias.target_gap = levels[1].enemy_target.mean() - levels[0].enemy_target.mean();
  result.bias.tilt = result.bias.target_gap - result.bias.reward_gap;

  // ---- Figure 4: learning at equal priorities, each training episode followed by tests ----
  const CurveSchedule schedule{o.train_episodes, o.block, o.tests_per_episode};
  std::array<std::vector<TrainingRun>, k_nav_learners> runs;
  const double best_level = std::max(levels[0].reward(1, 1).mean, levels[1].reward(1, 1).mean);
  const auto no_enemy = agent::parse_state(network, "").value();
  for (std::size_t l = 0; l < k_nav_learners; ++l) {
    std::vector<std::vector<bool>> hides(o.runs, std::vector<bool>(o.train_episodes / o.block, false));
    CurveHooks hooks;
    hooks.on_block_end = [&](agent::Agent& a, std::size_t r, std::size_t b) {
      hides[r][b] = a.learner().greedy_choice(enemy_state) != go;
    };
    runs[l] = train_runs(k_learners[l], net, o.learner, o.runs, agent::mix_seed(o.seed, k_learning_stream),
                         new_paper_world, paper.binding, schedule, hooks, o.threads);
    auto& curve = result.learning[l];
    curve.name = k_learner_names[l];
    curve.key = k_learner_keys[l];
    curve.curve = curve_over_runs(runs[l]);
    std::size_t idles = 0;
    std::vector<double> wasted;
    for (auto& run : runs[l]) {
      const auto choice = run.agent->learner().greedy_choice(no_enemy);
      idles += choice && !network.executable(*choice, no_enemy);
      wasted.push_back(run.wasted);
    }
    for (std::size_t b = 0; b < curve.curve.size(); ++b) {
      std::size_t h = 0;
      for (std::size_t r = 0; r < o.runs; ++r) h += hides[r][b];
      curve.hide_fraction.push_back(static_cast<double>(h) / static_cast<double>(o.runs));
    }
    // Settled: from this block on every block's mean is within k_settle of the better fixed
    // policy's level (the two levels differ by less than that, so this is "at the level of
    // either policy", the most the noise lets one say).
    std::optional<std::size_t> settled;
    for (std::size_t b = curve.curve.size(); b-- > 0;) {
      if (std::abs(curve.curve[b].mean - best_level) > k_settle) break;
      settled = b;
    }
    if (settled) curve.settled_by_episode = (*settled + 1) * o.block;
    curve.wasted_per_run = estimate_of(wasted);
    curve.idle_in_no_enemy_fraction = static_cast<double>(idles) / static_cast<double>(o.runs);
    o.note_progress("reproduce: " + std::string(k_learner_names[l]) + " trained, " + std::to_string(o.runs) + " runs of " +
             std::to_string(o.train_episodes) + " episodes");
  }

  // ---- Before learning: an empty Q-table ----
  for (std::size_t l = 0; l < 2; ++l) {
    auto& before = result.before[l];
    before.key = k_learner_keys[l];
    const auto per_run = parallel_map<std::vector<BeforeEpisode>>(
        o.runs, o.threads, paper_world, [&](BoundWorld& w, std::size_t r) {
          const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_before_stream), r);
          agent::Agent a(agent::make_learner(k_learners[l], net, o.learner, seed), seed);
          std::vector<BeforeEpisode> out;
          for (std::size_t e = 0; e < o.before_episodes; ++e) {
            const auto res = a.run_episode(w.world, w.binding, EpisodeMode::test);
            out.push_back({res.reward, static_cast<double>(res.wasted_decisions), static_cast<double>(res.decisions),
                           w.world.outcome() == Outcome::reached});
          }
          return out;
        });
    std::size_t reached = 0;
    for (const auto& run : per_run)
      for (const auto& e : run) {
        before.reward.add(e.reward);
        before.wasted.add(e.wasted);
        before.decisions.add(e.decisions);
        reached += e.reached;
        ++before.episodes;
      }
    before.reach = wilson(reached, before.episodes);
  }
  o.note_progress("reproduce: before-learning baselines done");

  // ---- Figure 5: one trajectory of each fixed policy on paper ----
  for (std::size_t p = 0; p < 2; ++p) {
    agent::Agent policy(make_fixed_policy(k_policy_names[p], net), agent::mix_seed(o.seed, k_figure_stream));
    TrajectoryRecorder rec(paper.world);
    policy.run_episode(paper.world, paper.binding, EpisodeMode::test, &rec);
    result.figure5[p] = rec.path();
  }

  // ---- Figure 6: the trained SAN-RL policy on fig6, beside always-go ----
  {
    auto& t = result.transfer;
    auto count = [](Tally& tally, const sim::NavigationWorld& world) {
      tally.reached += world.outcome() == Outcome::reached;
      tally.dead += world.outcome() == Outcome::dead;
      ++tally.episodes;
    };
    // Run r's trained agent, its episodes after its training: one thread has it.
    auto san_run = [&](BoundWorld& w, std::size_t r) {
      Tally tally;
      for (std::size_t e = 0; e < o.transfer_episodes; ++e) {
        runs[k_san][r].agent->run_episode(w.world, w.binding, EpisodeMode::test);
        count(tally, w.world);
      }
      return tally;
    };
    for (const auto& run : parallel_map<Tally>(o.runs, o.threads, fig6_world, san_run)) {
      t.reached += run.reached;
      t.dead += run.dead;
      t.episodes += run.episodes;
    }
    // As many episodes of always-go, by blocks, block b's agent from its first episode on.
    const auto go_seed = agent::mix_seed(o.seed, k_figure_stream + 1);
    auto go_block = [&](BoundWorld& w, std::size_t b) {
      const std::size_t first = b * k_policy_block, end = std::min(t.episodes, first + k_policy_block);
      agent::Agent always(make_fixed_policy("always-go", net), go_seed, first);
      Tally tally;
      for (std::size_t e = first; e < end; ++e) {
        always.run_episode(w.world, w.binding, EpisodeMode::test);
        count(tally, w.world);
      }
      return tally;
    };
    for (const auto& block : parallel_map<Tally>(blocks_of(t.episodes), o.threads, fig6_world, go_block)) {
      t.go_reached += block.reached;
      t.go_dead += block.dead;
    }
    agent::Agent always(make_fixed_policy("always-go", net), go_seed, t.episodes);
    // The figure shows a reaching episode (the first of up to 20) and says how typical it is.
    std::optional<TrajectoryRecorder> rec;
    while (t.san_tried < 20 && (!rec || fig6.world.outcome() != Outcome::reached)) {
      rec.emplace(fig6.world);
      runs[k_san].front().agent->run_episode(fig6.world, fig6.binding, EpisodeMode::test, &*rec);
      ++t.san_tried;
    }
    t.san = rec->path();
    TrajectoryRecorder rec_go(fig6.world);
    always.run_episode(fig6.world, fig6.binding, EpisodeMode::test, &rec_go);
    t.go = rec_go.path();
    o.note_progress("reproduce: transfer to fig6 done");
  }

  // ---- §4.4: reconfiguration without retraining, and the sweep ----
  // A learner at new priorities: its greedy choice in {Enemy}, its reward over test episodes,
  // and the regret against the better fixed policy. The episode seeds depend only on the
  // point, the run and the episode, so at a point every learner and the fixed policy meet the
  // very same episodes (paired, so the difference is not drowned by the episodes' own noise).
  auto best_fixed = [&](double p_target, double p_safe) -> std::size_t {
    return levels[0].reward(p_target, p_safe).mean >= levels[1].reward(p_target, p_safe).mean ? 0 : 1;
  };
  auto point_seed = [&](std::uint64_t point, std::size_t r) {
    return agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), point), r);
  };
  auto evaluate_at = [&](BoundWorld& w, agent::Policy& learner, double p_target, double p_safe,
                         std::uint64_t run_seed) {
    AtPoint at;
    const ScopedPriorities reconfigured(learner, weights(p_target, p_safe));
    at.go = learner.greedy_choice(enemy_state) == go;
    auto best = make_fixed_policy(k_policy_names[best_fixed(p_target, p_safe)], net);
    if (auto err = best->set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
    const auto n = static_cast<double>(o.sweep_episodes);
    for (std::size_t e = 0; e < o.sweep_episodes; ++e) {
      const auto seed = agent::mix_seed(run_seed, e);
      const double r = agent::run_episode(learner, w.world, w.binding, seed, EpisodeMode::test).reward;
      const double rb = agent::run_episode(*best, w.world, w.binding, seed, EpisodeMode::test).reward;
      at.reward += r / n;
      at.regret += (rb - r) / n;
    }
    return at;
  };
  // Run r's agent trained at equal priorities (learner index l), reconfigured to (p_target,
  // p_safe). One thread at a time per agent: the items that reconfigure it are by run.
  auto reconfigured = [&](BoundWorld& w, std::size_t l, std::size_t r, double p_target, double p_safe,
                          std::uint64_t point) {
    return evaluate_at(w, runs[l][r].agent->learner(), p_target, p_safe, point_seed(point, r));
  };
  // The references that retrain: a learner trained afresh at (p_target, p_safe), so its reward
  // is the one those priorities define; as many training episodes as the others had at 1:1.
  // The Q-learner learns undiscounted (γ = 1): the sweep scores the episode's reward itself,
  // and with γ < 1 and a negative final reward, idling in place (a module that cannot run
  // leaves the state as it was) is worth γ·Q, which goes to 0, better than any real reward.
  auto retrained = [&](BoundWorld& w, agent::LearnerKind kind, std::size_t r, double p_target, double p_safe,
                       std::uint64_t point) {
    auto params = o.learner;
    if (kind == agent::LearnerKind::q_learning) params.gamma = 1.0;
    const auto seed = agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_retrain_stream), point), r);
    agent::Agent q(agent::make_learner(kind, net, params, seed), seed);
    if (auto err = q.learner().set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
    for (std::size_t e = 0; e < o.train_episodes; ++e) q.run_episode(w.world, w.binding, EpisodeMode::train);
    return evaluate_at(w, q.learner(), p_target, p_safe, point_seed(point, r));
  };
  const std::tuple<const char*, double, double, std::uint64_t> setting_points[] = {
      {"equal", 1.0, 1.0, 1000}, {"target_1_1", 1.1, 1.0, 1001}, {"safe_1_1", 1.0, 1.1, 1002}};
  auto settings_of_run = [&](BoundWorld& w, std::size_t r) {
    std::vector<AtPoint> at;
    for (const auto& [key, p_target, p_safe, point] : setting_points)
      at.push_back(reconfigured(w, k_san, r, p_target, p_safe, point));
    return at;
  };
  const auto setting_runs = parallel_map<std::vector<AtPoint>>(o.runs, o.threads, paper_world, settings_of_run);
  for (std::size_t i = 0; i < std::size(setting_points); ++i) {
    const auto& [key, p_target, p_safe, point] = setting_points[i];
    std::vector<AtPoint> per_run;
    for (const auto& run : setting_runs) per_run.push_back(run[i]);
    result.settings.push_back({key, p_target, p_safe, summarize(per_run, best_fixed(p_target, p_safe)),
                               levels[0].reward(p_target, p_safe).mean, levels[1].reward(p_target, p_safe).mean});
  }

  // The sweep: each goal's priority from 0.5 to 2.0 in steps of 0.1, the other at 1.0, for
  // san-rl and san-rl-vector (trained once at 1:1) and the learners retrained at each point.
  std::vector<std::array<std::vector<double>, 2>> sweep_regret(k_sweep_learners);
  for (auto& s : sweep_regret) s.fill(std::vector<double>(o.runs, 0.0));
  std::vector<std::vector<double>> total_regret(k_sweep_learners, std::vector<double>(o.runs, 0.0));
  // Point g * k_steps + step: the swept goal g's priority 0.5 + 0.1 step, the other at 1.0.
  const std::size_t n_points = 2 * k_steps;
  auto point_priorities = [&](std::size_t point) {
    const double p = 0.5 + 0.1 * static_cast<double>(point % k_steps);
    return point < k_steps ? std::pair{p, 1.0} : std::pair{1.0, p};
  };
  // at[point][l][r], computed by items of their own: one per (trained-once learner, run),
  // through every point, and one per (retrained learner, point, run), heaviest first.
  std::vector<std::array<std::vector<AtPoint>, k_sweep_learners>> at(n_points);
  for (auto& a : at) a.fill(std::vector<AtPoint>(o.runs));
  const std::size_t once_items = 2 * o.runs;
  parallel_for(once_items + 2 * n_points * o.runs, o.threads, paper_world, [&](BoundWorld& w, std::size_t item) {
    if (item < once_items) {
      const std::size_t l = item / o.runs, r = item % o.runs;
      for (std::size_t point = 0; point < n_points; ++point) {
        const auto [p_target, p_safe] = point_priorities(point);
        at[point][l][r] = reconfigured(w, l == 0 ? k_san : k_vector, r, p_target, p_safe, point);
      }
      return;
    }
    const std::size_t rest = item - once_items, l = 2 + rest / (n_points * o.runs);
    const std::size_t point = rest / o.runs % n_points, r = rest % o.runs;
    const auto [p_target, p_safe] = point_priorities(point);
    at[point][l][r] = retrained(w, l == 2 ? agent::LearnerKind::q_learning : agent::LearnerKind::san_rl, r, p_target,
                                p_safe, point);
  });
  for (std::size_t g = 0; g < 2; ++g) {
    std::vector<bool> previous_go(k_sweep_learners, false);
    for (std::size_t step = 0; step < k_steps; ++step) {
      const double p = 0.5 + 0.1 * static_cast<double>(step);
      const double p_target = g == 0 ? p : 1.0, p_safe = g == 0 ? 1.0 : p;
      const std::uint64_t point = g * k_steps + step;
      const double ra = levels[0].reward(p_target, p_safe).mean, rb = levels[1].reward(p_target, p_safe).mean;
      const auto steps = static_cast<double>(k_steps);
      result.fixed_eum[1][g] += ra / steps;
      result.fixed_eum[2][g] += rb / steps;
      result.fixed_eum[0][g] += std::max(ra, rb) / steps;
      for (std::size_t l = 0; l < k_sweep_learners; ++l) {
        const auto at_point = summarize(at[point][l], best_fixed(p_target, p_safe));
        const bool now_go = at_point.go_rate.mean > 0.5;
        if (step > 0 && now_go != previous_go[l] && !result.flips[l][g]) result.flips[l][g] = p;
        previous_go[l] = now_go;
        for (std::size_t r = 0; r < o.runs; ++r) {
          total_regret[l][r] += at_point.regret_per_run[r];
          sweep_regret[l][g][r] += at_point.regret_per_run[r];
        }
        result.summary[l].eum[g] += at_point.reward.mean / steps;
        result.sweep.push_back({l, g, p, p_target, p_safe, at_point, std::max(ra, rb), ra, rb});
      }
    }
    o.note_progress(std::string("reproduce: ") + k_swept_goals[g] + " sweep done");
  }
  for (std::size_t l = 0; l < k_sweep_learners; ++l) {
    auto& s = result.summary[l];
    s.total_regret = estimate_of(total_regret[l]);
    for (std::size_t g = 0; g < 2; ++g) s.regret_by_sweep[g] = estimate_of(sweep_regret[l][g]);
    s.total_regret_per_run = total_regret[l];
  }
  // Total regret of learner a minus learner b, paired by run (at each point run r of every
  // learner meets the same test episodes); what not retraining costs: san-rl trained once
  // minus san-rl retrained at each point.
  result.vector_minus_san_rl = paired_difference(total_regret[1], total_regret[0]);
  result.trained_once_minus_retrained = paired_difference(total_regret[0], total_regret[3]);
  // Where the fixed policies' rewards cross: R_A − R_B = (p ΔT + ΔH)/(p + 1) = 0.
  const double d_time = levels[0].mean_component(reach) - levels[1].mean_component(reach);
  const double d_health = levels[0].mean_component(safe) - levels[1].mean_component(safe);
  result.reward_flip = d_time != 0 ? -d_health / d_time : 0.0;
  o.note_progress("reproduce: reconfiguration sweep done");
  return result;
}

}  // namespace sanrl::experiments
