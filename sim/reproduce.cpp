#include "sim/reproduce.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "agent/agent.hpp"
#include "agent/network.hpp"
#include "agent/spreading.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "sim/policies.hpp"
#include "sim/report_format.hpp"
#include "sim/statistics.hpp"
#include "sim/svg.hpp"

namespace sanrl::sim {
namespace {

using nlohmann::ordered_json;
using agent::EpisodeMode;

constexpr const char* k_policy_names[] = {"always-go", "hide-when-enemy"};
// The paper's two learners, then SAN-RL with per-goal values (trained alike, on the same seeds).
constexpr const char* k_learner_names[] = {"san-rl", "q-learning", "san-rl-vector"};
constexpr const char* k_learner_keys[] = {"san_rl", "q_learning", "san_rl_vector"};
constexpr agent::LearnerKind k_learners[] = {agent::LearnerKind::san_rl, agent::LearnerKind::q_learning,
                                             agent::LearnerKind::san_rl_vector};
constexpr std::size_t k_san = 0, k_q = 1, k_vector = 2, k_learner_count = 3;
// Stream offsets of the experiments, so adding one never shifts another's seeds.
constexpr double k_settle = 0.01;
constexpr std::uint64_t k_learning_stream = 1, k_before_stream = 2, k_policy_stream = 3, k_figure_stream = 4,
                        k_sweep_stream = 5, k_retrain_stream = 6;

std::unique_ptr<agent::Policy> make_fixed_policy(std::string_view name,
                                                  std::shared_ptr<const agent::SpreadingNetwork> net) {
  return std::make_unique<FixedPolicy>(std::move(net), *fixed_policy_from_string(name));
}

// A navigation world with its binding to the built-in network.
struct BoundWorld {
  NavigationWorld world;
  agent::WorldBinding binding;
  BoundWorld(const Map& map, const agent::Network& net)
      : world(map), binding(agent::WorldBinding::bind(net, world).value()) {}
};

// Records the robot's path and where it was hit.
class TrajectoryRecorder final : public agent::EpisodeObserver {
 public:
  explicit TrajectoryRecorder(const NavigationWorld& world) : world_(world) {}
  void on_tick(const agent::World&) override {
    if (points.empty()) points.push_back(world_.map().start);
    points.push_back(world_.pose().position);
    for (; shots_seen_ < world_.shots().size(); ++shots_seen_)
      if (world_.shots()[shots_seen_].hit) hits.push_back(world_.pose().position);
  }
  std::vector<Vec2> points, hits;

 private:
  const NavigationWorld& world_;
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

struct PolicyLevel {
  std::string name;
  std::vector<double> time, health;  // per episode, the two reward components
  std::size_t reached = 0, dead = 0, timeouts = 0;
  RunningStats duration, decisions;
  RunningStats enemy_target;  // SAN-RL's target γ^i r of each decision in {Enemy}, equal weights

  // The mean reward and its CI at weights (p_target, p_safe): a linear combination of the
  // components, so one set of episodes serves every priority.
  Estimate reward(double p_target, double p_safe) const {
    RunningStats s;
    for (std::size_t i = 0; i < time.size(); ++i) {
      const double c[] = {time[i], health[i]};
      const double w[] = {p_target, p_safe};
      s.add(agent::combine_reward(c, w));
    }
    return s.estimate();
  }
};

}  // namespace

ReproduceOutput reproduce(const ReproduceOptions& o) {
  if (o.runs == 0) throw std::invalid_argument("runs must be at least 1");
  if (o.block == 0 || o.train_episodes % o.block != 0)
    throw std::invalid_argument("train_episodes must be a multiple of block");
  auto progress = [&](const std::string& line) {
    if (o.progress) o.progress(line);
  };

  auto parsed = agent::parse_network(builtin_network_json("navigation"));
  if (!parsed) throw std::logic_error("built-in network: " + parsed.error().what());
  if (o.omega) parsed.value().params.omega = *o.omega;
  auto net = std::make_shared<const agent::SpreadingNetwork>(std::move(parsed).value());
  const auto& network = net->network();
  const auto reach = *network.find_goal("reach_target");
  const auto safe = *network.find_goal("stay_safe");
  const auto go = *network.find_module("GoToTarget");
  const auto enemy_state = agent::parse_state(network, "Enemy").value();
  auto weights = [&](double p_target, double p_safe) {
    std::vector<double> w(network.goals.size(), 1.0);
    w[reach] = p_target;
    w[safe] = p_safe;
    return w;
  };

  const Map paper_map = *builtin_map("paper");
  const Map fig6_map = *builtin_map("fig6");
  BoundWorld paper(paper_map, network);
  BoundWorld fig6(fig6_map, network);

  ReproduceOutput out;
  auto& report = out.report;
  report["paper"] = "Gaines et al. 2002, SAN-RL, section 4";
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.train_episodes},
                        {"tests_per_episode", o.tests_per_episode},
                        {"block", o.block},
                        {"gamma", o.learner.gamma},
                        {"alpha", o.learner.alpha},
                        {"epsilon", o.learner.epsilon},
                        {"omega", network.params.omega},
                        {"min_time", paper.world.min_time()}};

