#pragma once
// The kinds of world an agent can name ({"kind": "sim" | "symbolic" | ..., ...}), in a
// registry: each kind checks its documents, binds a network to its world and builds a world
// for a run. The simulator and the symbolic worlds are built in; a robot's world is another
// kind, registered by whoever wires the daemon (robot_bridge/robot_kind.hpp), so that the API
// knows no robot.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "agent/result.hpp"
#include "agent/world.hpp"
#include "api/errors.hpp"
#include "sim/map.hpp"
#include "storage/store.hpp"

namespace sanrl::api {

// A world for one run, with what its tick frames show.
struct RunWorld {
  std::unique_ptr<agent::World> world;
  std::function<nlohmann::json()> tick_fields;  // the world's fields of a `tick` frame
  bool paced_by_world = false;                  // a robot runs in its own time: never paced by the host
};

// What an agent's world keeps open while the agent has it (a robot's link). Destroying it
// closes it, with the robot stopped first.
class WorldLink {
 public:
  virtual ~WorldLink() = default;
  // A run waiting on the world (for odometry) notices a cancel at once.
  virtual void interrupt() = 0;
  // The agent's `link` field: url, state, error, connects, since.
  [[nodiscard]] virtual nlohmann::json status() const = 0;
};

// What a link reports, as the host wants it: its state changes (a `link` frame carries the
// status), faults and command latencies (metrics), log lines.
struct LinkHooks {
  std::int64_t agent = 0;
  std::function<void(const nlohmann::json& status, bool connected)> on_status;
  std::function<void(std::string_view kind)> on_fault;
  std::function<void(double seconds)> on_command_latency;
  std::function<void(std::string_view level, const std::string& line)> log;
};

// A world document checked against a network: what is stored, and how to run it.
class ResolvedWorld {
 public:
  virtual ~ResolvedWorld() = default;
  // As stored: a robot's or an inline symbolic world's with every setting filled in.
  [[nodiscard]] virtual const nlohmann::json& document() const = 0;
  // Whether the network runs in this world: its conditions, modules and goals are the world's.
  [[nodiscard]] virtual agent::Result<agent::WorldBinding> bind(const agent::Network& network) const = 0;
  // A world for one run. link: the agent's, for a kind that has one (it outlives the run);
  // cancelled: polled by a world that waits. Throws std::runtime_error when it cannot run.
  [[nodiscard]] virtual RunWorld make_run(WorldLink* link, std::function<bool()> cancelled) const = 0;
  // Whether make_run may build several worlds at once, each independent of the others and
  // of any link (the simulator's, a symbolic world's; not a robot's): a test run at pace
  // max then splits its episodes over the workers, a world each.
  [[nodiscard]] virtual bool replicable() const { return false; }
};

class WorldKind {
 public:
  virtual ~WorldKind() = default;
  [[nodiscard]] virtual std::string_view name() const = 0;
  // The document at `path` (whose "kind" is this one), checked: 400, 404 or 422 naming the
  // field. Maps are looked up in the store.
  [[nodiscard]] virtual Expected<std::unique_ptr<ResolvedWorld>> resolve(const nlohmann::json& world,
                                                                         const std::string& path,
                                                                         const agent::Network& network,
                                                                         storage::Store& store) const = 0;
  // The link an agent with this stored world keeps open; nullptr for a world that needs none.
  [[nodiscard]] virtual std::shared_ptr<WorldLink> connect(const nlohmann::json& /*document*/,
                                                           LinkHooks /*hooks*/) const {
    return nullptr;
  }
};

class WorldKinds {
 public:
  // With the built-in kinds: "sim" (the navigation simulator on a stored map) and "symbolic".
  WorldKinds();
  void add(std::unique_ptr<WorldKind> kind);  // a later kind of the same name replaces it
  [[nodiscard]] const WorldKind* find(std::string_view name) const;

  // By the document's "kind": 400 at path.kind naming the kinds there are.
  [[nodiscard]] Expected<std::unique_ptr<ResolvedWorld>> resolve(const nlohmann::json& world, const std::string& path,
                                                                 const agent::Network& network,
                                                                 storage::Store& store) const;
  [[nodiscard]] std::shared_ptr<WorldLink> connect(const nlohmann::json& document, LinkHooks hooks) const;

 private:
  std::vector<std::unique_ptr<WorldKind>> kinds_;
};

// The built-in kinds only, for a host that is given none.
const WorldKinds& builtin_world_kinds();

// A stored map by name, for the kinds that run on one: 404 or 422 at path.map.
// A tick frame's `readings`: every sensor of the world by name, what a continuous condition
// reads (docs/algorithm.md §6).
[[nodiscard]] nlohmann::json sensor_readings(const agent::World& world);

[[nodiscard]] Expected<sim::Map> stored_map(storage::Store& store, const std::string& name, const std::string& path);

}  // namespace sanrl::api
