#include "api/agent_host.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>
#include <unordered_map>

#include "agent/episode.hpp"
#include "agent/network.hpp"
#include "agent/random.hpp"
#include "robot_bridge/robot_world.hpp"
#include "sim/map.hpp"
#include "sim/navigation_world.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::api {
namespace {

using Clock = std::chrono::steady_clock;

ApiError bad_request(std::string path, std::string message) {
  return {400, "bad_request", std::move(message), std::move(path)};
}
// path: the body's field that names what is missing or taken, when a body named it.
ApiError not_found(std::string what, std::string path = "") { return {404, "not_found", std::move(what), std::move(path)}; }
ApiError conflict(std::string what, std::string path = "") { return {409, "conflict", std::move(what), std::move(path)}; }
ApiError invalid(std::string path, std::string message) {
  return {422, "invalid_document", std::move(message), std::move(path)};
}

std::string join(const char* prefix, const std::string& path) {
  return path.empty() ? prefix : std::string(prefix) + "." + path;
}

std::optional<ApiError> only_keys(const json& body, std::initializer_list<const char*> keys, const std::string& path) {
  if (!body.is_object()) return bad_request(path, "expected a JSON object");
  for (const auto& [key, value] : body.items()) {
    bool known = false;
    for (const char* k : keys) known = known || key == k;
    if (!known) return bad_request(path.empty() ? key : path + "." + key, "unknown field");
  }
  return std::nullopt;
}

// Every parameter of the learner, by name, into out (what an agent shows and stores).
void put_learner_params(agent::LearnerKind kind, const agent::LearnerParams& params, json& out) {
  for (const auto& f : agent::learner_param_fields()) {
    if (!f.applies_to(kind)) continue;
    if (f.number) out[f.name] = params.*(f.number);
    else out[f.name] = params.*(f.flag);
  }
}

const agent::LearnerParamField* learner_field(std::string_view key) {
  for (const auto& f : agent::learner_param_fields())
    if (key == f.name) return &f;
  return nullptr;
}
constexpr const char* k_san_params[] = {"pi", "theta", "phi", "zeta", "delta", "omega", "theta_decay"};

}  // namespace

json state_json(const agent::Network& network, const agent::State& s) { return network.true_conditions(s); }

// ---- the hosted agent ----

struct AgentHost::Hosted {
  storage::AgentRecord record;  // guarded by AgentHost::mutex_
  std::shared_ptr<const agent::SpreadingNetwork> net;
  agent::LearnerKind kind = agent::LearnerKind::san_rl;
  agent::LearnerParams params;
  std::unique_ptr<agent::Learner> learner;  // the run thread's while a run is active
  std::optional<storage::RunRecord> run;    // the active run, guarded by mutex_
  std::shared_ptr<robot_bridge::RobotLink> link;  // a robot world's, guarded by mutex_
  std::atomic<bool> cancel{false};
  // When the last tick and decision frames were built, kept across episodes so that a run at
  // pace max, whose episodes last less than a frame period, is sampled all through its
  // episodes; and the rates the stream's clients want (all the run thread's).
  std::chrono::steady_clock::time_point last_tick_frame, last_decision_frame, rates_at;
  double tick_rate = 0, decision_rate = 0;
};

