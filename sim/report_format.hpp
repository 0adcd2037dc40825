#pragma once
// How the experiments write numbers: estimates as JSON, fixed digits in text.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/statistics.hpp"

namespace sanrl::sim {

inline nlohmann::ordered_json to_json(const Estimate& e) {
  return {{"mean", e.mean}, {"ci95", {e.low, e.high}}, {"n", e.n}};
}

inline std::string fmt(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

inline std::string fmt_ci(const Estimate& e, int digits = 3) {
  return fmt(e.mean, digits) + " [" + fmt(e.low, digits) + ", " + fmt(e.high, digits) + "]";
}

}  // namespace sanrl::sim
