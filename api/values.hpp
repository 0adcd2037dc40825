#pragma once
// A learner's values as the store keeps them and as the REST API reads them back: rows of
// (state, module, goal, value), where goal is "" for Q itself, a goal's name for a per-goal
// value Q_g, "@visits" for the pair's update count and "@moment:<g>:<h>" for
// san-rl-consistent's second moments ('@' is in no goal's name).
#include <functional>
#include <optional>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/learner.hpp"
#include "storage/store.hpp"

namespace sanrl::api {

// Puts stored rows into the learner's tables (a row of a module or goal the network no
// longer has is skipped), so that a restarted agent steps and trusts as before.
void load_values(agent::Learner& learner, const std::vector<storage::QValueRecord>& rows);

// The rows of every table for the pairs the learner's last episode touched.
[[nodiscard]] std::vector<storage::QValueRecord> touched_rows(const agent::Learner& learner);

// GET /v1/agents/{id}/qtable: the stored rows (ordered by state and module), with per-goal
// values combined under the learner's current priorities.
[[nodiscard]] nlohmann::json q_table_json(std::string_view learner_name, const agent::Learner& learner,
                                          const std::vector<storage::QValueRecord>& rows);

// GET /v1/agents/{id}/policy: the greedy choice in every state (or, with more than ten
// conditions, in every state the values know), of a learner loaded from the store.
// `stop` is asked between states (each state is a whole decision, up to 1,000 spreading
// cycles): nullopt when it said stop.
[[nodiscard]] std::optional<nlohmann::json> policy_json(const agent::Learner& learner,
                                                        const std::function<bool()>& stop = {});

}  // namespace sanrl::api
