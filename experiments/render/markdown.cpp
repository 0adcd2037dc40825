// report.md: each result beside the paper's claim, written from the typed results.
#include <sstream>

#include "experiments/render/format.hpp"
#include "experiments/render/render.hpp"

namespace sanrl::experiments {

std::string markdown(const NavigationResult& r) {
  const auto& o = r.options;
  const auto& levels = r.levels;
  const auto& san_before = r.before[0];
  const auto& q_before = r.before[1];
  const auto& san = r.learning[0];
  const auto& q = r.learning[1];
  const auto& t = r.transfer;
  std::ostringstream md;
  md << "# SAN-RL reproduction (paper section 4)\n\n"
     << o.runs << " independent runs per learner, seed " << o.seed << ", gamma " << o.learner.gamma << ", alpha "
     << o.learner.alpha << ", epsilon " << o.learner.epsilon << "; map `paper` (min_time " << fmt(r.min_time, 2)
     << " s) and `fig6`. Intervals are 95 % confidence intervals.\n\n"
     << "| claim | paper | here | holds |\n|---|---|---|---|\n";
  md << "| goal-directed before learning | SAN reaches the target with Q = 0; Q-learning starts near random | "
     << "SAN-RL reward " << fmt(san_before.reward.mean()) << ", reach " << fmt(100 * san_before.reach.mean, 1)
     << " %; Q-learning reward " << fmt(q_before.reward.mean()) << ", reach " << fmt(100 * q_before.reach.mean, 1)
     << " %, " << fmt(q_before.wasted.mean(), 2) << " wasted decisions per episode ("
     << fmt(100 * q_before.wasted_fraction(), 1) << " % of its decisions); SAN-RL wastes "
     << fmt(san_before.wasted.mean(), 0) << " | "
     << (san_before.reward.mean() > q_before.reward.mean() && san_before.wasted.mean() == 0 ? "yes" : "no") << " |\n";
  auto settle_text = [](const LearnerCurve& c) {
    return c.settled_by_episode ? "episode " + std::to_string(*c.settled_by_episode) : std::string("never");
  };
  const bool san_ok = san.settled_by_episode && *san.settled_by_episode <= 100;
  const bool q_ok = q.settled_by_episode && *q.settled_by_episode <= 100;
  md << "| learning (Figure 4) | both settle on the better policy in about 50 episodes; similar performance | "
     << "within " << k_settle << " of the better fixed policy's level from " << settle_text(san) << " (SAN-RL) and "
     << settle_text(q) << " (Q-learning); final block " << fmt_ci(san.final_block()) << " vs "
     << fmt_ci(q.final_block()) << "; fixed policies " << fmt(levels[0].reward(1, 1).mean) << " (always-go), "
     << fmt(levels[1].reward(1, 1).mean) << " (hide-when-enemy); Q-learning's greedy choice "
     << "with no enemy is the idle Hide in " << fmt(100 * q.idle_in_no_enemy_fraction, 0) << " % of runs | "
     << (san_ok && q_ok ? "yes" : san_ok ? "SAN-RL yes; Q-learning no (see below)" : "no") << " |\n";
  const double reach = wilson(t.reached, t.episodes).mean, death = wilson(t.dead, t.episodes).mean;
  const double go_death = wilson(t.go_dead, t.episodes).mean;
  md << "| transfer (Figure 6) | the learned policy reaches the target on a new map while avoiding the enemies | "
     << "reach " << fmt(100 * reach, 1) << " %, death " << fmt(100 * death, 1) << " % (always-go: reach "
     << fmt(100 * wilson(t.go_reached, t.episodes).mean, 1) << " %, death " << fmt(100 * go_death, 1) << " %) | "
     << (death < go_death ? "yes" : "no") << " |\n";
  const auto& equal = r.settings[0];
  const auto& target = r.settings[1];
  const double eq_hide = 1 - equal.at.go_rate.mean;
  const double t_go = target.at.go_rate.mean;
  md << "| configurable (Figure 5, 4.4) | trained at 1:1 it hides; at reach_target 1.1 it runs straight, no "
        "retraining | hides in "
     << fmt(100 * eq_hide, 0) << " % of runs at 1:1; runs straight in " << fmt(100 * t_go, 0)
     << " % of runs at 1.1:1 (reward " << fmt(target.at.reward.mean) << " vs always-go "
     << fmt(levels[0].reward(1.1, 1.0).mean) << ", hide-when-enemy " << fmt(levels[1].reward(1.1, 1.0).mean) << ") | "
     << (t_go > 0.5 ? (eq_hide > 0.5 ? "yes" : "partly: the flip to running holds, hiding at 1:1 is a coin flip") : "no")
     << " |\n\n";
  md << "## Q-learning and the discount\n\nWith rewards in [-1, 0] and a discount per decision, a decision that only "
        "wastes time looks better to Q-learning than one that makes progress: idling in {} (Hide, not executable) has "
        "the target gamma * max Q({}, .), closer to 0 than the reward GoToTarget leads to. So the baseline learns to idle "
        "until the time limit in many runs, and its test reward stays below both fixed policies. The paper saw "
        "Q-learning \"quickly learn\" that Hide was not valuable; under this world's reward (docs/navigation-world.md), it does not.\n\n";
  md << "## Reconfiguration sweeps\n\nEach goal's priority from 0.5 to 2.0, the other at 1.0. san-rl and "
        "san-rl-vector (one value per goal, combined under the current priorities) are trained once at 1:1; "
        "san-rl and a Q-learner are also retrained at each point, with the reward of that point (the Q-learner "
        "undiscounted, gamma = 1, so that idling is not worth more than any real reward). Regret: the better fixed policy's "
        "reward minus the learner's, both run on the same episode seeds; EUM: the mean over the points of the reward "
        "achieved.\n\n| learner | total regret (95 % CI) | regret, reach_target sweep | regret, stay_safe sweep | EUM "
        "|\n|---|---|---|---|---|\n";
  const auto& learners = sweep_learners();
  for (std::size_t l = 0; l < k_sweep_learners; ++l) {
    const auto& s = r.summary[l];
    md << "| " << learners[l].name << " (trained " << (learners[l].retrained ? "at each point" : "at equal priorities")
       << ") | " << fmt_ci(s.total_regret, 4) << " | " << fmt_ci(s.regret_by_sweep[0], 4) << " | "
       << fmt_ci(s.regret_by_sweep[1], 4) << " | " << fmt(0.5 * (s.eum[0] + s.eum[1]), 4) << " |\n";
  }
  auto eum = [&](std::size_t f) { return fmt(0.5 * (r.fixed_eum[f][0] + r.fixed_eum[f][1]), 4); };
  md << "\nEUM of the best fixed policy at each point " << eum(0) << ", of always-go " << eum(1)
     << ", of hide-when-enemy " << eum(2) << ". Total regret of san-rl-vector minus san-rl, paired by run: "
     << fmt_ci(r.vector_minus_san_rl, 4)
     << ". Total regret of san-rl trained once minus san-rl retrained at each point, paired by run: "
     << fmt_ci(r.trained_once_minus_retrained, 4) << ".\n\n"
     << "| goal | priority | best fixed | san-rl: action, reward, regret | san-rl-vector | q-learning (retrained) "
        "| san-rl (retrained) |\n|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i + k_sweep_learners - 1 < r.sweep.size(); i += k_sweep_learners) {
    const auto& first = r.sweep[i];
    md << "| " << k_swept_goals[first.goal] << " | " << fmt(first.priority, 1) << " | " << k_policy_names[first.at.best]
       << " " << fmt(first.best_fixed_reward) << " |";
    for (std::size_t l = 0; l < k_sweep_learners; ++l) {
      const auto& pt = r.sweep[i + l];
      md << " " << (pt.at.go_rate.mean > 0.5 ? "GoToTarget" : "Hide") << " (" << fmt(pt.at.go_rate.mean, 2) << "), "
         << fmt(pt.at.reward.mean) << ", " << fmt(pt.at.regret.mean, 4) << " |";
    }
    md << "\n";
  }
  const auto& vector_flip = r.flips[1][0];
  md << "\nThe fixed policies' rewards cross at reach_target = " << fmt(r.reward_flip, 3)
     << " (stay_safe 1.0); san-rl's majority behaviour flips at "
     << (r.behaviour_flip() ? fmt(*r.behaviour_flip(), 1) : std::string("no point of the sweep")) << ", san-rl-vector's at "
     << (vector_flip ? fmt(*vector_flip, 1) : std::string("no point of the sweep")) << ".\n\n";
  md << "## What the gamma^i update does with negative rewards\n\n"
     << "hide-when-enemy makes " << fmt(levels[1].mean_decisions(), 2) << " decisions per episode against "
     << fmt(levels[0].mean_decisions(), 2) << " for always-go. The value SAN-RL learns for a decision in {Enemy} is "
     << "E[gamma^i r]: the gap between the two policies' learned targets is " << fmt(r.bias.target_gap, 4)
     << " where their reward gap is " << fmt(r.bias.reward_gap, 4) << ", a tilt of " << fmt(r.bias.tilt, 4)
     << " toward Hide.\n\n"
     << "Figures: `fig4_learning.svg`, `fig5_policies.svg`, `fig6_transfer.svg`, `sweep.svg`, `sweep_stay_safe.svg`, "
        "`sweep_regret.svg`; data in the CSV files "
        "and `report.json`.\n";
  return md.str();
}

