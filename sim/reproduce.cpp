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
#include "sim/statistics.hpp"
#include "sim/svg.hpp"

namespace sanrl::sim {
namespace {

using nlohmann::ordered_json;
using agent::EpisodeMode;

constexpr const char* k_policy_names[] = {"always-go", "hide-when-enemy"};
constexpr const char* k_learner_names[] = {"san-rl", "q-learning"};
constexpr agent::LearnerKind k_learners[] = {agent::LearnerKind::san_rl, agent::LearnerKind::q_learning};
// Stream offsets of the experiments, so adding one never shifts another's seeds.
constexpr double k_settle = 0.01;
constexpr std::uint64_t k_learning_stream = 1, k_before_stream = 2, k_policy_stream = 3, k_figure_stream = 4;

ordered_json to_json(const Estimate& e) {
  return {{"mean", e.mean}, {"ci95", {e.low, e.high}}, {"n", e.n}};
}

std::string fmt(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string fmt_ci(const Estimate& e, int digits = 3) {
  return fmt(e.mean, digits) + " [" + fmt(e.low, digits) + ", " + fmt(e.high, digits) + "]";
}


std::unique_ptr<agent::Learner> make_fixed_policy(std::string_view name,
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
  LearnerRuns runs[2];
  Estimate final_block[2];
  for (std::size_t l = 0; l < 2; ++l) {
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
  const char* colors[] = {"#1f77b4", "#ff7f0e"};
  for (std::size_t l = 0; l < 2; ++l) {
    const std::string key = l == 0 ? "san_rl" : "q_learning";
    ordered_json curve = ordered_json::array(), band = ordered_json::array(), hide_fraction = ordered_json::array();
    svg::Series series{k_learner_names[l], {}, {}, {}, {}, colors[l], false, true};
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
  // Each trained agent at new priorities: its greedy choice in {Enemy}, its reward over test
  // episodes, and the regret against the better fixed policy run on the very same episode
  // seeds (paired, so the difference is not drowned by the episodes' own noise).
  struct Reconfigured {
    Estimate go_rate, reward, regret;
    std::size_t best = 0;  // the better fixed policy at these priorities
  };
  auto reconfigure = [&](double p_target, double p_safe, std::size_t episodes) {
    Reconfigured result;
    result.best = levels[0].reward(p_target, p_safe).mean >= levels[1].reward(p_target, p_safe).mean ? 0 : 1;
    std::size_t goes = 0;
    RunningStats reward, regret;
    for (auto& a : runs[0].trained) {
      auto& learner = a->learner();
      const auto previous = learner.priorities();
      if (auto err = learner.set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
      goes += learner.greedy_choice(enemy_state) == go;
      agent::Agent best(make_fixed_policy(k_policy_names[result.best], net), a->seed(), a->episodes());
      if (auto err = best.learner().set_priorities(weights(p_target, p_safe))) throw std::logic_error(err->what());
      for (std::size_t e = 0; e < episodes; ++e) {
        const double r = a->run_episode(paper.world, paper.binding, EpisodeMode::test).reward;
        const double rb = best.run_episode(paper.world, paper.binding, EpisodeMode::test).reward;
        reward.add(r);
        regret.add(rb - r);
      }
      (void)learner.set_priorities(previous);
    }
    result.go_rate = wilson(goes, o.runs);
    result.reward = reward.estimate();
    result.regret = regret.estimate();
    return result;
  };
  auto action_json = [&](const Estimate& go_rate) {
    return ordered_json{{"enemy_action", go_rate.mean > 0.5 ? "GoToTarget" : "Hide"},
                        {"go_fraction", go_rate.mean},
                        {"go_fraction_ci95", {go_rate.low, go_rate.high}},
                        {"runs", o.runs}};
  };
  {
    auto setting = [&](double p_target, double p_safe) {
      const auto r = reconfigure(p_target, p_safe, o.sweep_episodes);
      auto j = action_json(r.go_rate);
      j["priorities"] = {{"reach_target", p_target}, {"stay_safe", p_safe}};
      j["mean_reward"] = r.reward.mean;
      j["reward"] = to_json(r.reward);
      j["regret"] = to_json(r.regret);
      j["always_go_reward"] = levels[0].reward(p_target, p_safe).mean;
      j["hide_when_enemy_reward"] = levels[1].reward(p_target, p_safe).mean;
      return j;
    };
    report["reconfigure"]["equal"] = setting(1.0, 1.0);
    report["reconfigure"]["target_1_1"] = setting(1.1, 1.0);
    report["reconfigure"]["safe_1_1"] = setting(1.0, 1.1);
  }
  ordered_json sweep = ordered_json::array();
  svg::Series agent_curve{"san-rl (trained at 1:1, reconfigured)", {}, {}, {}, {}, "#1f77b4", false, true};
  svg::Series go_curve{"always-go", {}, {}, {}, {}, "#2ca02c", true, false};
  svg::Series hide_curve{"hide-when-enemy", {}, {}, {}, {}, "#9467bd", true, false};
  std::string sweep_csv = "learner,priority,enemy_action,go_fraction,mean_reward,always_go,hide_when_enemy,regret\n";
  std::optional<double> behaviour_flip;
  bool previous_go = false;
  for (int step = 0; step <= 15; ++step) {
    const double p = 0.5 + 0.1 * step;
    const auto rc = reconfigure(p, 1.0, o.sweep_episodes);
    const auto& go_rate = rc.go_rate;
    const auto& reward = rc.reward;
    const double ra = levels[0].reward(p, 1.0).mean, rb = levels[1].reward(p, 1.0).mean;
    const double regret = rc.regret.mean;
    const bool now_go = go_rate.mean > 0.5;
    if (step > 0 && now_go != previous_go && !behaviour_flip) behaviour_flip = p;
    previous_go = now_go;
    auto point = action_json(go_rate);
    point["learner"] = "san-rl";
    point["priority"] = p;
    point["mean_reward"] = reward.mean;
    point["reward_ci95"] = {reward.low, reward.high};
    point["best_fixed_policy"] = k_policy_names[rc.best];
    point["best_fixed_reward"] = std::max(ra, rb);
    point["regret"] = regret;
    point["regret_ci95"] = {rc.regret.low, rc.regret.high};
    sweep.push_back(point);
    agent_curve.x.push_back(p);
    agent_curve.y.push_back(reward.mean);
    agent_curve.low.push_back(reward.low);
    agent_curve.high.push_back(reward.high);
    go_curve.x.push_back(p);
    go_curve.y.push_back(ra);
    hide_curve.x.push_back(p);
    hide_curve.y.push_back(rb);
    sweep_csv += "san-rl," + fmt(p, 2) + "," + point["enemy_action"].get<std::string>() + "," + fmt(go_rate.mean, 4) +
                 "," + fmt(reward.mean, 6) + "," + fmt(ra, 6) + "," + fmt(rb, 6) + "," + fmt(regret, 6) + "\n";
  }
  report["reconfigure"]["sweep"] = sweep;
  // Where the fixed policies' rewards cross: R_A − R_B = (p ΔT + ΔH)/(p + 1) = 0.
  const double d_time = estimate_of(levels[0].time).mean - estimate_of(levels[1].time).mean;
  const double d_health = estimate_of(levels[0].health).mean - estimate_of(levels[1].health).mean;
  const double reward_flip = d_time != 0 ? -d_health / d_time : 0.0;
  report["reconfigure"]["reward_flip_priority"] = reward_flip;
  report["reconfigure"]["behaviour_flip_priority"] = behaviour_flip ? ordered_json(*behaviour_flip) : ordered_json(nullptr);
  out.files.emplace_back("sweep.csv", sweep_csv);
  svg::Chart sweep_chart{"Reconfiguration: reach_target priority swept (stay_safe 1.0), no retraining",
                         "reach_target priority", "mean reward under those priorities",
                         {agent_curve, go_curve, hide_curve}, {}, behaviour_flip,
                         behaviour_flip ? "behaviour flips" : ""};
  out.files.emplace_back("sweep.svg", svg::line_chart(sweep_chart));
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
    md << "## Reconfiguration sweep (stay_safe 1.0)\n\nRegret: the better fixed policy's reward minus the agent's, both "
          "run on the same episode seeds.\n\n| reach_target | enemy action (fraction running) | reward | best "
          "fixed | regret (95 % CI) |\n|---|---|---|---|---|\n";
    for (const auto& pt : rc["sweep"])
      md << "| " << fmt(pt["priority"].get<double>(), 1) << " | " << pt["enemy_action"].get<std::string>() << " ("
         << fmt(pt["go_fraction"].get<double>(), 2) << ") | " << fmt(pt["mean_reward"].get<double>()) << " | "
         << pt["best_fixed_policy"].get<std::string>() << " " << fmt(pt["best_fixed_reward"].get<double>()) << " | "
         << fmt(pt["regret"].get<double>(), 4) << " [" << fmt(pt["regret_ci95"][0].get<double>(), 4) << ", "
         << fmt(pt["regret_ci95"][1].get<double>(), 4) << "] |\n";
    md << "\nThe fixed policies' rewards cross at reach_target = " << fmt(reward_flip, 3)
       << " (stay_safe 1.0); the agent's majority behaviour flips at "
       << (behaviour_flip ? fmt(*behaviour_flip, 1) : std::string("no point of the sweep")) << ".\n\n";
    const auto& bias = report["discount_bias"];
    md << "## What the gamma^i update does with negative rewards\n\n"
       << "hide-when-enemy makes " << fmt(levels[1].decisions.mean(), 2) << " decisions per episode against "
       << fmt(levels[0].decisions.mean(), 2) << " for always-go. The value SAN-RL learns for a decision in {Enemy} is "
       << "E[gamma^i r]: the gap between the two policies' learned targets is "
       << fmt(bias["learned_target_gap_hide_minus_go"].get<double>(), 4) << " where their reward gap is "
       << fmt(bias["reward_gap_hide_minus_go"].get<double>(), 4) << ", a tilt of "
       << fmt(bias["tilt_toward_hide"].get<double>(), 4) << " toward Hide.\n\n"
       << "Figures: `fig4_learning.svg`, `fig5_policies.svg`, `fig6_transfer.svg`, `sweep.svg`; data in the CSV files "
          "and `report.json`.\n";
    out.files.emplace_back("report.md", md.str());
  }
  return out;
}

}  // namespace sanrl::sim
