#include "api/frames.hpp"

namespace sanrl::api {

using nlohmann::json;

json state_json(const agent::Network& network, const agent::State& s) { return network.true_conditions(s); }

json priorities_json(const agent::Network& net, const std::vector<double>& w) {
  json out = json::object();
  for (std::size_t g = 0; g < net.goals.size(); ++g) out[net.goals[g].name] = w[g];
  return out;
}

json run_json(const storage::RunRecord& r) {
  return {{"id", r.id},
          {"agent_id", r.agent_id},
          {"mode", storage::to_string(r.mode)},
          {"pace", storage::to_string(r.pace)},
          {"episodes", r.episodes},
          {"completed", r.completed},
          {"status", storage::to_string(r.status)},
          {"error", r.error},
          {"created_at", r.created_at},
          {"finished_at", r.finished_at}};
}

json tick_frame(std::int64_t agent, std::int64_t episode, double time, const json& world_fields) {
  json frame = {{"type", "tick"}, {"agent_id", agent}, {"episode", episode}, {"time", time}};
  frame.update(world_fields);
  return frame;
}

json decision_frame(std::int64_t agent, std::int64_t episode, double time, const agent::Network& net,
                    const agent::State& state, std::span<const double> activation, const agent::Decision& d) {
  json act = json::object();
  for (std::size_t x = 0; x < net.modules.size() && x < activation.size(); ++x) act[net.modules[x].name] = activation[x];
  return {{"type", "decision"},
          {"agent_id", agent},
          {"episode", episode},
          {"time", time},
          {"state", state_json(net, state)},
          {"activation", act},
          {"module", net.modules[d.module].name},
          {"explored", d.explored},
          {"executable", d.executable},
          {"threshold", d.threshold ? json(*d.threshold) : json(nullptr)}};
}

json run_frame(std::int64_t agent, const storage::RunRecord& run) {
  return {{"type", "run"}, {"agent_id", agent}, {"run", run_json(run)}};
}

json priorities_frame(std::int64_t agent, const json& priorities) {
  return {{"type", "priorities"}, {"agent_id", agent}, {"priorities", priorities}};
}

json link_frame(std::int64_t agent, const json& status) {
  json frame = status;
  frame["type"] = "link";
  frame["agent_id"] = agent;
  return frame;
}

}  // namespace sanrl::api
