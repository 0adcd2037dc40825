#include "robot_bridge/robot_kind.hpp"

#include <stdexcept>
#include <string>

#include "robot_bridge/bound_world.hpp"
#include "robot_bridge/robot_link.hpp"
#include "robot_bridge/robot_world.hpp"
#include "sim/navigation_world.hpp"

namespace sanrl::robot_bridge {
namespace {

using nlohmann::json;

json status_json(const LinkSettings& settings, const LinkStatus& st) {
  return {{"url", settings.url}, {"state", to_string(st.state)}, {"error", st.error}, {"connects", st.connects},
          {"since", st.since}};
}

// The agent's RobotLink, as the host holds a world's link.
class Link final : public api::WorldLink {
 public:
  Link(LinkSettings settings, RobotLink::Handlers handlers) : link(std::move(settings), std::move(handlers)) {}
  void interrupt() override { link.interrupt(); }
  [[nodiscard]] json status() const override { return status_json(link.settings(), link.status()); }
  RobotLink link;
};

class RobotSpec final : public api::ResolvedWorld {
 public:
  RobotSpec(RobotWorldSettings settings, sim::Map task)
      : settings_(std::move(settings)), task_(std::move(task)), document_(to_json(settings_)) {}

  [[nodiscard]] const json& document() const override { return document_; }
  // The robot's task is the navigation task: the network binds as to the simulator's world,
  // whose conditions, behaviours and sensors RobotWorld has by the same names and indices, and
  // then to the sensors the document declares.
  [[nodiscard]] agent::Result<agent::WorldBinding> bind(const agent::Network& network) const override {
    auto names = agent::WorldNames::of(sim::NavigationWorld(task_));
    names.sensors = RobotWorld::sensor_names_of(settings_);
    return agent::WorldBinding::bind(network, names);
  }

  [[nodiscard]] api::RunWorld make_run(api::WorldLink* link, std::function<bool()> cancelled) const override {
    auto* robot = dynamic_cast<Link*>(link);
    if (!robot) throw std::runtime_error("the agent's robot link is not open");
    const double min_time = sim::NavigationWorld(task_).min_time();
    auto owned = std::make_unique<RobotWorld>(robot->link, settings_, task_, min_time, std::move(cancelled));
    const RobotWorld* w = owned.get();
    api::RunWorld r;
    r.paced_by_world = true;
    r.tick_fields = [w] {
      json enemies = json::array();
      for (const auto& e : w->enemies()) enemies.push_back({{"x", e.x}, {"y", e.y}});
      const auto& pose = w->pose();
      const auto behaviour = w->behaviour();
      return json{{"world", "robot"},
                  {"pose", {{"x", pose.position.x}, {"y", pose.position.y}, {"heading", pose.heading}}},
                  {"health", w->health()}, {"enemies", enemies},
                  {"conditions", {{"AtTarget", w->condition(sim::k_at_target)}, {"Enemy", w->condition(sim::k_enemy)}}},
                  {"readings", api::sensor_readings(*w)},
                  {"behaviour", behaviour ? json(w->behaviour_names()[*behaviour]) : json(nullptr)},
                  {"paused", w->paused()}};
    };
    r.world = std::move(owned);
    return r;
  }

 private:
  RobotWorldSettings settings_;
  sim::Map task_;
  json document_;
};

// A robot whose conditions and modules are bound to its topics and actions (bound_world.hpp).
class BoundSpec final : public api::ResolvedWorld {
 public:
  explicit BoundSpec(BoundWorldSettings settings) : settings_(std::move(settings)), document_(to_json(settings_)) {}

  [[nodiscard]] const json& document() const override { return document_; }
  [[nodiscard]] agent::Result<agent::WorldBinding> bind(const agent::Network& network) const override {
    agent::WorldNames names;
    for (const auto& c : settings_.conditions) names.conditions.push_back(c.name);
    for (const auto& m : settings_.modules) names.behaviours.push_back(m.name);
    for (const auto& t : settings_.terms) names.reward_literals.push_back(t.literal);
    for (const auto& t : settings_.sensors) names.sensors.push_back(t.name);
    return agent::WorldBinding::bind(network, names);
  }