  // ---- The two fixed policies of Figure 5: their levels, and what γ^i makes of them ----
  std::vector<PolicyLevel> levels;
  for (std::size_t p = 0; p < 2; ++p) {
    PolicyLevel level;
    level.name = k_policy_names[p];
    agent::Agent policy(make_fixed_policy(level.name, net), agent::mix_seed(o.seed, k_policy_stream));
    for (std::size_t e = 0; e < o.policy_episodes; ++e) {
      DecisionLog log;
      const auto r = policy.run_episode(paper.world, paper.binding, EpisodeMode::test, &log);
      level.time.push_back(r.components[reach]);
      level.health.push_back(r.components[safe]);
      const auto outcome = paper.world.outcome();
      level.reached += outcome == Outcome::reached;
      level.dead += outcome == Outcome::dead;
      level.timeouts += outcome == Outcome::timeout;
      level.duration.add(paper.world.time());
      level.decisions.add(static_cast<double>(log.states.size()));
      for (std::size_t k = 0; k < log.states.size(); ++k)
        if (log.states[k] == enemy_state)
          level.enemy_target.add(std::pow(o.learner.gamma, static_cast<double>(log.states.size() - 1 - k)) * r.reward);
    }
    levels.push_back(std::move(level));
    progress("reproduce: fixed policy " + std::string(k_policy_names[p]) + " evaluated over " +
             std::to_string(o.policy_episodes) + " episodes");
  }
  auto level_json = [&](const PolicyLevel& l) {
    const auto n = l.time.size();
    return ordered_json{{"mean_reward", l.reward(1, 1).mean},
                        {"reward", to_json(l.reward(1, 1))},
                        {"reward_target_1_1", to_json(l.reward(1.1, 1.0))},
                        {"components", {{"reach_target", estimate_of(l.time).mean}, {"stay_safe", estimate_of(l.health).mean}}},
                        {"reach_rate", to_json(wilson(l.reached, n))},
                        {"death_rate", to_json(wilson(l.dead, n))},
                        {"timeout_rate", static_cast<double>(l.timeouts) / static_cast<double>(n)},
                        {"mean_time", l.duration.mean()},
                        {"decisions_per_episode", l.decisions.mean()},
                        {"san_rl_enemy_target", to_json(l.enemy_target.estimate())}};
  };
  report["policies"]["always_go"] = level_json(levels[0]);
  report["policies"]["hide_when_enemy"] = level_json(levels[1]);
  {
    // With negative rewards γ^i r favours decisions far from the end: the value SAN-RL
    // learns for ({Enemy}, module) is E[γ^i r], not E[r]. How much that tilts the choice:
    const double reward_gap = levels[1].reward(1, 1).mean - levels[0].reward(1, 1).mean;
    const double target_gap = levels[1].enemy_target.mean() - levels[0].enemy_target.mean();
    report["discount_bias"] = {{"reward_gap_hide_minus_go", reward_gap},
                               {"learned_target_gap_hide_minus_go", target_gap},
                               {"tilt_toward_hide", target_gap - reward_gap},
                               {"decisions_per_episode",
                                {{"always_go", levels[0].decisions.mean()}, {"hide_when_enemy", levels[1].decisions.mean()}}}};
  }

