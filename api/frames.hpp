#pragma once
// The stream's frames, one function per frame type of openapi.yaml (TickFrame, DecisionFrame,
// RunFrame, PrioritiesFrame, LinkFrame; EpisodeFrame is api/stream.hpp's episode_frame, built
// by the stream from an episode's numbers). The host stamps each with `wall_time` when it
// publishes it.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/network.hpp"
#include "agent/policy.hpp"
#include "storage/store.hpp"

namespace sanrl::api {

// A state as the list of its true conditions, the same way everywhere (frames, Q-table, policy).
[[nodiscard]] nlohmann::json state_json(const agent::Network& network, const agent::State& s);

// Priorities as {"goal": value}, for every goal of the network.
[[nodiscard]] nlohmann::json priorities_json(const agent::Network& network, const std::vector<double>& w);

// A run as the REST API and the run frame show it (schema Run).
[[nodiscard]] nlohmann::json run_json(const storage::RunRecord& run);

// TickFrame: the world at a moment; world_fields are the world kind's own (api/worlds).
[[nodiscard]] nlohmann::json tick_frame(std::int64_t agent, std::int64_t episode, double time,
                                        const nlohmann::json& world_fields);

// DecisionFrame: what the network chose, from which activations.
[[nodiscard]] nlohmann::json decision_frame(std::int64_t agent, std::int64_t episode, double time,
                                            const agent::Network& network, const agent::State& state,
                                            std::span<const double> activation, const agent::Decision& decision);

// RunFrame: a run's status or progress.
[[nodiscard]] nlohmann::json run_frame(std::int64_t agent, const storage::RunRecord& run);

// PrioritiesFrame: the goal priorities now in force.
[[nodiscard]] nlohmann::json priorities_frame(std::int64_t agent, const nlohmann::json& priorities);

// LinkFrame: a robot link's state changed; status is the link's (url, state, error, ...).
[[nodiscard]] nlohmann::json link_frame(std::int64_t agent, const nlohmann::json& status);

}  // namespace sanrl::api
