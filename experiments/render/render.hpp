#pragma once
// The renderers: each draws an experiment's typed result in one format. JSON is report.json
// (the study's goes under "study"), Markdown sets each result beside the paper's claim, the
// CSVs hold the curves, the SVGs are the figures.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiments/continuous.hpp"
#include "experiments/navigation.hpp"
#include "experiments/office.hpp"
#include "experiments/options.hpp"
#include "experiments/study.hpp"

namespace sanrl::experiments {

nlohmann::ordered_json to_json(const NavigationResult& result);
nlohmann::ordered_json to_json(const OfficeResult& result);
nlohmann::ordered_json to_json(const StudyResult& result);

std::string markdown(const NavigationResult& result);
std::string markdown(const OfficeResult& result);
std::string markdown(const StudyResult& result);  // a section, "## Every learner on ..."

std::vector<File> csv_files(const NavigationResult& result);
std::vector<File> csv_files(const OfficeResult& result);
std::vector<File> csv_files(const StudyResult& result);

std::vector<File> svg_files(const NavigationResult& result);
std::vector<File> svg_files(const OfficeResult& result);
std::vector<File> svg_files(const StudyResult& result);

// The continuous comparison (render/continuous.cpp): report.json's "continuous", its
// section of report.md, continuous.csv (a row per map and entrant).
nlohmann::ordered_json to_json(const ContinuousResult& result);
std::string markdown(const ContinuousResult& result);
std::vector<File> csv_files(const ContinuousResult& result);

}  // namespace sanrl::experiments
