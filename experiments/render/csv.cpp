// The curves and sweeps as CSV, one row per point, for a spreadsheet or a plotting script.
#include "experiments/render/format.hpp"
#include "experiments/render/render.hpp"

namespace sanrl::experiments {

std::vector<File> csv_files(const NavigationResult& r) {
  std::vector<File> files;
  const auto block = r.options.block;
  for (const auto& l : r.learning) {
    std::string csv = "block,last_episode,mean_test_reward,ci95_low,ci95_high,hide_fraction\n";
    for (std::size_t b = 0; b < l.curve.size(); ++b) {
      const auto& e = l.curve[b];
      csv += std::to_string(b) + "," + std::to_string((b + 1) * block) + "," + fmt(e.mean, 6) + "," + fmt(e.low, 6) +
             "," + fmt(e.high, 6) + "," + fmt(l.hide_fraction[b], 4) + "\n";
    }
    files.emplace_back("learning_" + l.key + ".csv", csv);
  }
  for (std::size_t p = 0; p < 2; ++p) {
    std::string csv = "x,y\n";
    for (const auto& pt : r.figure5[p].points) csv += fmt(pt.x, 4) + "," + fmt(pt.y, 4) + "\n";
    files.emplace_back(std::string("fig5_") + k_policy_names[p] + ".csv", csv);
  }
  std::string sweep = "learner,goal,priority,enemy_action,go_fraction,mean_reward,always_go,hide_when_enemy,best_fixed,regret\n";
  for (const auto& p : r.sweep)
    sweep += std::string(sweep_learners()[p.learner].name) + "," + k_swept_goals[p.goal] + "," + fmt(p.priority, 2) + "," +
             (p.at.go_rate.mean > 0.5 ? "GoToTarget" : "Hide") + "," + fmt(p.at.go_rate.mean, 4) + "," +
             fmt(p.at.reward.mean, 6) + "," + fmt(p.always_go_reward, 6) + "," + fmt(p.hide_when_enemy_reward, 6) + "," +
             k_policy_names[p.at.best] + "," + fmt(p.at.regret.mean, 6) + "\n";
  files.emplace_back("sweep.csv", sweep);
  return files;
}

std::vector<File> csv_files(const OfficeResult& r) {
  std::string csv = "learner,block,last_episode,mean_test_reward,ci95_low,ci95_high\n";
  for (const auto& l : r.learners)
    for (std::size_t b = 0; b < l.curve.size(); ++b) {
      const auto& e = l.curve[b];
      csv += l.name + "," + std::to_string(b) + "," + std::to_string((b + 1) * r.options.block) + "," + fmt(e.mean, 6) +
             "," + fmt(e.low, 6) + "," + fmt(e.high, 6) + "\n";
    }
  std::string sweep = "learner,goal,priority,mean_reward,best_order,best_order_reward,regret,mail_first_fraction\n";
  for (const auto& p : r.sweep)
    sweep += r.learners[k_office_sweepers[p.sweeper]].name + "," + p.goal + "," + fmt(p.priority, 2) + "," +
             fmt(p.mean_reward, 6) + "," + k_order_names[p.best_order] + "," + fmt(p.order_reward[p.best_order], 6) +
             "," + fmt(p.regret.mean, 6) + "," + fmt(p.mail_first_fraction(), 4) + "\n";
  return {{"office_learning.csv", csv}, {"office_sweep.csv", sweep}};
}

std::vector<File> csv_files(const StudyResult& r) {
  std::string learning = "learner,block,last_episode,mean_test_reward,ci95_low,ci95_high\n";
  for (const auto& l : r.learners)
    for (std::size_t b = 0; b < l.curve.size(); ++b) {
      const auto& e = l.curve[b];
      learning += csv_field(l.name) + "," + std::to_string(b) + "," + std::to_string((b + 1) * r.options.block) + "," +
                  fmt(e.mean, 6) + "," + fmt(e.low, 6) + "," + fmt(e.high, 6) + "\n";
    }
  std::string sweep = "learner,goal,priorities,mean_reward,best_reference,best_reference_reward,regret,ci95_low,ci95_high\n";
  for (const auto& p : r.points) {
    std::string priorities;
    for (std::size_t j = 0; j < r.goal_names.size(); ++j)
      priorities += (j ? ";" : "") + r.goal_names[j] + "=" + fmt(p.priorities[j], 2);
    for (std::size_t l = 0; l < r.learners.size(); ++l)
      sweep += csv_field(r.learners[l].name) + "," + p.goal + "," + priorities + "," + fmt(p.reward[l].mean, 6) + "," +
               r.references[p.best] + "," + fmt(p.best_reward, 6) + "," + fmt(p.regret[l].mean, 6) + "," +
               fmt(p.regret[l].low, 6) + "," + fmt(p.regret[l].high, 6) + "\n";
  }
  return {{r.prefix + "_learning.csv", learning}, {r.prefix + "_sweep.csv", sweep}};
}

}  // namespace sanrl::experiments
