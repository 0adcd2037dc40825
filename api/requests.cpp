#include "api/requests.hpp"

#include <algorithm>
#include <iterator>
#include <string_view>

#include "agent/json_checker.hpp"

namespace sanrl::api {
namespace {

using nlohmann::json;
using agent::JsonChecker;

bool is_spreading_param(std::string_view key) {
  return std::find(std::begin(k_spreading_params), std::end(k_spreading_params), key) != std::end(k_spreading_params);
}

// An agent's params: each a known name of this learner or of the spreading, of its type. The
// ranges are the learner's and the network's own validation (agent::validate, the network
// loader), which the host runs on the merged parameters.
bool check_params(JsonChecker& check, const json& p, agent::LearnerKind kind, json& out) {
  if (!p.is_object()) return check.fail("params", "expected an object, got " + JsonChecker::describe(p));
  out = json::object();
  for (const auto& [key, value] : p.items()) {
    const auto path = JsonChecker::child("params", key);
    const auto* field = learner_param_field(key);
    if (!field && !is_spreading_param(key)) {
      std::string known;
      for (const auto& f : agent::learner_param_fields())
        if (f.applies_to(kind)) known += std::string(known.empty() ? "" : ", ") + f.name;
      for (const char* k : k_spreading_params) known += std::string(", ") + k;
      return check.fail(path, "unknown key (expected one of " + known + ")");
    }
    if (field && !field->applies_to(kind))
      return check.fail(path, "not a parameter of " + std::string(agent::to_string(kind)));
    if (field && field->flag) {
      bool flag = false;
      if (!check.boolean(value, path, flag)) return false;
      out[key] = flag;
    } else if (field && field->set_choice) {
      agent::LearnerParams probe;
      if (!value.is_string() || !field->set_choice(probe, value.get<std::string>()))
        return check.fail(path, std::string("expected ") + field->choices + ", got " + JsonChecker::describe(value));
      out[key] = value;
    } else {
      double number = 0;
      if (!check.number(value, path, number)) return false;
      out[key] = number;
    }
  }
  return true;
}

}  // namespace

const agent::LearnerParamField* learner_param_field(std::string_view name) {
  for (const auto& f : agent::learner_param_fields())
    if (name == f.name) return &f;
  return nullptr;
}

Expected<CreateAgentRequest> parse_create_agent(const json& body) {
  JsonChecker check;
  CreateAgentRequest r;
  if (!check.object(body, "", {"name", "network", "learner", "world", "params", "seed", "priorities"}, {}))
    return bad_request(*check.error);
  if (!body.contains("network") || !body["network"].is_string()) return bad_request("network", "expected a network name");
  r.network = body["network"].get<std::string>();
  const auto kind = body.contains("learner") && body["learner"].is_string()
                        ? agent::learner_kind_from_string(body["learner"].get<std::string>())
                        : std::nullopt;
  if (!kind)
    return bad_request("learner", "expected \"san-rl-consistent\", \"san-rl\", \"san-rl-vector\" or \"q-learning\"");
  r.learner = *kind;
  if (body.contains("name")) {
    const auto& name = body["name"];
    // Characters, not bytes: the parser has checked the UTF-8, so a character is a byte that
    // does not continue one.
    const auto characters = [](const std::string& s) {
      return std::count_if(s.begin(), s.end(), [](char c) { return (static_cast<unsigned char>(c) & 0xC0) != 0x80; });
    };
    if (!name.is_string() || name.get<std::string>().empty() || characters(name.get<std::string>()) > 128)
      return bad_request("name", "expected a string of 1 to 128 characters");
    // PostgreSQL's text holds no U+0000, and a name is shown in logs and terminals.
    if (name.get<std::string>().find('\0') != std::string::npos) return bad_request("name", "must not contain U+0000");
    r.name = name.get<std::string>();
  }
  if (!body.contains("world")) return bad_request("world", "missing required key");
  r.world = body["world"];
  if (body.contains("params") && !check_params(check, body["params"], r.learner, r.params))
    return bad_request(*check.error);
  if (!body.contains("params")) r.params = json::object();
  if (body.contains("seed")) {
    const auto& s = body["seed"];
    // Stores keep signed 64-bit integers: seeds go up to 2^63 - 1.
    if (!s.is_number_integer() || (!s.is_number_unsigned() && s.get<std::int64_t>() < 0) ||
        (s.is_number_unsigned() && s.get<std::uint64_t>() > 0x7FFFFFFFFFFFFFFFULL))
      return bad_request("seed", "expected an integer from 0 to 9223372036854775807");
    r.seed = s.get<std::uint64_t>();
  }
  r.priorities = json::object();
  if (body.contains("priorities")) {
    const auto& p = body["priorities"];
    if (!p.is_object()) return bad_request("priorities", "expected an object, got " + JsonChecker::describe(p));
    r.priorities = p;
  }
  return r;
}

Expected<StartRunRequest> parse_start_run(const json& body) {
  JsonChecker check;
  if (!check.object(body, "", {"mode", "episodes", "pace"}, {})) return bad_request(*check.error);
  StartRunRequest r;
  const auto mode = body.contains("mode") && body["mode"].is_string()
                        ? storage::run_mode_from_string(body["mode"].get<std::string>())
                        : std::nullopt;
  if (!mode) return bad_request("mode", "expected \"train\" or \"test\"");
  r.mode = *mode;
  const auto& episodes = body.contains("episodes") ? body["episodes"] : json();
  if (!episodes.is_number_integer() || episodes.get<std::int64_t>() < 1 ||
      episodes.get<std::int64_t>() > k_max_run_episodes)
    return bad_request("episodes", "expected an integer from 1 to " + std::to_string(k_max_run_episodes));
  r.episodes = episodes.get<std::int64_t>();
  if (body.contains("pace")) {
    const auto pace = body["pace"].is_string() ? storage::pace_from_string(body["pace"].get<std::string>()) : std::nullopt;
    if (!pace) return bad_request("pace", "expected \"max\" or \"realtime\"");
    r.pace = *pace;
  }
  return r;
}

namespace {
Expected<SpreadRequest> parse_situation(const json& body, bool with_state) {
  JsonChecker check;
  const bool shaped = with_state ? check.object(body, "", {"network", "state", "priorities", "cycles", "seed"}, {})
                                 : check.object(body, "", {"network", "priorities", "seed"}, {});
  if (!shaped) return bad_request(*check.error);
  SpreadRequest r;
  if (!body.contains("network")) return bad_request("network", "missing required key");
  r.network = body["network"];
  if (!r.network.is_string() && !r.network.is_object())
    return bad_request("network", "expected a network's name or a network document, got " + JsonChecker::describe(r.network));
  if (body.contains("state")) {
    const auto& state = body["state"];
    if (!state.is_array()) return bad_request("state", "expected an array of literals, got " + JsonChecker::describe(state));
    for (std::size_t i = 0; i < state.size(); ++i) {
      const auto path = "state[" + std::to_string(i) + "]";
      if (!state[i].is_string()) return bad_request(path, "expected a literal (\"C\", \"!C\" or \"C=0.7\"), got " + JsonChecker::describe(state[i]));
      const auto& literal = state[i].get_ref<const std::string&>();
      if (literal.find_first_not_of(" \t") == std::string::npos || literal.find(',') != std::string::npos)
        return bad_request(path, "expected one literal (\"C\", \"!C\" or \"C=0.7\")");
      r.state.push_back(literal);
    }
  }
  r.priorities = json::object();
  if (body.contains("priorities")) {
    r.priorities = body["priorities"];
    if (!r.priorities.is_object())
      return bad_request("priorities", "expected an object, got " + JsonChecker::describe(r.priorities));
  }
  if (body.contains("cycles")) {
    const auto& c = body["cycles"];
    if (!c.is_number_integer() || c.get<std::int64_t>() < 1 || c.get<std::int64_t>() > k_max_api_spread_cycles)
      return bad_request("cycles", "expected an integer from 1 to " + std::to_string(k_max_api_spread_cycles));
    r.cycles = c.get<std::int64_t>();
  }
  if (body.contains("seed")) {
    const auto& s = body["seed"];
    if (!s.is_number_integer() || (!s.is_number_unsigned() && s.get<std::int64_t>() < 0))
      return bad_request("seed", "expected an integer from 0 to 18446744073709551615");
    r.seed = s.get<std::uint64_t>();
  }
  return r;
}
}  // namespace

Expected<SpreadRequest> parse_spread(const json& body) { return parse_situation(body, true); }
Expected<SpreadRequest> parse_network_policy(const json& body) { return parse_situation(body, false); }

std::optional<ApiError> apply_priorities(const agent::Network& net, const json& body, const std::string& path_prefix,
                                         std::vector<double>& w) {
  if (!body.is_object())
    return bad_request(path_prefix.empty() ? "" : path_prefix.substr(0, path_prefix.size() - 1),
                       "expected a JSON object of goal priorities");
  auto updated = w;
  for (const auto& [key, value] : body.items()) {
    const auto path = path_prefix + (key.empty() ? "\"\"" : key);  // the empty name shown as "", not as no path
    auto g = net.find_goal(key);
    if (!g) return bad_request(path, "unknown goal \"" + key + "\"");
    if (!value.is_number()) return bad_request(path, "expected a number, got " + JsonChecker::describe(value));
    if (auto why = agent::priority_error(value.get<double>())) return bad_request(path, *why);
    updated[*g] = value.get<double>() + 0.0;  // -0 is 0
  }
  w = std::move(updated);
  return std::nullopt;
}

}  // namespace sanrl::api