namespace {

agent::State parse_state_json(const agent::Network& net, const std::string& text) {
  agent::State s(net.conditions.size());
  for (const auto& name : json::parse(text)) {
    if (auto c = net.find_condition(name.get<std::string>())) s.set(*c, true);
  }
  return s;
}

// The value table a stored row belongs to: Q itself (goal ""), or Q_g for a learner with
// per-goal values; nullopt for a row this learner has no table for.
// A network without goals gives a per-goal learner a single table, kept as goal "".
std::optional<std::size_t> table_of(const agent::Learner& learner, const std::string& goal) {
  if (!learner.per_goal_values() || learner.network().goals.empty())
    return goal.empty() ? std::optional<std::size_t>(0) : std::nullopt;
  return learner.network().find_goal(goal);
}

std::string goal_of(const agent::Learner& learner, std::size_t table) {
  const auto& goals = learner.network().goals;
  return learner.per_goal_values() && table < goals.size() ? goals[table].name : std::string();
}

// Beside the values, in the same rows under names no goal can have ('@' is not a name
// character): each pair's update count n(s, x), and san-rl-consistent's second moments
// E[G_g G_h] as "@moment:<g>:<h>"; so a restarted agent steps and trusts as before.
constexpr std::string_view k_visits_row = "@visits", k_moment_row = "@moment:";

std::string moment_row(const agent::Network& net, std::size_t g, std::size_t h) {
  return std::string(k_moment_row) + net.goals[g].name + ":" + net.goals[h].name;
}

void load_q(agent::Learner& learner, const std::vector<storage::QValueRecord>& rows) {
  const auto& net = learner.network();
  auto* consistent = dynamic_cast<agent::SanRlConsistentLearner*>(&learner);
  std::unordered_map<std::string, std::size_t> moments;  // row name -> moment table, named once
  if (consistent) {
    std::size_t i = 0;
    for (std::size_t g = 0; g < net.goals.size(); ++g)
      for (std::size_t h = g; h < net.goals.size(); ++h, ++i) moments.emplace(moment_row(net, g, h), i);
  }
  for (const auto& r : rows) {
    auto x = net.find_module(r.module);
    if (!x) continue;
    const auto s = parse_state_json(net, r.state);
    if (r.goal == k_visits_row) {
      learner.visits().at(s, *x) = r.value;
    } else if (r.goal.starts_with(k_moment_row)) {
      const auto m = moments.find(r.goal);
      if (m != moments.end() && m->second < consistent->moments().size()) consistent->moments()[m->second].at(s, *x) = r.value;
    } else if (auto t = table_of(learner, r.goal)) {
      learner.q_tables()[*t].at(s, *x) = r.value;
    }
  }
}

// The rows of every table for the pairs the last episode touched.
std::vector<storage::QValueRecord> touched_rows(const agent::Learner& learner) {
  const auto& net = learner.network();
  const auto* consistent = dynamic_cast<const agent::SanRlConsistentLearner*>(&learner);
  std::vector<storage::QValueRecord> rows;
  for (const auto& [s, x] : learner.touched()) {
    const auto state = state_json(net, s).dump();
    const auto& module = net.modules[x].name;
    for (std::size_t t = 0; t < learner.q_tables().size(); ++t)
      rows.push_back({state, module, learner.q_tables()[t].value(s, x), goal_of(learner, t)});
    rows.push_back({state, module, learner.visits().value(s, x), std::string(k_visits_row)});
    if (consistent) {
      std::size_t i = 0;
      for (std::size_t g = 0; g < net.goals.size(); ++g)
        for (std::size_t h = g; h < net.goals.size(); ++h, ++i)
          if (i < consistent->moments().size())
            rows.push_back({state, module, consistent->moments()[i].value(s, x), moment_row(net, g, h)});
    }
  }
  return rows;
}

// Applies {"goal": value, ...} over w, all or nothing: every name a goal, every value finite
// and >= 0; an error names the field (path_prefix + goal).
std::optional<ApiError> apply_priorities(const agent::Network& net, const json& body, const std::string& path_prefix,
                                         std::vector<double>& w) {
  auto updated = w;
  for (const auto& [key, value] : body.items()) {
    auto g = net.find_goal(key);
    if (!g) return bad_request(path_prefix + key, "unknown goal \"" + key + "\"");
    if (!value.is_number()) return bad_request(path_prefix + key, "expected a number");
    if (auto why = agent::priority_error(value.get<double>())) return bad_request(path_prefix + key, *why);
    updated[*g] = value.get<double>();
  }
  w = std::move(updated);
  return std::nullopt;
}

json priorities_json(const agent::Network& net, const std::vector<double>& w) {
  json out = json::object();
  for (std::size_t g = 0; g < net.goals.size(); ++g) out[net.goals[g].name] = w[g];
  return out;
}

// The world an agent names: {"kind":"sim","map":"paper"}, {"kind":"robot","url":...}, or a
// symbolic world, built in ({"kind":"symbolic","domain":"office"}) or the whole document
// inline ({"kind":"symbolic","name":...,"modules":[...],...}, sim/symbolic_world.hpp),
// validated against the agent's network.
struct WorldSpec {
  sim::Map map;  // the simulator's world, or the robot's task (target, robot, limits)
  std::optional<robot_bridge::RobotWorldSettings> robot;
  std::optional<sim::SymbolicDomain> symbolic;
  json document;  // as stored: a robot or inline symbolic world with every setting filled in
};

Expected<WorldSpec> symbolic_world_spec(const json& world, const std::string& path, const agent::Network& network) {
  WorldSpec spec;
  json document = world;
  if (world.contains("domain")) {
    if (auto e = only_keys(world, {"kind", "domain"}, path)) return *e;
    const auto& name = world["domain"];
    if (!name.is_string()) return bad_request(path + ".domain", "expected the name of a built-in symbolic world");
    const auto text = sim::builtin_symbolic_json(name.get<std::string>());
    if (text.empty()) return not_found("no built-in symbolic world " + name.dump(), path + ".domain");
    document = json::parse(text);
  }
  auto domain = sim::symbolic_domain_from_json(document, network);
  if (!domain.ok()) {
    const auto& e = domain.error();
    const auto field = e.path.empty() || e.path == "(document)" ? path : path + "." + e.path;
    return invalid(field, field + ": " + e.message);
  }
  spec.document = world.contains("domain") ? world : json(sim::to_json(domain.value()));
  spec.symbolic = std::move(domain).value();
  return spec;
}

Expected<WorldSpec> world_spec(storage::Store& store, const json& world, const std::string& path,
                               const agent::Network& network) {
  constexpr const char* k_kinds = "expected \"sim\", \"robot\" or \"symbolic\"";
  if (!world.is_object()) return bad_request(path, "expected a JSON object");
  if (!world.contains("kind") || !world["kind"].is_string()) return bad_request(path + ".kind", k_kinds);
  const auto kind = world["kind"].get<std::string>();
  if (kind == "symbolic") return symbolic_world_spec(world, path, network);
  WorldSpec spec;
  std::string map_name;
  if (kind == "robot") {
    auto settings = robot_bridge::parse_robot_world(world, path);
    if (!settings.ok()) return bad_request(settings.error().path, settings.error().message);
    map_name = settings.value().map;
    spec.document = robot_bridge::to_json(settings.value());
    spec.robot = std::move(settings).value();
  } else if (kind == "sim") {
    if (auto e = only_keys(world, {"kind", "map"}, path)) return *e;
    if (!world.contains("map") || !world["map"].is_string()) return bad_request(path + ".map", "expected a map name");
    map_name = world["map"].get<std::string>();
    spec.document = world;
  } else {
    return bad_request(path + ".kind", k_kinds);
  }
  auto doc = store.map(map_name);
  if (!doc) return not_found("no map \"" + map_name + "\"", path + ".map");
  auto map = sim::map_from_json(doc->document);
  if (!map.ok()) return invalid(path + ".map", map.error().what());
  spec.map = std::move(map).value();
  return spec;
}

// Whether the network binds to the world the spec names (its conditions, modules, goals).
agent::Result<agent::WorldBinding> bind_spec(const agent::Network& network, const WorldSpec& spec) {
  if (spec.symbolic) return agent::WorldBinding::bind(network, sim::SymbolicWorld(*spec.symbolic));
  return agent::WorldBinding::bind(network, sim::NavigationWorld(spec.map));
}

// A world for a run, with what its stream frames show.
struct RunWorld {
  std::unique_ptr<agent::World> world;
  std::function<json()> tick_fields;
  bool paced_by_world = false;  // a robot runs in its own time
};

RunWorld sim_run_world(const sim::Map& map) {
  auto owned = std::make_unique<sim::NavigationWorld>(map);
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
                {"behaviour", behaviour ? json(w->behaviour_names()[*behaviour]) : json(nullptr)},
                {"shots", w->shots().size()}, {"hits", w->hits()}};
  };
  r.world = std::move(owned);
  return r;
}

