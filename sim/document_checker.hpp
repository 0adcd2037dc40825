#pragma once
// Validation shared by the sim's documents (maps, symbolic worlds): the agent's JSON checker
// plus ranged optional numbers, so every document says "must be > 0" the same way.
#include <string>
#include <string_view>

#include "agent/json_checker.hpp"

namespace sanrl::sim {

// What a number must satisfy, and how the message says it.
enum class Range { any, positive, non_negative, probability, slowdown, beta };

inline const char* requirement(Range r) {
  switch (r) {
    case Range::positive: return "must be > 0";
    case Range::non_negative: return "must be >= 0";
    case Range::probability: return "must be in [0, 1]";
    case Range::slowdown: return "must be in (0, 1]";
    case Range::beta: return "must be in [0, 90] (degrees)";
    case Range::any: break;
  }
  return "";
}

inline bool in_range(double v, Range r) {
  switch (r) {
    case Range::positive: return v > 0;
    case Range::non_negative: return v >= 0;
    case Range::probability: return v >= 0 && v <= 1;
    case Range::slowdown: return v > 0 && v <= 1;
    case Range::beta: return v >= 0 && v <= 90;
    case Range::any: break;
  }
  return true;
}

class DocumentChecker : public agent::JsonChecker {
 public:
  using JsonChecker::number;

  // An optional number field of object j: left as it is when absent.
  bool number(const json& j, const std::string& path, std::string_view key, double& out, Range range) {
    const std::string k(key);
    if (!j.contains(k)) return true;
    const auto field = child(path, key);
    double x = 0;
    if (!number(j[k], field, x)) return false;
    if (!in_range(x, range)) return fail(field, requirement(range));
    out = x;
    return true;
  }
};

}  // namespace sanrl::sim
