#pragma once
// The bodies of the REST requests as types, parsed by agent::JsonChecker so that every body
// fails the same way: 400 bad_request naming the field ("params.gamma: expected a number, got
// a string"). What depends on the network or the store (a goal's name, a map that exists, a
// parameter's range) is checked by the host after parsing.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/learner.hpp"
#include "agent/network.hpp"
#include "api/errors.hpp"
#include "storage/store.hpp"

namespace sanrl::api {

// POST /v1/agents.
struct CreateAgentRequest {
  std::string network;
  agent::LearnerKind learner = agent::LearnerKind::san_rl;
  std::optional<std::string> name;   // the network's name when absent
  nlohmann::json world;              // checked by its kind (api/worlds)
  nlohmann::json params;             // learner and spreading parameters by name, each of its type
  std::optional<std::uint64_t> seed;  // from 0 to 2^63 - 1; random when absent
  nlohmann::json priorities;         // an object (goal -> priority), empty when absent
};
[[nodiscard]] Expected<CreateAgentRequest> parse_create_agent(const nlohmann::json& body);

// POST /v1/agents/{id}/runs.
struct StartRunRequest {
  storage::RunMode mode = storage::RunMode::train;
  std::int64_t episodes = 0;  // 1 to k_max_run_episodes
  storage::Pace pace = storage::Pace::max;
};
inline constexpr std::int64_t k_max_run_episodes = 100000;
[[nodiscard]] Expected<StartRunRequest> parse_start_run(const nlohmann::json& body);

// POST /v1/networks/spread and POST /v1/networks/policy: a network by its stored name or as a
// document, and the situation; what depends on the network is checked by the host.
struct SpreadRequest {
  nlohmann::json network;                   // a string (a stored network) or an object (a document)
  std::vector<std::string> state;           // literals: "C", "!C", or "C=0.7" (a truth)
  nlohmann::json priorities;                // an object, empty when absent
  long long cycles = 10;                    // 1 to k_max_api_spread_cycles
  std::uint64_t seed = 0;
};
// The API's bound on cycles: a 10,000-cycle answer of a 100-module network is 25 MB already.
inline constexpr long long k_max_api_spread_cycles = 10000;
[[nodiscard]] Expected<SpreadRequest> parse_spread(const nlohmann::json& body);
// The policy at rest takes the network, the priorities and the seed (no state, no cycles).
[[nodiscard]] Expected<SpreadRequest> parse_network_policy(const nlohmann::json& body);

// A priorities object ({"goal": value}, PUT /v1/agents/{id}/priorities, or a new agent's
// "priorities") applied over w, all or nothing: every name a goal of the network, every value a
// valid priority. An error names the field: path_prefix + goal.
[[nodiscard]] std::optional<ApiError> apply_priorities(const agent::Network& network, const nlohmann::json& body,
                                                       const std::string& path_prefix, std::vector<double>& w);

// A learner parameter by its documented name (agent::learner_param_fields), or nullptr.
[[nodiscard]] const agent::LearnerParamField* learner_param_field(std::string_view name);

// The spreading parameters an agent's params may override (the network's "params").
inline constexpr const char* k_spreading_params[] = {"pi",          "theta",         "phi",        "zeta",
                                                     "delta",       "omega",         "theta_decay", "executability",
                                                     "truth_step", "decision_period"};

}  // namespace sanrl::api
