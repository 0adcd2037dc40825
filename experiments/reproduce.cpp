#include "experiments/reproduce.hpp"

#include <algorithm>
#include <functional>
#include <stdexcept>

#include "experiments/navigation.hpp"
#include "experiments/office.hpp"
#include "experiments/render/render.hpp"
#include "sim/navigation_world.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::experiments {
namespace {

std::vector<double> steps(double from, double to, double step) {
  std::vector<double> v;
  for (int i = 0; from + step * i <= to + 1e-9; ++i) v.push_back(from + step * i);
  return v;
}

template <class Result>
ReproduceOutput render(const Result& result, std::string markdown_name) {
  ReproduceOutput out;
  out.report = to_json(result);
  for (auto& f : csv_files(result)) out.files.push_back(std::move(f));
  for (auto& f : svg_files(result)) out.files.push_back(std::move(f));
  out.files.emplace_back(std::move(markdown_name), markdown(result));
  return out;
}

struct Domain {
  std::string name;
  std::function<ReproduceOutput(const ReproduceOptions&)> experiments;  // empty: the study only
  std::function<Study(const sim::Map&)> study;
  // The report's "domain" when only the study runs.
  std::function<std::string(const sim::Map&)> title;
};

const std::vector<Domain>& domains() {
  static const std::vector<Domain> table{
      {"navigation", reproduce_navigation, navigation_study,
       [](const sim::Map& map) { return "navigation (" + map.name + ")"; }},
      {"office", reproduce_office, [](const sim::Map&) { return office_study(); },
       [](const sim::Map&) { return std::string("office"); }},
      {"jobs", nullptr, [](const sim::Map&) { return jobs_study(); }, [](const sim::Map&) { return std::string("jobs"); }},
  };
  return table;
}

}  // namespace

ReproduceOutput reproduce_navigation(const ReproduceOptions& options) {
  return render(run_navigation(options), "report.md");
}

ReproduceOutput reproduce_office(const ReproduceOptions& options) { return render(run_office(options), "report.md"); }

ReproduceOutput reproduce_study(const Study& study, const ReproduceOptions& options) {
  const auto result = run_study(study, options);
  auto out = render(result, result.prefix + "_study.md");
  out.report = {{"study", std::move(out.report)}};
  return out;
}

std::vector<std::string> continuous_map_names() { return {"paper", "fig6", "lookout"}; }

ReproduceOutput reproduce_continuous(std::vector<sim::Map> maps, const ReproduceOptions& options) {
  if (maps.empty())
    for (const auto& name : continuous_map_names()) maps.push_back(*sim::builtin_map(name));
  const auto result = run_continuous(maps, options);
  ReproduceOutput out;
  out.report["domain"] = "navigation-continuous";
  out.report["continuous"] = to_json(result);
  out.files = csv_files(result);
  out.files.emplace_back("report.md", "# SAN-RL: continuous conditions (issue 18)\n\n" + markdown(result));
  return out;
}

ReproduceOutput reproduce(const ReproduceRequest& request, const ReproduceOptions& options) {
  // The continuous comparison is a domain of its own: its networks and maps, no study.
  if (request.domain == "navigation-continuous") return reproduce_continuous(request.maps, options);
  const auto& table = domains();
  const auto domain = std::find_if(table.begin(), table.end(), [&](const Domain& d) { return d.name == request.domain; });
  if (domain == table.end()) throw std::invalid_argument("unknown domain " + request.domain);
  ReproduceOutput result;
  if (request.experiments) {
    if (!domain->experiments) throw std::invalid_argument("the domain " + request.domain + " has no experiments of its own");
    result = domain->experiments(options);
  }
  if (!request.study) return result;
  auto study = reproduce_study(domain->study(request.map), options);
  if (result.report.empty()) result.report["domain"] = domain->title(request.map);
  result.report["study"] = std::move(study.report["study"]);
  // The study's Markdown is a section of report.md (or all of it, after a title).
  std::string md;
  for (auto& [name, contents] : study.files) {
    if (name.ends_with("_study.md")) md = std::move(contents);
    else result.files.emplace_back(std::move(name), std::move(contents));
  }
  auto report_md =
      std::find_if(result.files.begin(), result.files.end(), [](const auto& f) { return f.first == "report.md"; });
  if (report_md == result.files.end())
    result.files.emplace_back("report.md", "# SAN-RL: every learner on " + result.report["domain"].get<std::string>() +
                                               "\n\n" + md);
  else
    report_md->second += "\n" + md;
  return result;
}

Study navigation_study(const sim::Map& map) {
  auto network = agent::parse_network(sim::builtin_network_json("navigation"));
  if (!network) throw std::logic_error(network.error().what());
  Study study{"the " + map.name + " map", "navigation", network.value(),
              [map]() -> std::unique_ptr<agent::World> { return std::make_unique<sim::NavigationWorld>(map); },
              {{"always-go", {"GoToTarget"}, {}}, {"hide-when-enemy", {"Hide", "GoToTarget"}, {}}},
              {}};
  study.points = one_at_a_time(study.network, {"reach_target", "stay_safe"}, steps(0.5, 2.0, 0.1));
  return study;
}

Study office_study() {
  auto domain = sim::builtin_symbolic_domain("office").value();
  Study study{"the office domain", "office_study", domain.network,
              [domain]() -> std::unique_ptr<agent::World> { return std::make_unique<sim::SymbolicWorld>(domain); },
              {{"trash-on-the-way", {}, [](auto net) { return office_errand_order(std::move(net), false); }},
               {"mail-first", {}, [](auto net) { return office_errand_order(std::move(net), true); }}},
              {}};
  study.points = one_at_a_time(study.network, {"deliver_mail", "collect_trash"}, steps(0.5, 2.0, 0.25));
  return study;
}

Study jobs_study() {
  auto domain = sim::builtin_symbolic_domain("jobs").value();
  Study study{"the jobs domain", "jobs", domain.network,
              [domain]() -> std::unique_ptr<agent::World> { return std::make_unique<sim::SymbolicWorld>(domain); },
              {{"A first", {"DoA", "DoB"}, {}}, {"B first", {"DoB", "DoA"}, {}}},
              {}};
  study.points = one_at_a_time(study.network, {"goal_b"}, {0.5, 1, 1.1, 1.5, 2, 3, 5, 8, 10, 12});
  const auto more = one_at_a_time(study.network, {"goal_a"}, {1.5, 2, 4});
  study.points.insert(study.points.end(), more.begin(), more.end());
  return study;
}

}  // namespace sanrl::experiments