RunWorld symbolic_run_world(const sim::SymbolicDomain& domain) {
  auto owned = std::make_unique<sim::SymbolicWorld>(domain);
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
                {"behaviour", behaviour ? json(net.modules[*behaviour].name) : json(nullptr)},
                {"achieved", achieved}};
  };
  r.world = std::move(owned);
  return r;
}

RunWorld robot_run_world(robot_bridge::RobotLink& link, const WorldSpec& spec, std::function<bool()> cancelled) {
  const double min_time = sim::NavigationWorld(spec.map).min_time();
  auto owned = std::make_unique<robot_bridge::RobotWorld>(link, *spec.robot, spec.map, min_time, std::move(cancelled));
  const robot_bridge::RobotWorld* w = owned.get();
  RunWorld r;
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
                {"behaviour", behaviour ? json(w->behaviour_names()[*behaviour]) : json(nullptr)},
                {"paused", w->paused()}};
  };
  r.world = std::move(owned);
  return r;
}

json link_json(const robot_bridge::RobotLink& link) {
  const auto st = link.status();
  return {{"url", link.settings().url}, {"state", robot_bridge::to_string(st.state)}, {"error", st.error},
          {"connects", st.connects}, {"since", st.since}};
}

}  // namespace

// Watches a running episode: stream frames, real-time pacing, cancellation.
class AgentHost::RunObserver final : public agent::EpisodeObserver {
 public:
  RunObserver(AgentHost& host, Hosted& hosted, const RunWorld& world, bool realtime, std::int64_t episode)
      : host_(host), hosted_(hosted), world_(world), realtime_(realtime && !world.paced_by_world), episode_(episode),
        started_(Clock::now()) {}

  void on_decision(const agent::State& s, const agent::Decision& d, std::span<const double> activation) override {
    const auto now = Clock::now();
    refresh_rates(now);
    if (hosted_.decision_rate <= 0) return;  // nobody watches decisions
    // The latest decision is kept and built into a frame no faster than the fastest client
    // takes them, so that at pace max the run thread builds tens, not thousands, a second.
    pending_.state = s;
    pending_.decision = d;
    pending_.activation.assign(activation.begin(), activation.end());
    pending_.time = world_.world->time();
    unpublished_decision_ = true;
    if (now - hosted_.last_decision_frame >= gate(hosted_.decision_rate)) publish_decision(now);
  }

  void on_tick(const agent::World&) override {
    const auto now = Clock::now();
    unpublished_tick_ = true;
    refresh_rates(now);
    // Built at twice the rate of the fastest client (at most 60 a second) and only when
    // someone watches; each client's own rate is applied by the server, the latest winning.
    if (hosted_.tick_rate > 0 && now - hosted_.last_tick_frame >= gate(hosted_.tick_rate)) {
      hosted_.last_tick_frame = now;
      publish_tick();
    }
    if (unpublished_decision_ && now - hosted_.last_decision_frame >= gate(hosted_.decision_rate)) publish_decision(now);
    if (realtime_) {
      const auto due = started_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(world_.world->time()));
      if (due > now) std::this_thread::sleep_until(due);
    }
  }

  [[nodiscard]] bool cancelled() const override { return hosted_.cancel.load(); }

  // The run's final tick and decision, if the gates held them back: at the end of a run at
  // pace max a watcher would otherwise be left with the robot short of where it stopped.
  void publish_final() {
    const auto id = hosted_.record.id;
    if (unpublished_tick_ && host_.frames_.wanted_rate(id, FrameKind::tick) > 0) publish_tick();
    if (unpublished_decision_ && host_.frames_.wanted_rate(id, FrameKind::decision) > 0) publish_decision(Clock::now());
  }

 private:
  static Clock::duration gate(double wanted_hz) {
    if (std::isinf(wanted_hz)) return Clock::duration::zero();  // a client takes every one
    const double hz = std::min(Subscription::k_max_hz, 2 * wanted_hz);
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / hz));
  }

  // What the clients want, asked of the sink at most 20 times a second.
  void refresh_rates(Clock::time_point now) {
    if (now - hosted_.rates_at < std::chrono::milliseconds(50)) return;
    hosted_.rates_at = now;
    hosted_.tick_rate = host_.frames_.wanted_rate(hosted_.record.id, FrameKind::tick);
    hosted_.decision_rate = host_.frames_.wanted_rate(hosted_.record.id, FrameKind::decision);
  }

  void publish_tick() {
    const auto id = hosted_.record.id;
    json frame = {{"type", "tick"}, {"agent_id", id}, {"episode", episode_}, {"time", world_.world->time()}};
    frame.update(world_.tick_fields());
    host_.publish(id, FrameKind::tick, frame);
    unpublished_tick_ = false;
  }

  void publish_decision(Clock::time_point now) {
    hosted_.last_decision_frame = now;
    unpublished_decision_ = false;
    const auto id = hosted_.record.id;
    const auto& net = hosted_.net->network();
    const auto& d = pending_.decision;
    json act = json::object();
    for (std::size_t x = 0; x < net.modules.size() && x < pending_.activation.size(); ++x)
      act[net.modules[x].name] = pending_.activation[x];
    host_.publish(id, FrameKind::decision,
                  {{"type", "decision"}, {"agent_id", id}, {"episode", episode_}, {"time", pending_.time},
                   {"state", state_json(net, pending_.state)}, {"activation", act}, {"module", net.modules[d.module].name},
                   {"explored", d.explored}, {"executable", d.executable},
                   {"threshold", d.threshold ? json(*d.threshold) : json(nullptr)}});
  }

  struct PendingDecision {
    agent::State state;
    agent::Decision decision;
    std::vector<double> activation;
    double time = 0;
  };

  AgentHost& host_;
  Hosted& hosted_;
  const RunWorld& world_;
  bool realtime_;
  std::int64_t episode_;
  Clock::time_point started_;
  bool unpublished_tick_ = false;      // a tick happened since the last tick frame
  bool unpublished_decision_ = false;  // pending_ is newer than the last decision frame
  PendingDecision pending_;
};