std::string markdown(const OfficeResult& r) {
  const auto& o = r.options;
  std::ostringstream md;
  auto reach_text = [&](const OfficeLearner& l) {
    return l.episodes_to_95 ? "episode " + std::to_string(*l.episodes_to_95)
                            : std::string("not within ") + std::to_string(o.train_episodes) + " episodes";
  };
  md << "# SAN-RL on the office domain (the paper's introduction)\n\n"
     << o.runs << " runs per learner, seed " << o.seed << ", " << o.train_episodes << " training episodes each "
     << "followed by " << o.tests_per_episode << " greedy tests, gamma " << o.learner.gamma << ", alpha "
     << o.learner.alpha << ", epsilon " << o.learner.epsilon << ". Intervals are 95 % confidence intervals.\n\n"
     << "## Learning at equal priorities (`office_learning.svg`)\n\nBest observed return " << fmt(r.best, 4)
     << "; 95 % of it, from the floor of -1: " << fmt(r.threshold, 4) << ".\n\n"
     << "| learner | mean curve reaches 95 % | runs reaching it | final block | wasted decisions per training "
        "episode |\n|---|---|---|---|---|\n";
  for (const auto& l : r.learners) {
    const double wasted_fraction = l.decisions.mean > 0 ? l.wasted.mean / l.decisions.mean : 0.0;
    md << "| " << l.name << " | " << reach_text(l) << " | " << l.runs_reaching_95 << " of " << o.runs << " | "
       << fmt_ci(l.curve.back()) << " | " << fmt(l.wasted.mean, 2) << " (" << fmt(100 * wasted_fraction, 1)
       << " % of its decisions) |\n";
  }
  md << "\n## The urgent package: trained at 1:1, then deliver_mail " << k_urgent << " (no retraining)\n\n"
     << "| learner | priorities | reward | mail delivered at (s) | trash collected at (s) | mail first |\n"
        "|---|---|---|---|---|---|\n";
  for (std::size_t s = 0; s < 2; ++s)
    for (const auto& u : r.urgency) {
      const auto& e = u.by_sweeper[s];
      md << "| " << r.learners[k_office_sweepers[s]].name << " | " << u.key << " | " << fmt(e.reward.mean()) << " | "
         << fmt(e.mail_time.mean(), 1) << " | " << fmt(e.trash_time.mean(), 1) << " | "
         << fmt(100 * e.mail_first_fraction(), 0) << " % |\n";
    }
  md << "\n## Sweep regret (`office_sweep_regret.svg`)\n\nEach goal's priority over 0.5 .. 2.0, the other at 1; "
        "regret against the better of the two scripted orders (trash-on-the-way, mail-first) on the same episodes, "
        "summed over the 14 points. san-rl "
     << fmt_ci(r.total_regret[0], 4) << ", san-rl-vector " << fmt_ci(r.total_regret[1], 4)
     << "; vector minus san-rl, paired by run: " << fmt_ci(r.vector_minus_san_rl, 4) << ".\n\n"
     << "| goal | priority | better order | san-rl: reward, regret, mail first | san-rl-vector |\n"
        "|---|---|---|---|---|\n";
  for (std::size_t i = 0; i + 1 < r.sweep.size(); i += 2) {
    const auto& first = r.sweep[i];
    md << "| " << first.goal << " | " << fmt(first.priority, 2) << " | " << k_order_names[first.best_order] << " "
       << fmt(first.order_reward[first.best_order]) << " |";
    for (std::size_t s = 0; s < 2; ++s) {
      const auto& p = r.sweep[i + s];
      md << " " << fmt(p.mean_reward) << ", " << fmt(p.regret.mean, 4) << ", " << fmt(100 * p.mail_first_fraction(), 0)
         << " % |";
    }
    md << "\n";
  }
  return md.str();
}

