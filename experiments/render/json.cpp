// report.json: the typed results as JSON, in the order and with the keys the report has
// always had (a reader of report.json sees the same document).
#include "experiments/render/format.hpp"
#include "experiments/render/render.hpp"

namespace sanrl::experiments {
namespace {

using nlohmann::ordered_json;

ordered_json level_json(const PolicyLevel& l) {
  const auto n = l.episodes.size();
  return {{"mean_reward", l.reward(1, 1).mean},
          {"reward", to_json(l.reward(1, 1))},
          {"reward_target_1_1", to_json(l.reward(1.1, 1.0))},
          {"components", {{"reach_target", l.mean_component(0)}, {"stay_safe", l.mean_component(1)}}},
          {"reach_rate", to_json(wilson(l.count(sim::Outcome::reached), n))},
          {"death_rate", to_json(wilson(l.count(sim::Outcome::dead), n))},
          {"timeout_rate", static_cast<double>(l.count(sim::Outcome::timeout)) / static_cast<double>(n)},
          {"mean_time", l.mean_time()},
          {"decisions_per_episode", l.mean_decisions()},
          {"san_rl_enemy_target", to_json(l.enemy_target.estimate())}};
}

ordered_json action_json(const Estimate& go_rate, std::size_t runs) {
  return ordered_json{{"enemy_action", go_rate.mean > 0.5 ? "GoToTarget" : "Hide"},
                      {"go_fraction", go_rate.mean},
                      {"go_fraction_ci95", {go_rate.low, go_rate.high}},
                      {"runs", runs}};
}

ordered_json curve_json(const std::vector<Estimate>& curve) {
  ordered_json points = ordered_json::array();
  for (const auto& e : curve) points.push_back(e.mean);
  return points;
}

ordered_json band_json(const std::vector<Estimate>& curve) {
  ordered_json band = ordered_json::array();
  for (const auto& e : curve) band.push_back({e.low, e.high});
  return band;
}

ordered_json errands_json(const Errands& e) {
  return {{"mean_reward", e.reward.mean()},
          {"reward", to_json(e.reward.estimate())},
          {"mail_time", e.mail_time.mean()},
          {"trash_time", e.trash_time.mean()},
          {"mail_first_fraction", e.mail_first_fraction()},
          {"wasted_decisions", e.wasted.mean()},
          {"episodes", e.n}};
}

}  // namespace

ordered_json to_json(const NavigationResult& r) {
  const auto& o = r.options;
  const auto& levels = r.levels;
  ordered_json report;
  report["paper"] = "Gaines et al. 2002, SAN-RL, section 4";
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.train_episodes},
                        {"tests_per_episode", o.tests_per_episode},
                        {"block", o.block},
                        {"gamma", o.learner.gamma},
                        {"alpha", o.learner.alpha},
                        {"epsilon", o.learner.epsilon},
                        {"omega", r.omega},
                        {"min_time", r.min_time}};
  report["policies"]["always_go"] = level_json(levels[0]);
  report["policies"]["hide_when_enemy"] = level_json(levels[1]);
  report["discount_bias"] = {{"reward_gap_hide_minus_go", r.bias.reward_gap},
                             {"learned_target_gap_hide_minus_go", r.bias.target_gap},
                             {"tilt_toward_hide", r.bias.tilt},
                             {"decisions_per_episode",
                              {{"always_go", levels[0].mean_decisions()}, {"hide_when_enemy", levels[1].mean_decisions()}}}};
  for (const auto& l : r.learning) {
    auto& j = report["learning"][l.key];
    j["curve"] = curve_json(l.curve);
    j["band"] = band_json(l.curve);
    j["block_episodes"] = o.block;
    j["hide_fraction"] = l.hide_fraction;
    j["settled_by_episode"] = or_null(l.settled_by_episode);
    j["settle_tolerance"] = k_settle;
    j["final_block"] = to_json(l.final_block());
    j["wasted_decisions_per_run"] = to_json(l.wasted_per_run);
    j["idle_in_no_enemy_fraction"] = l.idle_in_no_enemy_fraction;
  }
  for (const auto& b : r.before)
    report["before_learning"][b.key] = {{"mean_reward", b.reward.mean()},
                                        {"reward", to_json(b.reward.estimate())},
                                        {"reach_rate", to_json(b.reach)},
                                        {"wasted_decisions", b.wasted.mean()},
                                        {"decisions", b.decisions.mean()},
                                        {"wasted_fraction", b.wasted_fraction()},
                                        {"episodes", b.episodes}};
  const auto& t = r.transfer;
  report["transfer"] = {{"map", "fig6"},
                        {"reach_rate", wilson(t.reached, t.episodes).mean},
                        {"death_rate", wilson(t.dead, t.episodes).mean},
                        {"reach", to_json(wilson(t.reached, t.episodes))},
                        {"death", to_json(wilson(t.dead, t.episodes))},
                        {"always_go",
                         {{"reach_rate", wilson(t.go_reached, t.episodes).mean},
                          {"death_rate", wilson(t.go_dead, t.episodes).mean}}},
                        {"episodes", t.episodes}};
  auto& rc = report["reconfigure"];
  for (const auto& s : r.settings) {
    auto j = action_json(s.at.go_rate, o.runs);
    j["priorities"] = {{"reach_target", s.p_target}, {"stay_safe", s.p_safe}};
    j["mean_reward"] = s.at.reward.mean;
    j["reward"] = to_json(s.at.reward);
    j["regret"] = to_json(s.at.regret);
    j["always_go_reward"] = s.always_go_reward;
    j["hide_when_enemy_reward"] = s.hide_when_enemy_reward;
    rc[s.key] = j;
  }
  const auto& learners = sweep_learners();
  ordered_json sweep = ordered_json::array();
  for (const auto& p : r.sweep) {
    auto pt = action_json(p.at.go_rate, o.runs);
    pt["learner"] = learners[p.learner].name;
    pt["trained"] = learners[p.learner].retrained ? "at this point" : "at equal priorities";
    pt["goal"] = k_swept_goals[p.goal];
    pt["priority"] = p.priority;
    pt["priorities"] = {{"reach_target", p.p_target}, {"stay_safe", p.p_safe}};
    pt["mean_reward"] = p.at.reward.mean;
    pt["reward_ci95"] = {p.at.reward.low, p.at.reward.high};
    pt["best_fixed_policy"] = k_policy_names[p.at.best];
    pt["best_fixed_reward"] = p.best_fixed_reward;
    pt["regret"] = p.at.regret.mean;
    pt["regret_ci95"] = {p.at.regret.low, p.at.regret.high};
    sweep.push_back(pt);
  }
  rc["sweep"] = sweep;
  // Per learner: the regret summed over the sweep's points (mean over runs of each run's sum,
  // and its CI), and the expected utility over the sweep (EUM: the mean over the points of the
  // reward achieved); beside them the fixed policies' and the best fixed policy's EUM.
  ordered_json summary = ordered_json::object();
  for (std::size_t l = 0; l < k_sweep_learners; ++l) {
    const auto& s = r.summary[l];
    auto& j = summary[learners[l].name];
    j["trained"] = learners[l].retrained ? "at each point" : "at equal priorities";
    j["total_regret"] = to_json(s.total_regret);
    for (std::size_t g = 0; g < 2; ++g) j["regret_by_sweep"][k_swept_goals[g]] = to_json(s.regret_by_sweep[g]);
    j["eum"] = 0.5 * (s.eum[0] + s.eum[1]);
    for (std::size_t g = 0; g < 2; ++g) j["eum_by_sweep"][k_swept_goals[g]] = s.eum[g];
  }
  const char* fixed_names[] = {"best-fixed", "always-go", "hide-when-enemy"};
  for (std::size_t f = 0; f < 3; ++f) {
    const auto& values = r.fixed_eum[f];
    summary[fixed_names[f]]["eum"] = 0.5 * (values[0] + values[1]);
    for (std::size_t g = 0; g < 2; ++g) summary[fixed_names[f]]["eum_by_sweep"][k_swept_goals[g]] = values[g];
  }
  rc["summary"] = summary;
  rc["vector_minus_san_rl_total_regret"] = to_json(r.vector_minus_san_rl);
  rc["trained_once_minus_retrained_total_regret"] = to_json(r.trained_once_minus_retrained);
  ordered_json flips = ordered_json::object();
  for (std::size_t l = 0; l < k_sweep_learners; ++l)
    for (std::size_t g = 0; g < 2; ++g) flips[learners[l].name][k_swept_goals[g]] = or_null(r.flips[l][g]);
  rc["behaviour_flips"] = flips;
  rc["reward_flip_priority"] = r.reward_flip;
  rc["behaviour_flip_priority"] = or_null(r.behaviour_flip());
  return report;
}

