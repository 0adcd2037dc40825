// The map loader (sim/map.*, what `--map` and PUT /v1/maps read): any text is a map or an
// error naming where it is wrong. A map that loads writes out as a file that loads as the
// same map, and the navigation world takes it or refuses it with std::invalid_argument (a
// target GoToTarget cannot reach in time), then resets.
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "fuzz/fuzz.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sanrl;
  auto map = sim::parse_map(fuzz::as_text(data, size));
  if (!map) {
    fuzz::check(!map.error().what().empty(), "a rejection says why");
    return 0;
  }
  const auto written = sim::to_json(map.value());
  auto again = sim::map_from_json(written);
  fuzz::check(again.ok(), "a loaded map's file loads");
  fuzz::check(sim::to_json(again.value()) == written, "a loaded map's file is the same map");
  try {
    sim::NavigationWorld world(std::move(map).value());
    world.reset(1);
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
