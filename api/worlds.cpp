#include "api/worlds.hpp"

#include "agent/json_checker.hpp"
#include "sim/navigation_world.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::api {
namespace {

using nlohmann::json;
using agent::JsonChecker;

// ---- the simulator: {"kind": "sim", "map": NAME} ----

class SimWorld final : public ResolvedWorld {
 public:
  SimWorld(json document, sim::Map map) : document_(std::move(document)), map_(std::move(map)) {}

  [[nodiscard]] const json& document() const override { return document_; }
  [[nodiscard]] agent::Result<agent::WorldBinding> bind(const agent::Network& network) const override {
    return agent::WorldBinding::bind(network, sim::NavigationWorld(map_));
  }

  [[nodiscard]] bool replicable() const override { return true; }

  [[nodiscard]] RunWorld make_run(WorldLink*, std::function<bool()>) const override {
    auto owned = std::make_unique<sim::NavigationWorld>(map_);
    const sim::NavigationWorld* w = owned.get();
    RunWorld r;
    r.tick_fields = [w] {
      json enemies = json::array();
      for (std::size_t i = 0; i < w->map().enemies.size(); ++i) {
        const auto& e = w->map().enemies[i];
        enemies.push_back({{"x", e.position.x}, {"y", e.position.y}, {"fire_range", e.fire_range},
                           {"in_range", w->in_fire_range(i)}});
      }
      const auto& pose = w->pose();
      const auto behaviour = w->behaviour();
      return json{{"world", "sim"},
                  {"pose", {{"x", pose.position.x}, {"y", pose.position.y}, {"heading", pose.heading}}},
                  {"health", w->health()}, {"speed_factor", w->speed_factor()}, {"enemies", enemies},
                  {"conditions", {{"AtTarget", w->condition(sim::k_at_target)}, {"Enemy", w->condition(sim::k_enemy)}}},
                  {"readings", sensor_readings(*w)},
                  {"behaviour", behaviour ? json(w->behaviour_names()[*behaviour]) : json(nullptr)},
                  {"shots", w->shots().size()}, {"hits", w->hits()}};
    };
    r.world = std::move(owned);
    return r;
  }

 private:
  json document_;
  sim::Map map_;
};

class SimKind final : public WorldKind {
 public:
  [[nodiscard]] std::string_view name() const override { return "sim"; }
  [[nodiscard]] Expected<std::unique_ptr<ResolvedWorld>> resolve(const json& world, const std::string& path,
                                                                 const agent::Network&,
                                                                 storage::Store& store) const override {
    JsonChecker check;
    if (!check.object(world, path, {"kind", "map"}, {})) return bad_request(*check.error);
    if (!world.contains("map") || !world["map"].is_string())
      return bad_request(JsonChecker::child(path, "map"), "expected a map name");
    auto map = stored_map(store, world["map"].get<std::string>(), path);
    if (!map.ok()) return map.error();
    return std::unique_ptr<ResolvedWorld>(std::make_unique<SimWorld>(world, std::move(map).value()));
  }
};

// ---- symbolic worlds: {"kind": "symbolic", "domain": NAME} or the whole document inline ----

class SymbolicWorldSpec final : public ResolvedWorld {
 public:
  SymbolicWorldSpec(json document, sim::SymbolicDomain domain)
      : document_(std::move(document)), domain_(std::move(domain)) {}

  [[nodiscard]] const json& document() const override { return document_; }
  [[nodiscard]] agent::Result<agent::WorldBinding> bind(const agent::Network& network) const override {
    return agent::WorldBinding::bind(network, sim::SymbolicWorld(domain_));
  }

  [[nodiscard]] bool replicable() const override { return true; }

  [[nodiscard]] RunWorld make_run(WorldLink*, std::function<bool()>) const override {
    auto owned = std::make_unique<sim::SymbolicWorld>(domain_);
    const sim::SymbolicWorld* w = owned.get();
    RunWorld r;
    r.tick_fields = [w] {
      const auto& net = w->domain().network;
      json conditions = json::object(), achieved = json::object();
      for (std::size_t c = 0; c < net.conditions.size(); ++c) conditions[net.conditions[c]] = w->condition(c);
      for (std::size_t g = 0; g < net.goals.size(); ++g) {
        const auto& t = w->first_achieved()[g];
        achieved[net.goals[g].name] = t ? json(*t) : json(nullptr);
      }
      const auto behaviour = w->behaviour();
      return json{{"world", "symbolic"}, {"domain", w->domain().name}, {"conditions", conditions},
                  {"readings", sensor_readings(*w)},
                  {"behaviour", behaviour ? json(net.modules[*behaviour].name) : json(nullptr)},
                  {"achieved", achieved}};
    };
    r.world = std::move(owned);
    return r;
  }