ordered_json to_json(const OfficeResult& r) {
  const auto& o = r.options;
  ordered_json report;
  report["domain"] = "office";
  report["paper"] = "Gaines et al. 2002, SAN-RL, section 1 (the office robot) and section 5 (more complicated domains)";
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.train_episodes},
                        {"tests_per_episode", o.tests_per_episode},
                        {"block", o.block},
                        {"sweep_episodes", o.sweep_episodes},
                        {"gamma", o.learner.gamma},
                        {"alpha", o.learner.alpha},
                        {"epsilon", o.learner.epsilon},
                        {"omega", r.omega}};
  report["world"] = sim::to_json(r.domain);
  report["learning"]["best_observed_return"] = r.best;
  report["learning"]["threshold_95"] = r.threshold;
  for (const auto& l : r.learners)
    report["learning"][l.key] = {
        {"curve", curve_json(l.curve)},
        {"band", band_json(l.curve)},
        {"episodes_to_95", or_null(l.episodes_to_95)},
        {"runs_reaching_95", l.runs_reaching_95},
        {"episodes_to_95_per_run", l.episodes_to_95_per_run ? to_json(*l.episodes_to_95_per_run) : ordered_json(nullptr)},
        {"final_block", to_json(l.curve.back())},
        {"wasted_decisions_per_episode", to_json(l.wasted)},
        {"decisions_per_episode", l.decisions.mean},
        {"wasted_fraction", l.decisions.mean > 0 ? l.wasted.mean / l.decisions.mean : 0.0}};
  ordered_json sweep = ordered_json::array();
  for (const auto& p : r.sweep)
    sweep.push_back({{"learner", r.learners[k_office_sweepers[p.sweeper]].name},
                     {"goal", p.goal},
                     {"priority", p.priority},
                     {"priorities", {{"deliver_mail", p.p_mail}, {"collect_trash", p.p_trash}}},
                     {"mean_reward", p.mean_reward},
                     {"mail_first_fraction", p.mail_first_fraction()},
                     {"best_order", k_order_names[p.best_order]},
                     {"best_order_reward", p.order_reward[p.best_order]},
                     {"orders", {{k_order_names[0], p.order_reward[0]}, {k_order_names[1], p.order_reward[1]}}},
                     {"regret", p.regret.mean},
                     {"regret_ci95", {p.regret.low, p.regret.high}}});
  auto& rc = report["reconfigure"];
  rc["sweep"] = sweep;
  for (std::size_t s = 0; s < 2; ++s) rc["total_regret"][r.learners[k_office_sweepers[s]].name] = to_json(r.total_regret[s]);
  rc["vector_minus_san_rl_total_regret"] = to_json(r.vector_minus_san_rl);
  for (std::size_t s = 0; s < 2; ++s)
    for (const auto& u : r.urgency) {
      rc[u.key][r.learners[k_office_sweepers[s]].name] = errands_json(u.by_sweeper[s]);
      rc[u.key]["priorities"] = {{"deliver_mail", u.p_mail}, {"collect_trash", u.p_trash}};
    }
  return report;
}