  [[nodiscard]] api::RunWorld make_run(api::WorldLink* link, std::function<bool()> cancelled) const override {
    auto* robot = dynamic_cast<Link*>(link);
    if (!robot) throw std::runtime_error("the agent's robot link is not open");
    auto owned = std::make_unique<BoundRobotWorld>(robot->link, settings_, std::move(cancelled));
    const BoundRobotWorld* w = owned.get();
    api::RunWorld r;
    r.paced_by_world = true;
    r.tick_fields = [w] {
      const auto& s = w->settings();
      json conditions = json::object();
      for (std::size_t i = 0; i < s.conditions.size(); ++i) conditions[s.conditions[i].name] = w->condition(i);
      json ages = json::object();
      const auto a = w->ages();
      for (std::size_t i = 0; i < a.size() && i < s.link.sensors.size(); ++i)
        ages[s.link.sensors[i].name] = a[i] < 0 ? json(nullptr) : json(a[i]);
      json action = nullptr;
      if (const auto m = w->goal_module()) {
        const auto& module = s.modules[*m];
        action = {{"module", module.name}, {"kind", to_string(module.kind)},
                  {"action", module.kind == ModuleKind::topic ? module.topic.topic : module.action}, {"state", "sent"}};
        if (const auto g = w->goal()) {
          action["state"] = to_string(g->state);
          action["feedbacks"] = g->feedbacks;
          if (g->state == GoalState::finished) action["status"] = to_string(g->status);
        }
      }
      const auto behaviour = w->behaviour();
      return json{{"world", "robot"},
                  {"conditions", conditions},
                  {"readings", api::sensor_readings(*w)},
                  {"ages", ages},
                  {"behaviour", behaviour ? json(s.modules[*behaviour].name) : json(nullptr)},
                  {"action", action},
                  {"paused", w->paused()}};
    };
    r.world = std::move(owned);
    return r;
  }

 private:
  BoundWorldSettings settings_;
  json document_;
};

class RobotKind final : public api::WorldKind {
 public:
  [[nodiscard]] std::string_view name() const override { return "robot"; }

  [[nodiscard]] api::Expected<std::unique_ptr<api::ResolvedWorld>> resolve(const json& world, const std::string& path,
                                                                           const agent::Network& network,
                                                                           storage::Store& store) const override {
    if (is_bound_robot_world(world)) {
      // The document's shape (400), then the network it must cover (422), as for a symbolic world.
      auto shape = parse_bound_robot_world(world, path, nullptr);
      if (!shape.ok()) return api::bad_request(shape.error().path, shape.error().message);
      auto bound = parse_bound_robot_world(world, path, &network);
      if (!bound.ok()) return api::invalid(bound.error().path, bound.error().message);
      return std::unique_ptr<api::ResolvedWorld>(std::make_unique<BoundSpec>(std::move(bound).value()));
    }
    auto settings = parse_robot_world(world, path);
    if (!settings.ok()) return api::bad_request(settings.error().path, settings.error().message);
    auto task = api::stored_map(store, settings.value().map, path);
    if (!task.ok()) return task.error();
    return std::unique_ptr<api::ResolvedWorld>(
        std::make_unique<RobotSpec>(std::move(settings).value(), std::move(task).value()));
  }

  [[nodiscard]] std::shared_ptr<api::WorldLink> connect(const json& document, api::LinkHooks hooks) const override {
    LinkSettings link_settings;
    if (is_bound_robot_world(document)) {
      auto bound = parse_bound_robot_world(document, "world", nullptr);
      if (!bound.ok()) return nullptr;  // stored documents were checked when they were stored
      link_settings = bound.value().link;
    } else {
      auto settings = parse_robot_world(document, "world");
      if (!settings.ok()) return nullptr;
      link_settings = settings.value().link;
    }
    RobotLink::Handlers handlers;
    handlers.on_status = [on_status = hooks.on_status, link_settings](const LinkStatus& st) {
      if (on_status) on_status(status_json(link_settings, st), st.state == LinkState::connected);
    };
    handlers.on_fault = [on_fault = hooks.on_fault](std::string_view kind, const std::string&) {
      if (on_fault) on_fault(kind);
    };
    handlers.log = hooks.log;
    handlers.on_command_latency = hooks.on_command_latency;
    return std::make_shared<Link>(std::move(link_settings), std::move(handlers));
  }
};

}  // namespace

std::unique_ptr<api::WorldKind> robot_world_kind() { return std::make_unique<RobotKind>(); }

}  // namespace sanrl::robot_bridge
