#pragma once
// Validation of JSON documents (networks, maps): walks a document keeping the path of the
// value being checked; the first problem wins and names where it is.
#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "agent/result.hpp"

namespace sanrl::agent {

class JsonChecker {
 public:
  using json = nlohmann::json;

  std::optional<Error> error;

  bool fail(std::string path, std::string message) {
    if (!error) error = Error{std::move(path), std::move(message)};
    return false;
  }

  // An object with only the allowed keys and all the required ones.
  bool object(const json& j, const std::string& path, std::initializer_list<std::string_view> allowed,
              std::initializer_list<std::string_view> required) {
    if (!j.is_object()) return fail(path.empty() ? "(document)" : path, "expected an object, got " + describe(j));
    for (const auto& [key, value] : j.items()) {
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string keys;
        for (auto k : allowed) {
          if (!keys.empty()) keys += ", ";
          keys += k;
        }
        return fail(child(path, key), "unknown key (expected one of " + keys + ")");
      }
    }
    for (auto key : required)
      if (!j.contains(key)) return fail(child(path, key), "missing required key");
    return true;
  }

  bool string(const json& j, const std::string& path) {
    return j.is_string() || fail(path, "expected a string, got " + describe(j));
  }

  bool array(const json& j, const std::string& path) {
    return j.is_array() || fail(path, "expected an array, got " + describe(j));
  }

  bool boolean(const json& j, const std::string& path, bool& out) {
    if (!j.is_boolean()) return fail(path, "expected true or false, got " + describe(j));
    out = j.get<bool>();
    return true;
  }

  // A finite number.
  bool number(const json& j, const std::string& path, double& out) {
    if (!j.is_number()) return fail(path, "expected a number, got " + describe(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) return fail(path, "must be a finite number");
    out = v + 0.0;  // -0 is 0: stored and shown as 0, not "-0.0"
    return true;
  }

  static std::string child(const std::string& path, std::string_view key) {
    return path.empty() ? std::string(key) : path + "." + std::string(key);
  }
  static std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

  static std::string describe(const json& j) {
    switch (j.type()) {
      case json::value_t::null: return "null";
      case json::value_t::boolean: return "a boolean";
      case json::value_t::string: return "a string";
      case json::value_t::array: return "an array";
      case json::value_t::object: return "an object";
      case json::value_t::discarded: return "nothing";
      default: return "a number";
    }
  }
};

}  // namespace sanrl::agent