  // ---- Figure 4: learning at equal priorities, each training episode followed by tests ----
  const std::size_t blocks = o.train_episodes / o.block;
  struct LearnerRuns {
    std::vector<std::vector<double>> block_means;  // [run][block]
    std::vector<std::vector<bool>> hides;          // [run][block]: greedy {Enemy} -> Hide at the block's end
    std::vector<double> wasted;                    // per run, over all training episodes
    std::vector<std::unique_ptr<agent::Agent>> trained;
    std::size_t idles = 0;  // runs whose greedy choice in {} is a module that cannot run there
  };
  LearnerRuns runs[k_learner_count];
  Estimate final_block[k_learner_count];
  for (std::size_t l = 0; l < k_learner_count; ++l) {
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_learning_stream), r);  // both learners alike
      auto a = std::make_unique<agent::Agent>(agent::make_learner(k_learners[l], net, o.learner, seed), seed);
      std::vector<double> means(blocks, 0.0);
      std::vector<bool> hide(blocks, false);
      double wasted = 0;
      for (std::size_t e = 0; e < o.train_episodes; ++e) {
        wasted += static_cast<double>(a->run_episode(paper.world, paper.binding, EpisodeMode::train).wasted_decisions);
        double test = 0;
        for (std::size_t t = 0; t < o.tests_per_episode; ++t)
          test += a->run_episode(paper.world, paper.binding, EpisodeMode::test).reward;
        means[e / o.block] += test / static_cast<double>(o.tests_per_episode * o.block);
        if ((e + 1) % o.block == 0) hide[e / o.block] = a->learner().greedy_choice(enemy_state) != go;
      }
      const auto no_enemy = agent::parse_state(network, "").value();
      const auto choice = a->learner().greedy_choice(no_enemy);
      runs[l].idles += choice && !network.executable(*choice, no_enemy);
      runs[l].block_means.push_back(std::move(means));
      runs[l].hides.push_back(std::move(hide));
      runs[l].wasted.push_back(wasted);
      runs[l].trained.push_back(std::move(a));
    }
    progress("reproduce: " + std::string(k_learner_names[l]) + " trained, " + std::to_string(o.runs) + " runs of " +
             std::to_string(o.train_episodes) + " episodes");
  }

  svg::Chart fig4{"Figure 4: test reward while learning (mean of " + std::to_string(o.runs) + " runs, 95 % band)",
                  "training episode", "mean test reward", {}, {}, std::nullopt, ""};
  const char* colors[] = {"#1f77b4", "#ff7f0e", "#17becf"};
  for (std::size_t l = 0; l < k_learner_count; ++l) {
    const std::string key = k_learner_keys[l];
    ordered_json curve = ordered_json::array(), band = ordered_json::array(), hide_fraction = ordered_json::array();
    svg::Series series{l == k_vector ? "san-rl-vector (at 1:1 it learns what san-rl learns)" : k_learner_names[l],
                       {}, {}, {}, {}, colors[l], false, true};
    std::string csv = "block,last_episode,mean_test_reward,ci95_low,ci95_high,hide_fraction\n";
    std::vector<Estimate> per_block;
    for (std::size_t b = 0; b < blocks; ++b) {
      std::vector<double> values;
      std::size_t hides = 0;
      for (std::size_t r = 0; r < o.runs; ++r) {
        values.push_back(runs[l].block_means[r][b]);
        hides += runs[l].hides[r][b];
      }
      const auto e = estimate_of(values);
      per_block.push_back(e);
      curve.push_back(e.mean);
      band.push_back({e.low, e.high});
      const double hf = static_cast<double>(hides) / static_cast<double>(o.runs);
      hide_fraction.push_back(hf);
      const double x = static_cast<double>((b + 1) * o.block);
      series.x.push_back(x);
      series.y.push_back(e.mean);
      series.low.push_back(e.low);
      series.high.push_back(e.high);
      csv += std::to_string(b) + "," + std::to_string((b + 1) * o.block) + "," + fmt(e.mean, 6) + "," + fmt(e.low, 6) +
             "," + fmt(e.high, 6) + "," + fmt(hf, 4) + "\n";
    }
    const Estimate last = per_block.empty() ? Estimate{} : per_block.back();
    final_block[l] = last;
    // Settled: from this block on every block's mean is within k_settle of the better fixed
    // policy's level (the two levels differ by less than that, so this is "at the level of
    // either policy", the most the noise lets one say).
    const double best_level = std::max(levels[0].reward(1, 1).mean, levels[1].reward(1, 1).mean);
    std::optional<std::size_t> settled;
    for (std::size_t b = blocks; b-- > 0;) {
      if (std::abs(per_block[b].mean - best_level) > k_settle) break;
      settled = b;
    }
    fig4.series.push_back(std::move(series));
    out.files.emplace_back("learning_" + key + ".csv", csv);
    auto& j = report["learning"][key];
    j["curve"] = curve;
    j["band"] = band;
    j["block_episodes"] = o.block;
    j["hide_fraction"] = hide_fraction;
    j["settled_by_episode"] = settled ? ordered_json((*settled + 1) * o.block) : ordered_json(nullptr);
    j["settle_tolerance"] = k_settle;
    j["final_block"] = to_json(last);
    j["wasted_decisions_per_run"] = to_json(estimate_of(runs[l].wasted));
    j["idle_in_no_enemy_fraction"] = static_cast<double>(runs[l].idles) / static_cast<double>(o.runs);
  }
  fig4.levels.push_back({"always-go", levels[0].reward(1, 1).mean, "#2ca02c"});
  fig4.levels.push_back({"hide-when-enemy", levels[1].reward(1, 1).mean, "#9467bd"});
  out.files.emplace_back("fig4_learning.svg", svg::line_chart(fig4));

  // ---- Before learning: an empty Q-table ----
  for (std::size_t l = 0; l < 2; ++l) {
    RunningStats reward, wasted, decisions;
    std::size_t reached = 0, n = 0;
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_before_stream), r);
      agent::Agent a(agent::make_learner(k_learners[l], net, o.learner, seed), seed);
      for (std::size_t e = 0; e < o.before_episodes; ++e) {
        const auto res = a.run_episode(paper.world, paper.binding, EpisodeMode::test);
        reward.add(res.reward);
        wasted.add(static_cast<double>(res.wasted_decisions));
        decisions.add(static_cast<double>(res.decisions));
        reached += paper.world.outcome() == Outcome::reached;
        ++n;
      }
    }
    const std::string key = l == 0 ? "san_rl" : "q_learning";
    report["before_learning"][key] = {{"mean_reward", reward.mean()},
                                      {"reward", to_json(reward.estimate())},
                                      {"reach_rate", to_json(wilson(reached, n))},
                                      {"wasted_decisions", wasted.mean()},
                                      {"decisions", decisions.mean()},
                                      {"wasted_fraction", decisions.mean() > 0 ? wasted.mean() / decisions.mean() : 0.0},
                                      {"episodes", n}};
  }
  progress("reproduce: before-learning baselines done");

  // ---- Figure 5: one trajectory of each fixed policy on paper ----
  {
    std::vector<svg::Trajectory> paths;
    const char* path_colors[] = {"#d62728", "#1f77b4"};
    for (std::size_t p = 0; p < 2; ++p) {
      agent::Agent policy(make_fixed_policy(k_policy_names[p], net), agent::mix_seed(o.seed, k_figure_stream));
      TrajectoryRecorder rec(paper.world);
      policy.run_episode(paper.world, paper.binding, EpisodeMode::test, &rec);
      std::string csv = "x,y\n";
      for (const auto& pt : rec.points) csv += fmt(pt.x, 4) + "," + fmt(pt.y, 4) + "\n";
      out.files.emplace_back(std::string("fig5_") + k_policy_names[p] + ".csv", csv);
      paths.push_back({std::string(p == 0 ? "(a) always GoToTarget" : "(b) GoToTarget, Hide when an enemy is in range") +
                           ": " + to_string(paper.world.outcome()) + " in " + fmt(paper.world.time(), 1) + " s",
                       rec.points, rec.hits, path_colors[p]});
    }
    out.files.emplace_back("fig5_policies.svg", svg::map_figure("Figure 5: the two policies on the map paper",
                                                                paper_map, paths));
  }

  // ---- Figure 6: the trained SAN-RL policy on fig6, beside always-go ----
  {
    std::size_t reached = 0, dead = 0, n = 0;
    for (auto& a : runs[0].trained)
      for (std::size_t e = 0; e < o.transfer_episodes; ++e) {
        a->run_episode(fig6.world, fig6.binding, EpisodeMode::test);
        reached += fig6.world.outcome() == Outcome::reached;
        dead += fig6.world.outcome() == Outcome::dead;
        ++n;
      }
    std::size_t go_reached = 0, go_dead = 0;
    agent::Agent always(make_fixed_policy("always-go", net), agent::mix_seed(o.seed, k_figure_stream + 1));
    for (std::size_t e = 0; e < n; ++e) {
      always.run_episode(fig6.world, fig6.binding, EpisodeMode::test);
      go_reached += fig6.world.outcome() == Outcome::reached;
      go_dead += fig6.world.outcome() == Outcome::dead;
    }
    report["transfer"] = {{"map", "fig6"},
                          {"reach_rate", wilson(reached, n).mean},
                          {"death_rate", wilson(dead, n).mean},
                          {"reach", to_json(wilson(reached, n))},
                          {"death", to_json(wilson(dead, n))},
                          {"always_go", {{"reach_rate", wilson(go_reached, n).mean}, {"death_rate", wilson(go_dead, n).mean}}},
                          {"episodes", n}};
    // The figure shows a reaching episode (the first of up to 20) and says how typical it is.
    std::optional<TrajectoryRecorder> rec;
    std::size_t tried = 0;
    while (tried < 20 && (!rec || fig6.world.outcome() != Outcome::reached)) {
      rec.emplace(fig6.world);
      runs[0].trained.front()->run_episode(fig6.world, fig6.binding, EpisodeMode::test, &*rec);
      ++tried;
    }
    const std::string san_label = "SAN-RL trained on paper (run 0): " + std::string(to_string(fig6.world.outcome())) +
                                  " (episode " + std::to_string(tried) + " tried; it reaches in " +
                                  fmt(100 * wilson(reached, n).mean, 0) + " % of episodes)";
    TrajectoryRecorder rec_go(fig6.world);
    always.run_episode(fig6.world, fig6.binding, EpisodeMode::test, &rec_go);
    const std::string go_label = "always GoToTarget: " + std::string(to_string(fig6.world.outcome()));
    out.files.emplace_back("fig6_transfer.svg",
                           svg::map_figure("Figure 6: the learned policy on a new map (fig6)", fig6_map,
                                           {{san_label, rec->points, rec->hits, "#1f77b4"},
                                            {go_label, rec_go.points, rec_go.hits, "#d62728"}}));
    progress("reproduce: transfer to fig6 done");
  }

  // ---- §4.4: reconfiguration without retraining, and the sweep ----
  // A learner at new priorities: its greedy choice in {Enemy}, its reward over test episodes,
  // and the regret against the better fixed policy. The episode seeds depend only on the
  // point, the run and the episode, so at a point every learner and the fixed policy meet the
  // very same episodes (paired, so the difference is not drowned by the episodes' own noise).
  struct AtPoint {
    double reward = 0, regret = 0;  // means over the run's test episodes
    bool go = false;                // greedy choice in {Enemy} is GoToTarget
  };
  auto best_fixed = [&](double p_target, double p_safe) -> std::size_t {
    return levels[0].reward(p_target, p_safe).mean >= levels[1].reward(p_target, p_safe).mean ? 0 : 1;
  };
  auto evaluate_at = [&](agent::Policy& learner, double p_target, double p_safe, std::uint64_t run_seed) {
    AtPoint result;
    const auto previous = learner.priorities();
    if (auto err = learner.set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
    result.go = learner.greedy_choice(enemy_state) == go;
    auto best = make_fixed_policy(k_policy_names[best_fixed(p_target, p_safe)], net);
    if (auto err = best->set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
    const auto n = static_cast<double>(o.sweep_episodes);
    for (std::size_t e = 0; e < o.sweep_episodes; ++e) {
      const auto seed = agent::mix_seed(run_seed, e);
      const double r = agent::run_episode(learner, paper.world, paper.binding, seed, EpisodeMode::test).reward;
      const double rb = agent::run_episode(*best, paper.world, paper.binding, seed, EpisodeMode::test).reward;
      result.reward += r / n;
      result.regret += (rb - r) / n;
    }
    (void)learner.set_priorities(previous);
    return result;
  };
  struct Reconfigured {
    Estimate go_rate, reward, regret;
    std::size_t best = 0;  // the better fixed policy at these priorities
    std::vector<AtPoint> per_run;
  };
  auto summarize = [&](std::vector<AtPoint> per_run, std::size_t best) {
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
    result.per_run = std::move(per_run);
    return result;
  };
  // The agents trained at equal priorities (learner index l), reconfigured to (p_target, p_safe).
  auto reconfigure = [&](std::size_t l, double p_target, double p_safe, std::uint64_t point) {
    std::vector<AtPoint> per_run;
    for (std::size_t r = 0; r < o.runs; ++r)
      per_run.push_back(evaluate_at(runs[l].trained[r]->learner(), p_target, p_safe,
                                    agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), point), r)));
    return summarize(std::move(per_run), best_fixed(p_target, p_safe));
  };
  // The references that retrain: a learner trained afresh at (p_target, p_safe), so its reward
  // is the one those priorities define; as many training episodes as the others had at 1:1.
  // The Q-learner learns undiscounted (γ = 1): the sweep scores the episode's reward itself,
  // and with γ < 1 and a negative final reward, idling in place (a module that cannot run
  // leaves the state as it was) is worth γ·Q, which goes to 0, better than any real reward.
  auto retrain = [&](agent::LearnerKind kind, double p_target, double p_safe, std::uint64_t point) {
    std::vector<AtPoint> per_run;
    auto params = o.learner;
    if (kind == agent::LearnerKind::q_learning) params.gamma = 1.0;
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto seed = agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_retrain_stream), point), r);
      agent::Agent q(agent::make_learner(kind, net, params, seed), seed);
      if (auto err = q.learner().set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
      for (std::size_t e = 0; e < o.train_episodes; ++e) q.run_episode(paper.world, paper.binding, EpisodeMode::train);
      per_run.push_back(evaluate_at(q.learner(), p_target, p_safe,
                                    agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), point), r)));
    }
    return summarize(std::move(per_run), best_fixed(p_target, p_safe));
  };
  auto action_json = [&](const Estimate& go_rate) {
    return ordered_json{{"enemy_action", go_rate.mean > 0.5 ? "GoToTarget" : "Hide"},
                        {"go_fraction", go_rate.mean},
                        {"go_fraction_ci95", {go_rate.low, go_rate.high}},
                        {"runs", o.runs}};
  };
  {
    auto setting = [&](double p_target, double p_safe, std::uint64_t point) {
      const auto r = reconfigure(k_san, p_target, p_safe, point);
      auto j = action_json(r.go_rate);
      j["priorities"] = {{"reach_target", p_target}, {"stay_safe", p_safe}};
      j["mean_reward"] = r.reward.mean;
      j["reward"] = to_json(r.reward);
      j["regret"] = to_json(r.regret);
      j["always_go_reward"] = levels[0].reward(p_target, p_safe).mean;
      j["hide_when_enemy_reward"] = levels[1].reward(p_target, p_safe).mean;
      return j;
    };
    report["reconfigure"]["equal"] = setting(1.0, 1.0, 1000);
    report["reconfigure"]["target_1_1"] = setting(1.1, 1.0, 1001);
    report["reconfigure"]["safe_1_1"] = setting(1.0, 1.1, 1002);
  }

  // The sweep: each goal's priority from 0.5 to 2.0 in steps of 0.1, the other at 1.0, for
  // san-rl and san-rl-vector (trained once at 1:1) and a Q-learner retrained at each point.
  const char* swept_goals[] = {"reach_target", "stay_safe"};
  constexpr std::size_t k_steps = 16, k_sweep_learners = 4;
  const char* sweep_names[k_sweep_learners] = {"san-rl", "san-rl-vector", "q-learning", "san-rl-retrained"};
  const char* sweep_labels[k_sweep_learners] = {"san-rl (trained at 1:1)", "san-rl-vector (trained at 1:1)",
                                                "q-learning (retrained at each point)",
                                                "san-rl (retrained at each point)"};
  const char* sweep_colors[k_sweep_learners] = {"#1f77b4", "#17becf", "#ff7f0e", "#7f7f7f"};
  ordered_json sweep = ordered_json::array();
  std::string sweep_csv =
      "learner,goal,priority,enemy_action,go_fraction,mean_reward,always_go,hide_when_enemy,best_fixed,regret\n";
  // Per learner: each run's regret summed over the points (per sweep and both), and the EUM.
  std::vector<std::vector<double>> total_regret(k_sweep_learners, std::vector<double>(o.runs, 0.0));
  std::vector<std::vector<std::vector<double>>> sweep_regret(
      k_sweep_learners, std::vector<std::vector<double>>(2, std::vector<double>(o.runs, 0.0)));
  std::vector<std::vector<double>> eum(k_sweep_learners, std::vector<double>(2, 0.0));
  std::vector<double> eum_best(2, 0.0), eum_go(2, 0.0), eum_hide(2, 0.0);
  std::optional<double> behaviour_flip;  // san-rl's, over reach_target: the paper's §4.4
  ordered_json flips = ordered_json::object();
  std::vector<std::string> sweep_svgs;
  svg::Chart regret_chart{"Regret against the better fixed policy over the sweep (mean of " + std::to_string(o.runs) +
                              " runs, 95 % band)",
                          "swept priority (the other goal at 1.0)", "regret", {}, {}, std::nullopt, ""};
  for (std::size_t g = 0; g < 2; ++g) {
    svg::Chart chart{std::string("Reconfiguration: ") + swept_goals[g] + " priority swept (" + swept_goals[1 - g] +
                         " 1.0)",
                     std::string(swept_goals[g]) + " priority", "mean reward under those priorities", {}, {},
                     std::nullopt, ""};
    std::vector<svg::Series> reward_curves, regret_curves;
    for (std::size_t l = 0; l < k_sweep_learners; ++l) {
      reward_curves.push_back({sweep_labels[l], {}, {}, {}, {}, sweep_colors[l], false, true});
      regret_curves.push_back({std::string(sweep_labels[l]) + ", " + swept_goals[g], {}, {}, {}, {}, sweep_colors[l],
                               g == 1, true});
    }
    svg::Series go_curve{"always-go", {}, {}, {}, {}, "#2ca02c", true, false};
    svg::Series hide_curve{"hide-when-enemy", {}, {}, {}, {}, "#9467bd", true, false};
    std::vector<bool> previous_go(k_sweep_learners, false);
    std::vector<std::optional<double>> flip(k_sweep_learners);
    for (std::size_t step = 0; step < k_steps; ++step) {
      const double p = 0.5 + 0.1 * static_cast<double>(step);
      const double p_target = g == 0 ? p : 1.0, p_safe = g == 0 ? 1.0 : p;
      const std::uint64_t point = g * k_steps + step;
      const double ra = levels[0].reward(p_target, p_safe).mean, rb = levels[1].reward(p_target, p_safe).mean;
      const auto steps = static_cast<double>(k_steps);
      eum_go[g] += ra / steps;
      eum_hide[g] += rb / steps;
      eum_best[g] += std::max(ra, rb) / steps;
      go_curve.x.push_back(p);
      go_curve.y.push_back(ra);
      hide_curve.x.push_back(p);
      hide_curve.y.push_back(rb);
      for (std::size_t l = 0; l < k_sweep_learners; ++l) {
        const auto rc = l == 0 ? reconfigure(k_san, p_target, p_safe, point)
                        : l == 1 ? reconfigure(k_vector, p_target, p_safe, point)
                        : l == 2 ? retrain(agent::LearnerKind::q_learning, p_target, p_safe, point)
                                 : retrain(agent::LearnerKind::san_rl, p_target, p_safe, point);
        const bool now_go = rc.go_rate.mean > 0.5;
        if (step > 0 && now_go != previous_go[l] && !flip[l]) flip[l] = p;
        previous_go[l] = now_go;
        for (std::size_t r = 0; r < o.runs; ++r) {
          total_regret[l][r] += rc.per_run[r].regret;
          sweep_regret[l][g][r] += rc.per_run[r].regret;
        }
        eum[l][g] += rc.reward.mean / steps;
        auto pt = action_json(rc.go_rate);
        pt["learner"] = sweep_names[l];
        pt["trained"] = l >= 2 ? "at this point" : "at equal priorities";
        pt["goal"] = swept_goals[g];
        pt["priority"] = p;
        pt["priorities"] = {{"reach_target", p_target}, {"stay_safe", p_safe}};
        pt["mean_reward"] = rc.reward.mean;
        pt["reward_ci95"] = {rc.reward.low, rc.reward.high};
        pt["best_fixed_policy"] = k_policy_names[rc.best];
        pt["best_fixed_reward"] = std::max(ra, rb);
        pt["regret"] = rc.regret.mean;
        pt["regret_ci95"] = {rc.regret.low, rc.regret.high};
        sweep.push_back(pt);
        auto& curve = reward_curves[l];
        curve.x.push_back(p);
        curve.y.push_back(rc.reward.mean);
        curve.low.push_back(rc.reward.low);
        curve.high.push_back(rc.reward.high);
        auto& rcurve = regret_curves[l];
        rcurve.x.push_back(p);
        rcurve.y.push_back(rc.regret.mean);
        rcurve.low.push_back(rc.regret.low);
        rcurve.high.push_back(rc.regret.high);
        sweep_csv += std::string(sweep_names[l]) + "," + swept_goals[g] + "," + fmt(p, 2) + "," +
                     pt["enemy_action"].get<std::string>() + "," + fmt(rc.go_rate.mean, 4) + "," +
                     fmt(rc.reward.mean, 6) + "," + fmt(ra, 6) + "," + fmt(rb, 6) + "," + k_policy_names[rc.best] +
                     "," + fmt(rc.regret.mean, 6) + "\n";
      }
    }
    for (std::size_t l = 0; l < k_sweep_learners; ++l)
      flips[sweep_names[l]][swept_goals[g]] = flip[l] ? ordered_json(*flip[l]) : ordered_json(nullptr);
    if (g == 0) behaviour_flip = flip[0];
    chart.series = reward_curves;
    chart.series.push_back(go_curve);
    chart.series.push_back(hide_curve);
    chart.marker_x = flip[0];
    chart.marker_label = flip[0] ? "san-rl's behaviour flips" : "";
    sweep_svgs.push_back(svg::line_chart(chart));
    for (auto& c : regret_curves) regret_chart.series.push_back(std::move(c));
    progress(std::string("reproduce: ") + swept_goals[g] + " sweep done");
  }
  report["reconfigure"]["sweep"] = sweep;
  // Per learner: the regret summed over the sweep's points (mean over runs of each run's sum,
  // and its CI), and the expected utility over the sweep (EUM: the mean over the points of the
  // reward achieved); beside them the fixed policies' and the best fixed policy's EUM.
  ordered_json summary = ordered_json::object();
  for (std::size_t l = 0; l < k_sweep_learners; ++l) {
    auto& j = summary[sweep_names[l]];
    j["trained"] = l >= 2 ? "at each point" : "at equal priorities";
    j["total_regret"] = to_json(estimate_of(total_regret[l]));
    for (std::size_t g = 0; g < 2; ++g) j["regret_by_sweep"][swept_goals[g]] = to_json(estimate_of(sweep_regret[l][g]));
    j["eum"] = 0.5 * (eum[l][0] + eum[l][1]);
    for (std::size_t g = 0; g < 2; ++g) j["eum_by_sweep"][swept_goals[g]] = eum[l][g];
  }
  for (const auto& [name, values] : {std::pair<const char*, const std::vector<double>*>{"best-fixed", &eum_best},
                                     {"always-go", &eum_go},
                                     {"hide-when-enemy", &eum_hide}}) {
    summary[name]["eum"] = 0.5 * ((*values)[0] + (*values)[1]);
    for (std::size_t g = 0; g < 2; ++g) summary[name]["eum_by_sweep"][swept_goals[g]] = (*values)[g];
  }
  report["reconfigure"]["summary"] = summary;
  // Total regret of learner a minus learner b, paired by run (at each point run r of every
  // learner meets the same test episodes).
  auto paired = [&](std::size_t a, std::size_t b) {
    std::vector<double> diff;
    for (std::size_t r = 0; r < o.runs; ++r) diff.push_back(total_regret[a][r] - total_regret[b][r]);
    return to_json(estimate_of(diff));
  };
  report["reconfigure"]["vector_minus_san_rl_total_regret"] = paired(1, 0);
  // What not retraining costs: san-rl trained once minus san-rl retrained at each point.
  report["reconfigure"]["trained_once_minus_retrained_total_regret"] = paired(0, 3);
  report["reconfigure"]["behaviour_flips"] = flips;
  // Where the fixed policies' rewards cross: R_A − R_B = (p ΔT + ΔH)/(p + 1) = 0.
  const double d_time = estimate_of(levels[0].time).mean - estimate_of(levels[1].time).mean;
  const double d_health = estimate_of(levels[0].health).mean - estimate_of(levels[1].health).mean;
  const double reward_flip = d_time != 0 ? -d_health / d_time : 0.0;
  report["reconfigure"]["reward_flip_priority"] = reward_flip;
  report["reconfigure"]["behaviour_flip_priority"] = behaviour_flip ? ordered_json(*behaviour_flip) : ordered_json(nullptr);
  out.files.emplace_back("sweep.csv", sweep_csv);
  out.files.emplace_back("sweep.svg", sweep_svgs[0]);
  out.files.emplace_back("sweep_stay_safe.svg", sweep_svgs[1]);
  out.files.emplace_back("sweep_regret.svg", svg::line_chart(regret_chart));
  progress("reproduce: reconfiguration sweep done");

  // ---- report.md: each result beside the paper's claim ----
  {
    const auto& b = report["before_learning"];
    const auto& learn = report["learning"];
    const auto& rc = report["reconfigure"];
    std::ostringstream md;
    md << "# SAN-RL reproduction (paper section 4)\n\n"
       << o.runs << " independent runs per learner, seed " << o.seed << ", gamma " << o.learner.gamma << ", alpha "
       << o.learner.alpha << ", epsilon " << o.learner.epsilon << "; map `paper` (min_time "
       << fmt(paper.world.min_time(), 2) << " s) and `fig6`. Intervals are 95 % confidence intervals.\n\n"
       << "| claim | paper | here | holds |\n|---|---|---|---|\n";
    const double san_before = b["san_rl"]["mean_reward"].get<double>();
    const double q_before = b["q_learning"]["mean_reward"].get<double>();
    md << "| goal-directed before learning | SAN reaches the target with Q = 0; Q-learning starts near random | "
       << "SAN-RL reward " << fmt(san_before) << ", reach "
       << fmt(100 * b["san_rl"]["reach_rate"]["mean"].get<double>(), 1) << " %; Q-learning reward " << fmt(q_before)
       << ", reach " << fmt(100 * b["q_learning"]["reach_rate"]["mean"].get<double>(), 1) << " %, "
       << fmt(b["q_learning"]["wasted_decisions"].get<double>(), 2) << " wasted decisions per episode ("
       << fmt(100 * b["q_learning"]["wasted_fraction"].get<double>(), 1) << " % of its decisions); SAN-RL wastes "
       << fmt(b["san_rl"]["wasted_decisions"].get<double>(), 0) << " | "
       << (san_before > q_before && b["san_rl"]["wasted_decisions"].get<double>() == 0 ? "yes" : "no") << " |\n";
    auto settle_text = [&](const char* key) {
      const auto& v = learn[key]["settled_by_episode"];
      return v.is_null() ? std::string("never") : "episode " + std::to_string(v.get<std::size_t>());
    };
    const auto& san_settle = learn["san_rl"]["settled_by_episode"];
    const auto& q_settle = learn["q_learning"]["settled_by_episode"];
    const bool san_ok = !san_settle.is_null() && san_settle.get<std::size_t>() <= 100;
    const bool q_ok = !q_settle.is_null() && q_settle.get<std::size_t>() <= 100;
    md << "| learning (Figure 4) | both settle on the better policy in about 50 episodes; similar performance | "
       << "within " << k_settle << " of the better fixed policy's level from " << settle_text("san_rl")
       << " (SAN-RL) and " << settle_text("q_learning") << " (Q-learning); final block " << fmt_ci(final_block[0])
       << " vs " << fmt_ci(final_block[1]) << "; fixed policies " << fmt(levels[0].reward(1, 1).mean)
       << " (always-go), " << fmt(levels[1].reward(1, 1).mean) << " (hide-when-enemy); Q-learning's greedy choice "
       << "with no enemy is the idle Hide in " << fmt(100 * learn["q_learning"]["idle_in_no_enemy_fraction"].get<double>(), 0)
       << " % of runs | " << (san_ok && q_ok ? "yes" : san_ok ? "SAN-RL yes; Q-learning no (see below)" : "no")
       << " |\n";
    md << "| transfer (Figure 6) | the learned policy reaches the target on a new map while avoiding the enemies | "
       << "reach " << fmt(100 * report["transfer"]["reach_rate"].get<double>(), 1) << " %, death "
       << fmt(100 * report["transfer"]["death_rate"].get<double>(), 1) << " % (always-go: reach "
       << fmt(100 * report["transfer"]["always_go"]["reach_rate"].get<double>(), 1) << " %, death "
       << fmt(100 * report["transfer"]["always_go"]["death_rate"].get<double>(), 1) << " %) | "
       << (report["transfer"]["death_rate"].get<double>() < report["transfer"]["always_go"]["death_rate"].get<double>()
               ? "yes"
               : "no")
       << " |\n";
    const double eq_hide = 1 - rc["equal"]["go_fraction"].get<double>();
    const double t_go = rc["target_1_1"]["go_fraction"].get<double>();
    md << "| configurable (Figure 5, 4.4) | trained at 1:1 it hides; at reach_target 1.1 it runs straight, no "
          "retraining | hides in "
       << fmt(100 * eq_hide, 0) << " % of runs at 1:1; runs straight in " << fmt(100 * t_go, 0)
       << " % of runs at 1.1:1 (reward " << fmt(rc["target_1_1"]["mean_reward"].get<double>()) << " vs always-go "
       << fmt(levels[0].reward(1.1, 1.0).mean) << ", hide-when-enemy " << fmt(levels[1].reward(1.1, 1.0).mean)
       << ") | " << (t_go > 0.5 ? (eq_hide > 0.5 ? "yes" : "partly: the flip to running holds, hiding at 1:1 is a coin flip")
                                : "no")
       << " |\n\n";
    md << "## Q-learning and the discount\n\nWith rewards in [-1, 0] and a discount per decision, a decision that only "
          "wastes time looks better to Q-learning than one that makes progress: idling in {} (Hide, not executable) has "
          "the target gamma * max Q({}, .), closer to 0 than the reward GoToTarget leads to. So the baseline learns to idle "
          "until the time limit in many runs, and its test reward stays below both fixed policies. The paper saw "
          "Q-learning \"quickly learn\" that Hide was not valuable; under the reward as WORLD.md reads it, it does not.\n\n";
    md << "## Reconfiguration sweeps\n\nEach goal's priority from 0.5 to 2.0, the other at 1.0. san-rl and "
          "san-rl-vector (one value per goal, combined under the current priorities) are trained once at 1:1; "
          "san-rl and a Q-learner are also retrained at each point, with the reward of that point (the Q-learner "
          "undiscounted, gamma = 1, so that idling is not worth more than any real reward). Regret: the better fixed policy's "
          "reward minus the learner's, both run on the same episode seeds; EUM: the mean over the points of the reward "
          "achieved.\n\n| learner | total regret (95 % CI) | regret, reach_target sweep | regret, stay_safe sweep | EUM "
          "|\n|---|---|---|---|---|\n";
    for (const auto& [name, j] : rc["summary"].items()) {
      if (!j.contains("total_regret")) continue;
      const auto ci = [&](const ordered_json& e) {
        return fmt(e["mean"].get<double>(), 4) + " [" + fmt(e["ci95"][0].get<double>(), 4) + ", " +
               fmt(e["ci95"][1].get<double>(), 4) + "]";
      };
      md << "| " << name << " (trained " << j["trained"].get<std::string>() << ") | " << ci(j["total_regret"]) << " | "
         << ci(j["regret_by_sweep"]["reach_target"]) << " | " << ci(j["regret_by_sweep"]["stay_safe"]) << " | "
         << fmt(j["eum"].get<double>(), 4) << " |\n";
    }
    const auto& d = rc["vector_minus_san_rl_total_regret"];
    md << "\nEUM of the best fixed policy at each point " << fmt(rc["summary"]["best-fixed"]["eum"].get<double>(), 4)
       << ", of always-go " << fmt(rc["summary"]["always-go"]["eum"].get<double>(), 4) << ", of hide-when-enemy "
       << fmt(rc["summary"]["hide-when-enemy"]["eum"].get<double>(), 4)
       << ". Total regret of san-rl-vector minus san-rl, paired by run: " << fmt(d["mean"].get<double>(), 4) << " ["
       << fmt(d["ci95"][0].get<double>(), 4) << ", " << fmt(d["ci95"][1].get<double>(), 4)
       << "]. Total regret of san-rl trained once minus san-rl retrained at each point, paired by run: "
       << fmt(rc["trained_once_minus_retrained_total_regret"]["mean"].get<double>(), 4) << " ["
       << fmt(rc["trained_once_minus_retrained_total_regret"]["ci95"][0].get<double>(), 4) << ", "
       << fmt(rc["trained_once_minus_retrained_total_regret"]["ci95"][1].get<double>(), 4) << "].\n\n"
       << "| goal | priority | best fixed | san-rl: action, reward, regret | san-rl-vector | q-learning (retrained) "
          "| san-rl (retrained) |\n|---|---|---|---|---|---|---|\n";
    const auto& points = rc["sweep"];
    for (std::size_t i = 0; i + k_sweep_learners - 1 < points.size(); i += k_sweep_learners) {
      md << "| " << points[i]["goal"].get<std::string>() << " | " << fmt(points[i]["priority"].get<double>(), 1) << " | "
         << points[i]["best_fixed_policy"].get<std::string>() << " " << fmt(points[i]["best_fixed_reward"].get<double>())
         << " |";
      for (std::size_t l = 0; l < k_sweep_learners; ++l) {
        const auto& pt = points[i + l];
        md << " " << pt["enemy_action"].get<std::string>() << " (" << fmt(pt["go_fraction"].get<double>(), 2) << "), "
           << fmt(pt["mean_reward"].get<double>()) << ", " << fmt(pt["regret"].get<double>(), 4) << " |";
      }
      md << "\n";
    }
    md << "\nThe fixed policies' rewards cross at reach_target = " << fmt(reward_flip, 3)
       << " (stay_safe 1.0); san-rl's majority behaviour flips at "
       << (behaviour_flip ? fmt(*behaviour_flip, 1) : std::string("no point of the sweep")) << ", san-rl-vector's at "
       << (rc["behaviour_flips"]["san-rl-vector"]["reach_target"].is_null()
               ? std::string("no point of the sweep")
               : fmt(rc["behaviour_flips"]["san-rl-vector"]["reach_target"].get<double>(), 1))
       << ".\n\n";
    const auto& bias = report["discount_bias"];
    md << "## What the gamma^i update does with negative rewards\n\n"
       << "hide-when-enemy makes " << fmt(levels[1].decisions.mean(), 2) << " decisions per episode against "
       << fmt(levels[0].decisions.mean(), 2) << " for always-go. The value SAN-RL learns for a decision in {Enemy} is "
       << "E[gamma^i r]: the gap between the two policies' learned targets is "
       << fmt(bias["learned_target_gap_hide_minus_go"].get<double>(), 4) << " where their reward gap is "
       << fmt(bias["reward_gap_hide_minus_go"].get<double>(), 4) << ", a tilt of "
       << fmt(bias["tilt_toward_hide"].get<double>(), 4) << " toward Hide.\n\n"
       << "Figures: `fig4_learning.svg`, `fig5_policies.svg`, `fig6_transfer.svg`, `sweep.svg`, `sweep_stay_safe.svg`, "
          "`sweep_regret.svg`; data in the CSV files "
          "and `report.json`.\n";
    out.files.emplace_back("report.md", md.str());
  }
  return out;
}

}  // namespace sanrl::sim
