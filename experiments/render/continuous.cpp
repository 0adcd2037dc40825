// The continuous comparison, rendered (experiments/continuous.hpp).
#include <sstream>

#include "experiments/render/format.hpp"
#include "experiments/render/render.hpp"

namespace sanrl::experiments {

using nlohmann::ordered_json;

ordered_json to_json(const ContinuousResult& r) {
  const auto& o = r.options;
  ordered_json report;
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.continuous_train_episodes},
                        {"test_episodes", o.study_episodes},
                        {"omega", r.omega},
                        {"gamma", r.learner.gamma},
                        {"alpha", r.learner.alpha},
                        {"alpha_min", r.learner.alpha_min},
                        {"epsilon", r.learner.epsilon}};
  ordered_json maps = ordered_json::array();
  for (const auto& m : r.maps) {
    ordered_json fixed = ordered_json::object();
    for (std::size_t k = 0; k < m.fixed.size(); ++k) fixed[m.fixed_names[k]] = to_json(m.fixed[k]);
    ordered_json scripted = ordered_json::object();
    for (const auto& p : m.scripted)
      scripted[p.name] = {{"reward", to_json(p.reward)}, {"minus_best_fixed", to_json(p.minus_best_fixed)}};
    ordered_json learners = ordered_json::object();
    for (const auto& l : m.learners)
      learners[l.name] = {{"network", l.network},
                          {"reward", to_json(l.reward)},
                          {"minus_best_fixed", to_json(l.minus_best_fixed)},
                          {"beats_best_fixed", l.beats},
                          {"decisions_per_episode", to_json(l.decisions)}};
    maps.push_back({{"map", m.map},
                    {"fixed", fixed},
                    {"best_fixed", m.fixed_names[m.best_fixed]},
                    {"scripted", scripted},
                    {"learners", learners}});
  }
  report["maps"] = maps;
  report["beaten_on"] = r.beaten_on;
  return report;
}

std::string markdown(const ContinuousResult& r) {
  const auto& o = r.options;
  std::ostringstream md;
  md << "## Continuous conditions against the paper's network\n\n"
     << "Each learner trains " << o.continuous_train_episodes << " episodes at the network's priorities in each of "
     << o.runs << " runs, then " << o.study_episodes
     << " greedy test episodes per run, the same episodes for every entrant of the run. Rewards are the mean over "
        "runs of each run's mean, with their 95 % interval; the difference to the best fixed policy is paired by "
        "run. A learner *beats* the best fixed policy when its interval lies wholly above the fixed policy's (with "
        "two runs or more: one run has no interval). Decisions are per training episode. "
        "hide-when-near and hide-when-hurt (Hide when Enemy and EnemyNear, or HealthLow, hold) are scripted: what "
        "knowing distance or health buys on the map.\n\n";
  for (const auto& m : r.maps) {
    md << "### " << m.map << "\n\n| entrant | network | reward | − best fixed (paired) | decisions / episode | beats |\n"
       << "|---|---|---|---|---|---|\n";
    for (std::size_t k = 0; k < m.fixed.size(); ++k)
      md << "| " << m.fixed_names[k] << (k == m.best_fixed ? " (best fixed)" : "") << " | navigation | "
         << fmt_ci(m.fixed[k]) << " | | | |\n";
    for (const auto& p : m.scripted)
      md << "| " << p.name << " (scripted) | navigation-continuous | " << fmt_ci(p.reward) << " | "
         << fmt_ci(p.minus_best_fixed) << " | | |\n";
    for (const auto& l : m.learners)
      md << "| " << l.name << " | " << l.network << " | " << fmt_ci(l.reward) << " | " << fmt_ci(l.minus_best_fixed)
         << " | " << fmt(l.decisions.mean, 1) << " | " << (l.beats ? "yes" : "no") << " |\n";
    md << "\n";
  }
  if (r.beaten_on.empty()) {
    md << "**No learner beats the best fixed policy** on these maps by a margin outside both intervals.\n";
  } else {
    md << "**Beats the best fixed policy:**";
    for (std::size_t i = 0; i < r.beaten_on.size(); ++i) md << (i ? "; " : " ") << r.beaten_on[i];
    md << ".\n";
  }
  return md.str();
}

std::vector<File> csv_files(const ContinuousResult& r) {
  std::ostringstream csv;
  csv << "map,entrant,network,mean,ci_low,ci_high,minus_best_fixed,minus_low,minus_high,decisions_per_episode\n";
  auto row = [&](const std::string& map, const std::string& name, const std::string& net, const Estimate& e,
                 const Estimate* minus, const Estimate* decisions) {
    csv << csv_field(map) << ',' << csv_field(name) << ',' << net << ',' << fmt(e.mean, 6) << ',' << fmt(e.low, 6)
        << ',' << fmt(e.high, 6) << ',';
    if (minus) csv << fmt(minus->mean, 6) << ',' << fmt(minus->low, 6) << ',' << fmt(minus->high, 6);
    else csv << ",,";
    csv << ',' << (decisions ? fmt(decisions->mean, 3) : std::string()) << '\n';
  };
  for (const auto& m : r.maps) {
    for (std::size_t k = 0; k < m.fixed.size(); ++k) row(m.map, m.fixed_names[k], "navigation", m.fixed[k], nullptr, nullptr);
    for (const auto& p : m.scripted) row(m.map, p.name, "navigation-continuous", p.reward, &p.minus_best_fixed, nullptr);
    for (const auto& l : m.learners) row(m.map, l.name, l.network, l.reward, &l.minus_best_fixed, &l.decisions);
  }
  return {{"continuous.csv", csv.str()}};
}

}  // namespace sanrl::experiments