// ---- start-up and shutdown ----

AgentHost::AgentHost(storage::Store& store, Executor& executor, FrameSink& frames, Metrics& metrics)
    : store_(store), executor_(executor), frames_(frames), metrics_(metrics) {}

AgentHost::~AgentHost() { shutdown(); }

void AgentHost::start() {
  for (const auto& name : sim::builtin_network_names()) {
    if (!store_.network(name)) {
      auto net = agent::parse_network(sim::builtin_network_json(name));
      store_.put_network({name, agent::to_json(net.value()), true});
    }
  }
  for (const auto& name : sim::builtin_map_names()) {
    if (!store_.map(name)) store_.put_map({name, sim::to_json(*sim::builtin_map(name)), true});
  }
  store_.interrupt_unfinished_runs();
  for (auto& record : store_.agents()) {
    const auto id = record.id;
    auto hosted = build(std::move(record));
    if (!hosted.ok()) continue;
    hosted.value()->link = connect(id, hosted.value()->record.world);
    agents_[id] = std::move(hosted.value());
  }
}

std::shared_ptr<robot_bridge::RobotLink> AgentHost::connect(std::int64_t agent, const json& world) {
  if (!world.is_object() || world.value("kind", std::string()) != "robot") return nullptr;
  auto settings = robot_bridge::parse_robot_world(world, "world");
  if (!settings.ok()) return nullptr;  // stored documents were checked when they were stored
  robot_bridge::RobotLink::Handlers handlers;
  const auto url = settings.value().link.url;
  handlers.on_status = [this, agent, url](const robot_bridge::LinkStatus& st) {
    if (st.state == robot_bridge::LinkState::connected) metrics_.bridge_connect(agent);
    publish(agent, FrameKind::link,
            {{"type", "link"}, {"agent_id", agent}, {"url", url}, {"state", robot_bridge::to_string(st.state)},
             {"error", st.error}, {"connects", st.connects}, {"since", st.since}});
  };
  handlers.on_fault = [this, agent](std::string_view kind, const std::string&) { metrics_.bridge_fault(agent, kind); };
  handlers.log = [this, agent](std::string_view level, const std::string& line) {
    if (logger_) logger_(level, "agent " + std::to_string(agent) + ": " + line);
  };
  handlers.on_command_latency = [this](double seconds) { metrics_.bridge_latency(seconds); };
  return std::make_shared<robot_bridge::RobotLink>(std::move(settings).value().link, std::move(handlers));
}

void AgentHost::shutdown() {
  std::vector<std::shared_ptr<robot_bridge::RobotLink>> links;
  {
    std::unique_lock lock(mutex_);
    stopping_ = true;
    for (auto& [id, h] : agents_) {
      h->cancel = true;
      if (h->link) h->link->interrupt();
    }
    runs_done_.wait_for(lock, std::chrono::seconds(4), [&] { return active_runs_ == 0; });
    if (active_runs_ > 0) return;  // a run still holds its link; the destructor's call closes them
    for (auto& [id, h] : agents_) links.push_back(std::move(h->link));
  }
  links.clear();  // each robot gets a zero Twist and its link closes
}

// Builds the in-memory agent from its record: network with its parameters, learner, Q.
Expected<std::shared_ptr<AgentHost::Hosted>> AgentHost::build(storage::AgentRecord record) {
  auto doc = store_.network(record.network);
  if (!doc) return not_found("no network \"" + record.network + "\"");
  json network_doc = doc->document;
  const auto kind = agent::learner_kind_from_string(record.learner);
  if (!kind) return bad_request("learner", "unknown learner \"" + record.learner + "\"");
  // The learner's own defaults (the paper's, or san-rl-consistent's sound ones), then the overrides.
  agent::LearnerParams params = agent::default_params(*kind);
  for (const auto& [key, value] : record.params.items()) {
    if (const auto* f = learner_field(key)) {
      if (f->number) params.*(f->number) = value.get<double>();
      else params.*(f->flag) = value.get<bool>();
    } else {
      network_doc["params"][key] = value;
    }
  }
  if (auto e = agent::validate(params)) return bad_request("params." + e->path, e->message);
  auto net = agent::network_from_json(network_doc);
  if (!net.ok()) return bad_request(net.error().path, net.error().message);  // already params.<key>
  auto h = std::make_shared<Hosted>();
  h->kind = *kind;
  h->params = params;
  h->net = std::make_shared<const agent::SpreadingNetwork>(std::move(net).value());
  h->learner = agent::make_learner(h->kind, h->net, params, record.seed);
  const auto& network = h->net->network();
  std::vector<double> w = network.default_priorities();
  for (std::size_t g = 0; g < network.goals.size(); ++g)
    if (record.priorities.contains(network.goals[g].name)) w[g] = record.priorities[network.goals[g].name].get<double>();
  (void)h->learner->set_priorities(w);
  load_q(*h->learner, store_.q_values(record.id));
  h->record = std::move(record);
  return h;
}

std::shared_ptr<AgentHost::Hosted> AgentHost::find(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = agents_.find(id);
  return it == agents_.end() ? nullptr : it->second;
}

bool AgentHost::has_agent(std::int64_t id) { return find(id) != nullptr; }

void AgentHost::publish(std::int64_t agent, FrameKind kind, const json& frame, bool barrier) {
  // Stamped with the wall clock when it leaves the host, so clients can measure latency.
  json stamped = frame;
  stamped["wall_time"] = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  frames_.publish(agent, {kind, std::make_shared<const std::string>(stamped.dump()), nullptr, barrier});
}

