#pragma once
// How the renderers write numbers: estimates as JSON, fixed digits in text, CSV fields.
#include <cstdio>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "experiments/estimate.hpp"

namespace sanrl::experiments {

inline nlohmann::ordered_json to_json(const Estimate& e) {
  return {{"mean", e.mean}, {"ci95", {e.low, e.high}}, {"n", e.n}};
}

// A value or null, for what an experiment may not have found (a flip, a threshold reached).
template <class T>
nlohmann::ordered_json or_null(const std::optional<T>& v) {
  return v ? nlohmann::ordered_json(*v) : nlohmann::ordered_json(nullptr);
}

inline std::string fmt(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

inline std::string fmt_ci(const Estimate& e, int digits = 3) {
  return fmt(e.mean, digits) + " [" + fmt(e.low, digits) + ", " + fmt(e.high, digits) + "]";
}

// A learner's name may hold a comma ("san-rl (sound)" does not, but a label could).
inline std::string csv_field(const std::string& s) { return s.find(',') == std::string::npos ? s : "\"" + s + "\""; }

}  // namespace sanrl::experiments
