#include "api/stream.hpp"

#include <array>

#include <nlohmann/json.hpp>

namespace sanrl::api {
namespace {
constexpr std::array<std::string_view, k_frame_kinds> k_names = {"tick", "decision", "episode", "priorities", "run", "link"};
}  // namespace

std::string_view to_string(FrameKind kind) { return k_names[static_cast<std::size_t>(kind)]; }

std::optional<FrameKind> frame_kind_from_string(std::string_view name) {
  for (std::size_t k = 0; k < k_names.size(); ++k)
    if (k_names[k] == name) return static_cast<FrameKind>(k);
  return std::nullopt;
}

std::string episode_frame(const EpisodeSummary& e) {
  using nlohmann::json;
  json components = json::object(), priorities = json::object();
  if (e.component_names) {
    const auto& goals = *e.component_names;
    for (std::size_t g = 0; g < goals.size(); ++g) {
      if (g < e.components.size()) components[goals[g]] = e.components[g];
      if (g < e.priorities.size()) priorities[goals[g]] = e.priorities[g];
    }
  }
  return json{{"type", "episode"},      {"agent_id", e.agent_id}, {"episode", e.index},    {"run_id", e.run_id},
              {"mode", e.mode},         {"reward", e.reward},     {"components", components}, {"outcome", e.outcome},
              {"duration", e.duration}, {"decisions", e.decisions}, {"priorities", priorities}, {"wall_time", e.wall_time}}
      .dump();
}

}  // namespace sanrl::api
