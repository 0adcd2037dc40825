#pragma once
// `sanrl reproduce`: per domain, its own experiments where it has them (the paper's §4 for
// navigation on the paper map, the office robot) and then every learner side by side (the
// study), each rendered as report.json, report.md, CSVs and SVG figures. Pure computation:
// the caller writes the files.
//
// A domain is a row of the table in reproduce.cpp: its experiment (optional) and its study,
// built from the domain's built-ins (sim/). Adding one adds a row, nothing else here. The one
// exception is navigation-continuous, a comparison of its own (continuous.hpp) across maps and
// networks, with neither experiments nor a study.
#include <string>
#include <vector>

#include "experiments/options.hpp"
#include "experiments/study.hpp"
#include "sim/map.hpp"

namespace sanrl::experiments {

struct ReproduceRequest {
  std::string domain = "navigation";  // navigation | navigation-continuous | office | jobs
  sim::Map map;                       // navigation: the map the study trains on
  bool experiments = true;            // the domain's own experiments (navigation: on the paper map only)
  bool study = true;                  // every learner side by side
  std::vector<sim::Map> maps;         // navigation-continuous: the maps compared (empty: the default three)
};

// std::invalid_argument for an unknown domain or one without experiments of its own when
// they are asked for.
ReproduceOutput reproduce(const ReproduceRequest& request, const ReproduceOptions& options);

// The continuous comparison (continuous.hpp) on these maps, or on paper, fig6 and
// lookout (the built-in map where the distance to the enemy matters) when there are none;
// rendered.
ReproduceOutput reproduce_continuous(std::vector<sim::Map> maps, const ReproduceOptions& options);
std::vector<std::string> continuous_map_names();

// The domains' experiments, rendered.
ReproduceOutput reproduce_navigation(const ReproduceOptions& options);
ReproduceOutput reproduce_office(const ReproduceOptions& options);
// A study, rendered: its report under "study", its Markdown as "<prefix>_study.md".
ReproduceOutput reproduce_study(const Study& study, const ReproduceOptions& options);

// The studies: the navigation network on a map (references always-go and hide-when-enemy,
// each goal's priority over 0.5 .. 2.0 in steps of 0.1); the office domain (its two errand
// orders, 0.5 .. 2.0 in steps of 0.25); and jobs (A first, B first; goal_b over 0.5 .. 12
// with goal_a at 1, goal_a over 1.5, 2, 4 with goal_b at 1).
Study navigation_study(const sim::Map& map);
Study office_study();
Study jobs_study();

}  // namespace sanrl::experiments