json AgentHost::health() {
  std::lock_guard lock(mutex_);
  return {{"status", stopping_ ? "stopping" : "ok"}, {"agents", agents_.size()}, {"active_runs", active_runs_}};
}

// ---- networks and maps ----

namespace {
json entry(const storage::NamedDocument& d, const char* field) {
  return {{"name", d.name}, {"builtin", d.builtin}, {field, d.document}};
}
}  // namespace

json AgentHost::list_networks() {
  json items = json::array();
  for (const auto& d : store_.networks()) items.push_back(entry(d, "network"));
  return {{"items", items}};
}

Expected<json> AgentHost::get_network(const std::string& name) {
  auto d = store_.network(name);
  if (!d) return not_found("no network \"" + name + "\"");
  return entry(*d, "network");
}

Expected<json> AgentHost::create_network(const json& body) {
  auto net = agent::network_from_json(body);
  if (!net.ok()) return invalid(net.error().path, net.error().what());
  storage::NamedDocument doc{net.value().name, agent::to_json(net.value()), false};
  if (!store_.put_network(doc)) return conflict("a network \"" + doc.name + "\" exists", "name");
  return entry(doc, "network");
}

json AgentHost::list_maps() {
  json items = json::array();
  for (const auto& d : store_.maps()) items.push_back(entry(d, "map"));
  return {{"items", items}};
}

Expected<json> AgentHost::get_map(const std::string& name) {
  auto d = store_.map(name);
  if (!d) return not_found("no map \"" + name + "\"");
  return entry(*d, "map");
}

Expected<json> AgentHost::create_map(const json& body) {
  auto map = sim::map_from_json(body);
  if (!map.ok()) return invalid(map.error().path, map.error().what());
  storage::NamedDocument doc{map.value().name, sim::to_json(map.value()), false};
  if (!store_.put_map(doc)) return conflict("a map \"" + doc.name + "\" exists", "name");
  return entry(doc, "map");
}

// ---- agents ----

namespace {
json run_json(const storage::RunRecord& r) {
  return {{"id", r.id},         {"agent_id", r.agent_id},   {"mode", r.mode},     {"pace", r.pace},
          {"episodes", r.episodes}, {"completed", r.completed}, {"status", r.status}, {"error", r.error},
          {"created_at", r.created_at}, {"finished_at", r.finished_at}};
}
}  // namespace


json AgentHost::agent_json(const Hosted& h) {
  const auto& r = h.record;
  json params = r.params;
  put_learner_params(h.kind, h.params, params);
  const auto& p = h.net->network().params;
  params["pi"] = p.pi;
  params["theta"] = p.theta;
  params["phi"] = p.phi;
  params["zeta"] = p.zeta;
  params["delta"] = p.delta;
  params["omega"] = p.omega;
  params["theta_decay"] = p.theta_decay;
  const json run = h.run ? run_json(*h.run) : json(nullptr);
  const json link = h.link ? link_json(*h.link) : json(nullptr);
  return {{"id", r.id},         {"name", r.name},         {"network", r.network},       {"learner", r.learner},
          {"world", r.world},   {"params", params},       {"seed", r.seed},             {"priorities", r.priorities},
          {"episodes", r.episodes}, {"run", run},         {"link", link},               {"created_at", r.created_at}};
}

json AgentHost::list_agents() {
  std::lock_guard lock(mutex_);
  json items = json::array();
  for (const auto& [id, h] : agents_) items.push_back(agent_json(*h));
  return {{"items", items}};
}

Expected<json> AgentHost::create_agent(const json& body) {
  if (auto e = only_keys(body, {"name", "network", "learner", "world", "params", "seed", "priorities"}, "")) return *e;
  storage::AgentRecord r;
  if (!body.contains("network") || !body["network"].is_string()) return bad_request("network", "expected a network name");
  r.network = body["network"].get<std::string>();
  if (!store_.network(r.network)) return not_found("no network \"" + r.network + "\"", "network");
  const auto kind = body.contains("learner") && body["learner"].is_string()
                        ? agent::learner_kind_from_string(body["learner"].get<std::string>())
                        : std::nullopt;
  if (!kind)
    return bad_request("learner",
                       "expected \"san-rl-consistent\", \"san-rl\", \"san-rl-vector\" or \"q-learning\"");
  r.learner = body["learner"].get<std::string>();
  if (body.contains("name")) {
    if (!body["name"].is_string() || body["name"].get<std::string>().empty() || body["name"].get<std::string>().size() > 128)
      return bad_request("name", "expected a string of 1 to 128 characters");
    r.name = body["name"].get<std::string>();
  } else {
    r.name = r.network;
  }
  if (!body.contains("world")) return bad_request("world", "missing (for example {\"kind\":\"sim\",\"map\":\"paper\"})");
  r.params = json::object();
  if (body.contains("params")) {
    const auto& p = body["params"];
    if (!p.is_object()) return bad_request("params", "expected a JSON object");
    for (const auto& [key, value] : p.items()) {
      const auto* field = learner_field(key);
      bool san_key = false;
      for (const char* k : k_san_params) san_key = san_key || key == k;
      if (!field && !san_key) return bad_request("params." + key, "unknown field");
      if (field && !field->applies_to(*kind))
        return bad_request("params." + key, "not a parameter of " + r.learner);
      if (field && field->flag) {
        if (!value.is_boolean()) return bad_request("params." + key, "expected true or false");
        r.params[key] = value.get<bool>();
        continue;
      }
      if (!value.is_number()) return bad_request("params." + key, "expected a number");
      r.params[key] = value.get<double>();  // ranges: validate() in build, naming the field
    }
  }
  if (body.contains("seed")) {
    const auto& s = body["seed"];
    // SQLite stores signed 64-bit integers: seeds go up to 2^63 - 1.
    if (!s.is_number_integer() || (!s.is_number_unsigned() && s.get<std::int64_t>() < 0) ||
        (s.is_number_unsigned() && s.get<std::uint64_t>() > 0x7FFFFFFFFFFFFFFFULL))
      return bad_request("seed", "expected an integer from 0 to 9223372036854775807");
    r.seed = s.get<std::uint64_t>();
  } else {
    std::random_device rd;
    r.seed = ((std::uint64_t{rd()} << 32) | rd()) & 0x7FFFFFFFFFFFFFFFULL;
  }
  // Validate everything that depends on the network before anything is stored.
  auto probe = build([&] {
    auto copy = r;
    copy.priorities = json::object();
    return copy;
  }());
  if (!probe.ok()) return probe.error();
  // Stored whole, not as overrides: a later version's defaults do not change this agent.
  put_learner_params(*kind, probe.value()->params, r.params);
  const auto& network = probe.value()->net->network();
  auto world = world_spec(store_, body["world"], "world", network);
  if (!world.ok()) return world.error();
  r.world = world.value().document;
  auto binding = bind_spec(network, world.value());
  if (!binding.ok()) return invalid(join("world", ""), "network \"" + r.network + "\" cannot run in this world: " +
                                                           binding.error().what());
  std::vector<double> w = network.default_priorities();
  if (body.contains("priorities")) {
    if (!body["priorities"].is_object()) return bad_request("priorities", "expected a JSON object");
    if (auto e = apply_priorities(network, body["priorities"], "priorities.", w)) return *e;
  }
  r.priorities = priorities_json(network, w);
  auto stored = store_.create_agent(r);
  auto hosted = build(stored);
  if (!hosted.ok()) return hosted.error();
  hosted.value()->link = connect(stored.id, stored.world);
  std::lock_guard lock(mutex_);
  agents_[stored.id] = hosted.value();
  return agent_json(*hosted.value());
}

