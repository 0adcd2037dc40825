#include "api/stream.hpp"

#include <array>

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

}  // namespace sanrl::api