std::string markdown(const StudyResult& r) {
  const auto& o = r.options;
  std::ostringstream md;
  md << "## Every learner on " << r.name << "\n\n"
     << o.runs << " runs per learner (seed " << o.seed << "), " << o.train_episodes
     << " training episodes at the network's priorities, " << k_tests_per_block << " greedy tests after every "
     << o.block << "; then, without retraining, " << r.points.size() << " priority vectors (" << o.study_episodes
     << " test episodes each per run), each learner and reference on the same episodes. "
     << "Regret is against the better of the references (";
  for (std::size_t k = 0; k < r.references.size(); ++k) md << (k ? ", " : "") << r.references[k];
  md << ") at each point; the total is summed over the points, per run. Intervals are 95 %.\n\n"
     << "| learner | total regret | minus san-rl (paired) | EUM | final block | final block minus " << r.best_reference
     << " (paired) | episodes to 95 % of " << r.best_reference
     << " | wasted / episode | undecided / episode |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t l = 0; l < r.learners.size(); ++l) {
    const auto& s = r.learners[l];
    md << "| " << s.name << " | " << fmt_ci(s.total_regret, 4) << " | "
       << (l == 0 ? std::string("-") : fmt_ci(s.minus_san_rl_total_regret, 4)) << " | " << fmt(s.eum, 4) << " | "
       << fmt_ci(s.final_block) << " | " << fmt_ci(s.final_block_minus_best_reference, 4) << " | "
       << (s.episodes_to_95 ? std::to_string(*s.episodes_to_95) : "not in " + std::to_string(o.train_episodes)) << " ("
       << s.runs_reaching_95 << " of " << o.runs << " runs) | " << fmt(s.wasted.mean, 2) << " | "
       << fmt(s.undecided.mean, 2) << " |\n";
  }
  md << "| best reference | 0 | | " << fmt(r.eum_best, 4) << " | | | | | |\n\n"
     << "Regret by point (`" << r.prefix << "_sweep.csv`, `" << r.prefix << "_regret.svg`):\n\n| priorities | better reference |";
  for (const auto& l : r.learners) md << " " << l.name << " |";
  md << "\n|---|---|";
  for (std::size_t l = 0; l < r.learners.size(); ++l) md << "---|";
  md << "\n";
  for (const auto& p : r.points) {
    std::string text;
    for (std::size_t j = 0; j < r.goal_names.size(); ++j)
      text += (text.empty() ? "" : ", ") + r.goal_names[j] + " " + fmt(p.priorities[j], 2);
    md << "| " << text << " | " << r.references[p.best] << " |";
    for (const auto& regret : p.regret) md << " " << fmt(regret.mean, 4) << " |";
    md << "\n";
  }
  return md.str();
}

}  // namespace sanrl::experiments