Expected<json> AgentHost::get_agent(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  std::lock_guard lock(mutex_);
  return agent_json(*h);
}

Expected<json> AgentHost::delete_agent(std::int64_t id) {
  std::shared_ptr<Hosted> gone;
  {
    std::lock_guard lock(mutex_);
    auto it = agents_.find(id);
    if (it == agents_.end()) return not_found("no agent " + std::to_string(id));
    if (it->second->run) return conflict("agent " + std::to_string(id) + " has an active run; cancel it first");
    store_.delete_agent(id);
    gone = std::move(it->second);
    agents_.erase(it);
  }
  gone.reset();  // a robot link stops the robot and closes, outside the lock
  frames_.end(id, "agent " + std::to_string(id) + " was deleted");
  return json(nullptr);
}

Expected<json> AgentHost::get_priorities(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  return priorities_json(h->net->network(), h->learner->priorities());
}

Expected<json> AgentHost::put_priorities(std::int64_t id, const json& body) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  if (!body.is_object()) return bad_request("", "expected a JSON object of goal priorities");
  const auto& network = h->net->network();
  auto w = h->learner->priorities();
  if (auto e = apply_priorities(network, body, "", w)) return *e;
  const auto priorities = priorities_json(network, w);
  {
    std::lock_guard lock(mutex_);  // one writer at a time: store, then swap in
    store_.set_priorities(id, priorities);
    (void)h->learner->set_priorities(w);
    h->record.priorities = priorities;
  }
  publish(id, FrameKind::priorities, {{"type", "priorities"}, {"agent_id", id}, {"priorities", priorities}});
  return priorities;
}

Expected<json> AgentHost::put_world(std::int64_t id, const json& body) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  auto world = world_spec(store_, body, "world", h->net->network());
  if (!world.ok()) return world.error();
  auto binding = bind_spec(h->net->network(), world.value());
  if (!binding.ok()) return invalid("world", binding.error().what());
  std::shared_ptr<robot_bridge::RobotLink> old_link;
  json out;
  {
    std::lock_guard lock(mutex_);
    if (h->run) return conflict("agent " + std::to_string(id) + " has an active run");
    store_.set_world(id, world.value().document);
    h->record.world = world.value().document;
    old_link = std::move(h->link);
  }
  old_link.reset();  // the old robot stops and its link closes before the new one opens
  auto link = connect(id, world.value().document);
  std::lock_guard lock(mutex_);
  h->link = std::move(link);
  return agent_json(*h);
}

// ---- runs ----


Expected<json> AgentHost::start_run(std::int64_t id, const json& body) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  if (auto e = only_keys(body, {"mode", "episodes", "pace"}, "")) return *e;
  storage::RunRecord run;
  run.agent_id = id;
  if (!body.contains("mode") || !body["mode"].is_string() ||
      (body["mode"] != "train" && body["mode"] != "test"))
    return bad_request("mode", "expected \"train\" or \"test\"");
  run.mode = body["mode"].get<std::string>();
  if (!body.contains("episodes") || !body["episodes"].is_number_integer() || body["episodes"].get<std::int64_t>() < 1 ||
      body["episodes"].get<std::int64_t>() > 100000)
    return bad_request("episodes", "expected an integer from 1 to 100000");
  run.episodes = body["episodes"].get<std::int64_t>();
  run.pace = "max";
  if (body.contains("pace")) {
    if (!body["pace"].is_string() || (body["pace"] != "max" && body["pace"] != "realtime"))
      return bad_request("pace", "expected \"max\" or \"realtime\"");
    run.pace = body["pace"].get<std::string>();
  }
  run.status = "queued";
  storage::RunRecord stored;
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return ApiError{503, "unavailable", "the daemon is shutting down", ""};
    if (h->run) return conflict("agent " + std::to_string(id) + " already has run " + std::to_string(h->run->id));
    stored = store_.create_run(run);
    h->run = stored;
    h->cancel = false;
    ++active_runs_;
  }
  publish(id, FrameKind::run, {{"type", "run"}, {"agent_id", id}, {"run", run_json(stored)}}, /*barrier=*/true);
  executor_.post([this, h, stored] { execute_run(h, stored); });
  return run_json(stored);
}