 private:
  json document_;
  sim::SymbolicDomain domain_;
};

class SymbolicKind final : public WorldKind {
 public:
  [[nodiscard]] std::string_view name() const override { return "symbolic"; }
  [[nodiscard]] Expected<std::unique_ptr<ResolvedWorld>> resolve(const json& world, const std::string& path,
                                                                 const agent::Network& network,
                                                                 storage::Store&) const override {
    json document = world;
    if (world.contains("domain")) {
      JsonChecker check;
      if (!check.object(world, path, {"kind", "domain"}, {})) return bad_request(*check.error);
      const auto& name = world["domain"];
      const auto domain_path = JsonChecker::child(path, "domain");
      if (!name.is_string()) return bad_request(domain_path, "expected the name of a built-in symbolic world");
      const auto text = sim::builtin_symbolic_json(name.get<std::string>());
      if (text.empty()) return not_found("no built-in symbolic world " + name.dump(), domain_path);
      document = json::parse(text);
    }
    auto domain = sim::symbolic_domain_from_json(document, network);
    if (!domain.ok()) {
      const auto& e = domain.error();
      const auto field = e.path.empty() || e.path == "(document)" ? path : path + "." + e.path;
      return invalid(field, field + ": " + e.message);
    }
    // A built-in is stored by its name, an inline world whole (every setting filled in).
    json stored = world.contains("domain") ? world : json(sim::to_json(domain.value()));
    return std::unique_ptr<ResolvedWorld>(
        std::make_unique<SymbolicWorldSpec>(std::move(stored), std::move(domain).value()));
  }
};

}  // namespace

json sensor_readings(const agent::World& world) {
  json readings = json::object();
  const auto sensors = world.sensor_names();
  for (std::size_t i = 0; i < sensors.size(); ++i) readings[sensors[i]] = world.sensor(i);
  return readings;
}

Expected<sim::Map> stored_map(storage::Store& store, const std::string& name, const std::string& path) {
  const auto map_path = JsonChecker::child(path, "map");
  auto doc = store.map(name);
  if (!doc) return not_found("no map \"" + name + "\"", map_path);
  auto map = sim::map_from_json(doc->document);
  if (!map.ok()) return invalid(map_path, map.error().what());
  return std::move(map).value();
}

WorldKinds::WorldKinds() {
  add(std::make_unique<SimKind>());
  add(std::make_unique<SymbolicKind>());
}

void WorldKinds::add(std::unique_ptr<WorldKind> kind) {
  for (auto& k : kinds_) {
    if (k->name() == kind->name()) {
      k = std::move(kind);
      return;
    }
  }
  kinds_.push_back(std::move(kind));
}

const WorldKind* WorldKinds::find(std::string_view name) const {
  for (const auto& k : kinds_)
    if (k->name() == name) return k.get();
  return nullptr;
}

Expected<std::unique_ptr<ResolvedWorld>> WorldKinds::resolve(const json& world, const std::string& path,
                                                             const agent::Network& network,
                                                             storage::Store& store) const {
  if (!world.is_object()) return bad_request(path, "expected an object, got " + JsonChecker::describe(world));
  const WorldKind* kind = world.contains("kind") && world["kind"].is_string()
                              ? find(world["kind"].get<std::string>())
                              : nullptr;
  if (!kind) {
    std::string names;
    for (std::size_t i = 0; i < kinds_.size(); ++i)
      names += std::string(i == 0 ? "" : i + 1 == kinds_.size() ? " or " : ", ") + "\"" +
               std::string(kinds_[i]->name()) + "\"";
    return bad_request(JsonChecker::child(path, "kind"), "expected " + names);
  }
  return kind->resolve(world, path, network, store);
}

std::shared_ptr<WorldLink> WorldKinds::connect(const json& document, LinkHooks hooks) const {
  if (!document.is_object() || !document.contains("kind") || !document["kind"].is_string()) return nullptr;
  const auto* kind = find(document["kind"].get<std::string>());
  return kind ? kind->connect(document, std::move(hooks)) : nullptr;
}

const WorldKinds& builtin_world_kinds() {
  static const WorldKinds kinds;
  return kinds;
}

}  // namespace sanrl::api
