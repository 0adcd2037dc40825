#include "storage/store.hpp"

#include <array>
#include <utility>

#include "storage/postgres.hpp"
#include "storage/postgres_store.hpp"
#include "storage/sqlite_store.hpp"

namespace sanrl::storage {
namespace {

// Each enum's names, in the enum's order: the one place a name is spelt.
constexpr std::array<std::string_view, 2> k_modes = {"train", "test"};
constexpr std::array<std::string_view, 2> k_paces = {"max", "realtime"};
constexpr std::array<std::string_view, 6> k_statuses = {"queued",    "running",     "completed",
                                                        "cancelled", "interrupted", "failed"};

template <class E, std::size_t N>
std::optional<E> parse(const std::array<std::string_view, N>& names, std::string_view name) {
  for (std::size_t i = 0; i < N; ++i)
    if (names[i] == name) return static_cast<E>(i);
  return std::nullopt;
}

}  // namespace

std::string_view to_string(RunMode mode) { return k_modes.at(static_cast<std::size_t>(mode)); }
std::string_view to_string(Pace pace) { return k_paces.at(static_cast<std::size_t>(pace)); }
std::string_view to_string(RunStatus status) { return k_statuses.at(static_cast<std::size_t>(status)); }
std::optional<RunMode> run_mode_from_string(std::string_view name) { return parse<RunMode>(k_modes, name); }
std::optional<Pace> pace_from_string(std::string_view name) { return parse<Pace>(k_paces, name); }
std::optional<RunStatus> run_status_from_string(std::string_view name) { return parse<RunStatus>(k_statuses, name); }

bool is_final(RunStatus status) { return status != RunStatus::queued && status != RunStatus::running; }

std::unique_ptr<Store> open_store(const std::string& location, Durability durability, const std::string& password,
                                  const ClusterOptions& cluster) {
  if (is_postgres_uri(location)) return std::make_unique<PostgresStore>(location, password, cluster);
  return std::make_unique<SqliteStore>(location, durability);
}

}  // namespace sanrl::storage