Expected<json> AgentHost::get_run(std::int64_t id, std::int64_t run) {
  if (!find(id)) return not_found("no agent " + std::to_string(id));
  auto r = store_.run(id, run);
  if (!r) return not_found("no run " + std::to_string(run) + " of agent " + std::to_string(id));
  return run_json(*r);
}

Expected<json> AgentHost::list_runs(std::int64_t id, std::int64_t offset, std::int64_t limit) {
  if (!find(id)) return not_found("no agent " + std::to_string(id));
  json items = json::array();
  for (const auto& r : store_.runs(id, offset, limit)) items.push_back(run_json(r));
  return json{{"total", store_.run_count(id)}, {"offset", offset}, {"limit", limit}, {"items", items}};
}

Expected<json> AgentHost::cancel_run(std::int64_t id, std::int64_t run) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  auto r = store_.run(id, run);
  if (!r) return not_found("no run " + std::to_string(run) + " of agent " + std::to_string(id));
  {
    std::lock_guard lock(mutex_);
    if (!h->run || h->run->id != run) return run_json(*r);  // finished already: nothing to do
    if (h->run->status != "queued") {
      h->cancel = true;
      if (h->link) h->link->interrupt();  // a robot run waiting on odometry notices at once
      return run_json(*r);
    }
    // Still waiting for a worker: cancelled at once, so the agent is free again now, not
    // when a worker gets to it (execute_run then finds it gone and does nothing).
    h->run.reset();
    h->cancel = false;
    --active_runs_;
  }
  store_.set_run_status(run, "cancelled");
  if (auto stored = store_.run(id, run)) r = stored;
  publish(id, FrameKind::run, {{"type", "run"}, {"agent_id", id}, {"run", run_json(*r)}}, /*barrier=*/true);
  runs_done_.notify_all();
  return run_json(*r);
}

void AgentHost::execute_run(std::shared_ptr<Hosted> h, storage::RunRecord run) {
  const auto id = run.agent_id;
  std::string status = "completed", error;
  try {
    json world_doc;
    std::shared_ptr<robot_bridge::RobotLink> link;
    {
      std::lock_guard lock(mutex_);
      if (!h->run || h->run->id != run.id) return;  // cancelled while queued
      world_doc = h->record.world;
      link = h->link;
      h->run->status = "running";
    }
    store_.set_run_status(run.id, "running");
    run.status = "running";
    publish(id, FrameKind::run, {{"type", "run"}, {"agent_id", id}, {"run", run_json(run)}}, /*barrier=*/true);
    auto spec = world_spec(store_, world_doc, "world", h->net->network());
    if (!spec.ok()) throw std::runtime_error(spec.error().message);
    if (spec.value().robot && !link) throw std::runtime_error("the agent's robot link is not open");
    RunWorld run_world = spec.value().robot      ? robot_run_world(*link, spec.value(), [h] { return h->cancel.load(); })
                         : spec.value().symbolic ? symbolic_run_world(*spec.value().symbolic)
                                                 : sim_run_world(spec.value().map);
    agent::World& world = *run_world.world;
    const auto binding = agent::WorldBinding::bind(h->net->network(), world).value();
    const auto mode = run.mode == "train" ? agent::EpisodeMode::train : agent::EpisodeMode::test;
    const auto& network = h->net->network();
    auto goal_names = std::make_shared<std::vector<std::string>>();
    for (const auto& g : network.goals) goal_names->push_back(g.name);
    auto last_progress = Clock::now() - std::chrono::seconds(1);
    h->rates_at = {};  // ask the stream afresh: a client may have joined just before this run
    for (std::int64_t k = 0; k < run.episodes; ++k) {
      if (h->cancel) break;
      std::int64_t index = 0;
      {
        std::lock_guard lock(mutex_);
        index = h->record.episodes;
      }
      RunObserver observer(*this, *h, run_world, run.pace == "realtime", index);
      const auto result = agent::run_episode(*h->learner, world, binding,
                                             agent::mix_seed(h->record.seed, static_cast<std::uint64_t>(index)), mode,
                                             &observer);
      if (result.cancelled) break;  // run_episode had the learner put back what it changed
      if (k + 1 == run.episodes) observer.publish_final();
      // The values the episode changed, by name (and goal), with their counts.
      const auto changed = touched_rows(*h->learner);
      storage::EpisodeRecord e;
      e.agent_id = id;
      e.index = index;
      e.run_id = run.id;
      e.mode = run.mode;
      e.reward = result.reward;
      e.components = json::object();
      for (std::size_t g = 0; g < network.goals.size(); ++g) e.components[network.goals[g].name] = result.components[g];
      e.outcome = result.outcome;
      e.duration = result.duration;
      e.priorities = priorities_json(network, h->learner->priorities());
      e.decisions = static_cast<std::int64_t>(result.decisions);
      e.wasted_decisions = static_cast<std::int64_t>(result.wasted_decisions);
      e.ticks = static_cast<std::int64_t>(result.ticks);
      const auto t0 = Clock::now();
      store_.record_episode(e, changed);
      metrics_.db_write(std::chrono::duration<double>(Clock::now() - t0).count());
      metrics_.episode(id, run.mode);
      ++run.completed;
      {
        std::lock_guard lock(mutex_);
        h->record.episodes = index + 1;
        if (h->run) h->run->completed = run.completed;
      }
      if (frames_.has_subscribers(id)) {
        auto summary = std::make_shared<api::EpisodeSummary>();
        summary->agent_id = id;
        summary->index = index;
        summary->run_id = run.id;
        summary->mode = run.mode;
        summary->outcome = e.outcome;
        summary->reward = e.reward;
        summary->duration = e.duration;
        summary->decisions = e.decisions;
        summary->wall_time = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
        summary->components = result.components;
        summary->priorities = h->learner->priorities();
        summary->component_names = goal_names;
        frames_.publish(id, {FrameKind::episode, nullptr, std::move(summary), false});
      }
      // Progress at most 10 times a second; status changes are always sent.
      if (Clock::now() - last_progress >= std::chrono::milliseconds(100) && frames_.has_subscribers(id)) {
        last_progress = Clock::now();
        publish(id, FrameKind::run, {{"type", "run"}, {"agent_id", id}, {"run", run_json(run)}});
      }
    }
    if (h->cancel) {
      std::lock_guard lock(mutex_);
      status = stopping_ ? "interrupted" : "cancelled";  // a shutdown interrupts; a user cancels
    }
  } catch (const std::exception& ex) {
    status = "failed";
    error = ex.what();
  }
  run.status = status;
  run.error = error;
  try {
    store_.set_run_status(run.id, status, error);
    if (auto stored = store_.run(id, run.id)) run = *stored;  // with the finished_at it got
  } catch (...) {  // the database is gone: the run shows as interrupted at the next start
  }
  {
    std::lock_guard lock(mutex_);
    h->run.reset();
    h->cancel = false;
    --active_runs_;
  }
  publish(id, FrameKind::run, {{"type", "run"}, {"agent_id", id}, {"run", run_json(run)}}, /*barrier=*/true);
  runs_done_.notify_all();
}

