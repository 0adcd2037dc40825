// The figures of the experiments as SVG, drawn from their typed results.
#include <optional>

#include "experiments/render/format.hpp"
#include "experiments/render/render.hpp"
#include "experiments/render/svg.hpp"

namespace sanrl::experiments {
namespace {

void add_point(svg::Series& s, double x, const Estimate& e) {
  s.x.push_back(x);
  s.y.push_back(e.mean);
  s.low.push_back(e.low);
  s.high.push_back(e.high);
}

svg::Series curve_series(std::string label, const std::vector<Estimate>& curve, std::size_t block, std::string color,
                         bool dashed, bool markers) {
  svg::Series s{std::move(label), {}, {}, {}, {}, std::move(color), dashed, markers};
  for (std::size_t b = 0; b < curve.size(); ++b) add_point(s, static_cast<double>((b + 1) * block), curve[b]);
  return s;
}

}  // namespace

std::vector<File> svg_files(const NavigationResult& r) {
  const auto& o = r.options;
  const auto& levels = r.levels;
  std::vector<File> files;

  svg::Chart fig4{"Figure 4: test reward while learning (mean of " + std::to_string(o.runs) + " runs, 95 % band)",
                  "training episode", "mean test reward", {}, {}, std::nullopt, ""};
  const char* colors[] = {"#1f77b4", "#ff7f0e", "#17becf"};
  for (std::size_t l = 0; l < k_nav_learners; ++l) {
    const auto& c = r.learning[l];
    fig4.series.push_back(curve_series(l == 2 ? "san-rl-vector (at 1:1 it learns what san-rl learns)" : c.name, c.curve,
                                       o.block, colors[l], false, true));
  }
  fig4.levels.push_back({"always-go", levels[0].reward(1, 1).mean, "#2ca02c"});
  fig4.levels.push_back({"hide-when-enemy", levels[1].reward(1, 1).mean, "#9467bd"});
  files.emplace_back("fig4_learning.svg", svg::line_chart(fig4));

  {
    const char* path_colors[] = {"#d62728", "#1f77b4"};
    const char* path_names[] = {"(a) always GoToTarget", "(b) GoToTarget, Hide when an enemy is in range"};
    std::vector<svg::Trajectory> paths;
    for (std::size_t p = 0; p < 2; ++p) {
      const auto& path = r.figure5[p];
      paths.push_back({std::string(path_names[p]) + ": " + path.outcome + " in " + fmt(path.time, 1) + " s", path.points,
                       path.hits, path_colors[p]});
    }
    files.emplace_back("fig5_policies.svg",
                       svg::map_figure("Figure 5: the two policies on the map paper", r.paper_map, paths));
  }

  {
    const auto& t = r.transfer;
    const std::string san_label = "SAN-RL trained on paper (run 0): " + t.san.outcome + " (episode " +
                                  std::to_string(t.san_tried) + " tried; it reaches in " +
                                  fmt(100 * wilson(t.reached, t.episodes).mean, 0) + " % of episodes)";
    const std::string go_label = "always GoToTarget: " + t.go.outcome;
    files.emplace_back("fig6_transfer.svg",
                       svg::map_figure("Figure 6: the learned policy on a new map (fig6)", r.fig6_map,
                                       {{san_label, t.san.points, t.san.hits, "#1f77b4"},
                                        {go_label, t.go.points, t.go.hits, "#d62728"}}));
  }

  const auto& learners = sweep_learners();
  svg::Chart regret_chart{"Regret against the better fixed policy over the sweep (mean of " + std::to_string(o.runs) +
                              " runs, 95 % band)",
                          "swept priority (the other goal at 1.0)", "regret", {}, {}, std::nullopt, ""};
  const char* sweep_files[] = {"sweep.svg", "sweep_stay_safe.svg"};
  for (std::size_t g = 0; g < 2; ++g) {
    svg::Chart chart{std::string("Reconfiguration: ") + k_swept_goals[g] + " priority swept (" + k_swept_goals[1 - g] +
                         " 1.0)",
                     std::string(k_swept_goals[g]) + " priority", "mean reward under those priorities", {}, {},
                     std::nullopt, ""};
    std::vector<svg::Series> reward_curves, regret_curves;
    for (const auto& l : learners) {
      reward_curves.push_back({l.label, {}, {}, {}, {}, l.color, false, true});
      regret_curves.push_back({std::string(l.label) + ", " + k_swept_goals[g], {}, {}, {}, {}, l.color, g == 1, true});
    }
    svg::Series go_curve{"always-go", {}, {}, {}, {}, "#2ca02c", true, false};
    svg::Series hide_curve{"hide-when-enemy", {}, {}, {}, {}, "#9467bd", true, false};
    for (const auto& p : r.sweep) {
      if (p.goal != g) continue;
      add_point(reward_curves[p.learner], p.priority, p.at.reward);
      add_point(regret_curves[p.learner], p.priority, p.at.regret);
      if (p.learner == 0) {  // the fixed policies once per point
        go_curve.x.push_back(p.priority);
        go_curve.y.push_back(p.always_go_reward);
        hide_curve.x.push_back(p.priority);
        hide_curve.y.push_back(p.hide_when_enemy_reward);
      }
    }
    chart.series = reward_curves;
    chart.series.push_back(go_curve);
    chart.series.push_back(hide_curve);
    chart.marker_x = r.flips[0][g];
    chart.marker_label = r.flips[0][g] ? "san-rl's behaviour flips" : "";
    files.emplace_back(sweep_files[g], svg::line_chart(chart));
    for (auto& c : regret_curves) regret_chart.series.push_back(std::move(c));
  }
  files.emplace_back("sweep_regret.svg", svg::line_chart(regret_chart));
  return files;
}

std::vector<File> svg_files(const OfficeResult& r) {
  const auto& o = r.options;
  svg::Chart chart{"Office: test reward while learning (mean of " + std::to_string(o.runs) + " runs, 95 % band)",
                   "training episode", "mean test reward", {}, {{"95 % of the best observed", r.threshold, "#555555"}},
                   std::nullopt, ""};
  for (std::size_t l = 0; l < k_office_learners; ++l) {
    const auto& learner = r.learners[l];
    chart.series.push_back(curve_series(learner.name, learner.curve, o.block, learner.color, l == 2, true));
  }
  svg::Chart regret_chart{"Office: regret against the better scripted order, trained at 1:1", "deliver_mail priority",
                          "mean regret", {}, {}, std::nullopt, ""};
  for (std::size_t s = 0; s < 2; ++s) {
    const auto& learner = r.learners[k_office_sweepers[s]];
    svg::Series series{learner.name, {}, {}, {}, {}, learner.color, s == 1, true};
    for (const auto& p : r.sweep)
      if (p.sweeper == s && p.goal == "deliver_mail") add_point(series, p.p_mail, p.regret);
    regret_chart.series.push_back(std::move(series));
  }
  return {{"office_learning.svg", svg::line_chart(chart)}, {"office_sweep_regret.svg", svg::line_chart(regret_chart)}};
}

std::vector<File> svg_files(const StudyResult& r) {
  const auto& o = r.options;
  svg::Chart learning{r.name + ": greedy test reward while learning (mean of " + std::to_string(o.runs) +
                          " runs, 95 % band)",
                      "training episode", "mean test reward",
                      {}, {{"95 % of " + r.best_reference, r.threshold, "#555555"}}, std::nullopt, ""};
  for (const auto& l : r.learners) learning.series.push_back(curve_series(l.name, l.curve, o.block, l.color, false, false));
  svg::Chart regret{r.name + ": regret against the better reference, trained at the network's priorities (mean of " +
                        std::to_string(o.runs) + " runs, 95 % band)",
                    "swept priority (the others at their default)", "regret", {}, {}, std::nullopt, ""};
  for (std::size_t g = 0; g < r.swept_goals.size(); ++g)
    for (std::size_t l = 0; l < r.learners.size(); ++l) {
      const auto& learner = r.learners[l];
      svg::Series s{learner.name + ", " + r.swept_goals[g], {}, {}, {}, {}, learner.color, g % 2 == 1, true};
      for (const auto& p : r.points)
        if (p.goal == r.swept_goals[g]) add_point(s, p.swept, p.regret[l]);
      regret.series.push_back(std::move(s));
    }
  return {{r.prefix + "_learning.svg", svg::line_chart(learning)}, {r.prefix + "_regret.svg", svg::line_chart(regret)}};
}

}  // namespace sanrl::experiments