ordered_json to_json(const StudyResult& r) {
  const auto& o = r.options;
  ordered_json report;
  report["name"] = r.name;
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.train_episodes},
                        {"block", o.block},
                        {"tests_per_block", k_tests_per_block},
                        {"sweep_episodes", o.study_episodes},
                        {"points", r.points.size()}};
  for (std::size_t k = 0; k < r.references.size(); ++k)
    report["references_at_training_priorities"][r.references[k]] = r.reference_at_training[k];
  report["best_reference"] = r.best_reference;
  report["threshold_95"] = r.threshold;
  ordered_json learning = ordered_json::object();
  for (const auto& l : r.learners)
    learning[l.name] = {
        {"curve", curve_json(l.curve)},
        {"final_block", to_json(l.final_block)},
        {"final_block_minus_best_reference", to_json(l.final_block_minus_best_reference)},
        {"episodes_to_95", or_null(l.episodes_to_95)},
        {"runs_reaching_95", l.runs_reaching_95},
        {"episodes_to_95_per_run", l.episodes_to_95_per_run ? to_json(*l.episodes_to_95_per_run) : ordered_json(nullptr)},
        {"wasted_decisions_per_episode", to_json(l.wasted)},
        {"undecided_decisions_per_episode", to_json(l.undecided)}};
  report["learning"] = learning;
  ordered_json sweep = ordered_json::array();
  for (const auto& p : r.points) {
    ordered_json priorities = ordered_json::object();
    for (std::size_t j = 0; j < r.goal_names.size(); ++j) priorities[r.goal_names[j]] = p.priorities[j];
    for (std::size_t l = 0; l < r.learners.size(); ++l)
      sweep.push_back({{"learner", r.learners[l].name},
                       {"goal", p.goal},
                       {"priorities", priorities},
                       {"mean_reward", p.reward[l].mean},
                       {"best_reference", r.references[p.best]},
                       {"best_reference_reward", p.best_reward},
                       {"regret", p.regret[l].mean},
                       {"regret_ci95", {p.regret[l].low, p.regret[l].high}}});
  }
  report["sweep"] = sweep;
  ordered_json summary = ordered_json::object();
  for (const auto& l : r.learners)
    summary[l.name] = {{"total_regret", to_json(l.total_regret)},
                       {"minus_san_rl_total_regret", to_json(l.minus_san_rl_total_regret)},
                       {"eum", l.eum}};
  summary["best reference"] = {{"eum", r.eum_best}};
  report["summary"] = summary;
  return report;
}

}  // namespace sanrl::experiments