// ---- reading back ----

Expected<json> AgentHost::episodes(std::int64_t id, const std::optional<std::string>& mode, std::int64_t offset,
                                   std::int64_t limit) {
  if (!find(id)) return not_found("no agent " + std::to_string(id));
  json items = json::array();
  for (const auto& e : store_.episodes(id, mode, offset, limit)) {
    items.push_back({{"index", e.index},
                     {"run_id", e.run_id ? json(*e.run_id) : json(nullptr)},
                     {"mode", e.mode},
                     {"reward", e.reward},
                     {"components", e.components},
                     {"outcome", e.outcome},
                     {"duration", e.duration},
                     {"priorities", e.priorities},
                     {"decisions", e.decisions},
                     {"wasted_decisions", e.wasted_decisions},
                     {"ticks", e.ticks}});
  }
  return json{{"total", store_.episode_count(id, mode)}, {"offset", offset}, {"limit", limit}, {"items", items}};
}

Expected<json> AgentHost::q_table(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  json modules = json::array();
  for (const auto& m : h->net->network().modules) modules.push_back(m.name);
  json entries = json::array();
  // The stored table: always the one after the stored episodes, whatever a run is doing.
  // Rows come ordered by (state, module): each pair's values, its count, its moments.
  const auto rows = store_.q_values(id);
  const auto& network = h->net->network();
  const bool per_goal = h->learner->per_goal_values() && !network.goals.empty();
  const auto w = h->learner->priorities();
  for (std::size_t i = 0; i < rows.size();) {
    std::vector<double> values(std::max<std::size_t>(network.goals.size(), 1), 0.0);
    json by_goal = json::object();
    for (const auto& g : network.goals) by_goal[g.name] = 0.0;
    double value = 0, visits = 0;
    bool has_value = false;
    std::size_t k = i;
    for (; k < rows.size() && rows[k].state == rows[i].state && rows[k].module == rows[i].module; ++k) {
      const auto& r = rows[k];
      if (r.goal == k_visits_row) {
        visits = r.value;
      } else if (!per_goal && r.goal.empty()) {
        value = r.value;
        has_value = true;
      } else if (auto g = per_goal ? network.find_goal(r.goal) : std::nullopt) {
        values[*g] = r.value;
        by_goal[r.goal] = r.value;
        has_value = true;
      }
    }
    if (has_value) {
      json entry{{"state", json::parse(rows[i].state)},
                 {"module", rows[i].module},
                 {"value", per_goal ? agent::combine_reward(values, w) : value},
                 {"visits", visits}};
      if (per_goal) entry["values"] = by_goal;
      entries.push_back(std::move(entry));
    }
    i = k;
  }
  if (!per_goal) return json{{"learner", h->record.learner}, {"modules", modules}, {"entries", entries}};
  // Per-goal values: each goal's Q_g, and as `value` the Σ_g (p_g / Σp) Q_g under the
  // current priorities (what enters the activation, and what san-rl-consistent compares).
  json goals = json::array();
  for (const auto& g : network.goals) goals.push_back(g.name);
  return json{{"learner", h->record.learner}, {"modules", modules},           {"goals", goals},
              {"priorities", priorities_json(network, w)}, {"entries", entries}};
}

Expected<json> AgentHost::policy(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found("no agent " + std::to_string(id));
  const auto& network = h->net->network();
  // A learner of its own, from the stored Q-table and the current priorities, so reading
  // the policy never touches the learner a run is using.
  auto probe = agent::make_learner(h->kind, h->net, h->params, 0);
  load_q(*probe, store_.q_values(id));
  const auto w = h->learner->priorities();
  (void)probe->set_priorities(w);
  std::vector<agent::State> states;
  const auto n = network.conditions.size();
  if (n <= 10) {
    for (std::uint32_t bits = 0; bits < (1U << n); ++bits) {
      agent::State s(n);
      for (std::size_t c = 0; c < n; ++c) s.set(c, ((bits >> c) & 1U) != 0);
      states.push_back(s);
    }
  } else {  // too many states to list: the ones the agent has learned about
    for (const auto& table : probe->q_tables())
      for (const auto& [state, row] : table.rows())
        if (std::find(states.begin(), states.end(), state) == states.end()) states.push_back(state);
  }
  json items = json::array();
  for (const auto& s : states) {
    const auto choice = probe->greedy_choice(s);
    items.push_back({{"state", state_json(network, s)}, {"module", choice ? json(network.modules[*choice].name) : json(nullptr)}});
  }
  return json{{"priorities", priorities_json(network, w)}, {"policy", items}};
}

}  // namespace sanrl::api
