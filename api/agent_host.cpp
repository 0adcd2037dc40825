#include "api/agent_host.hpp"

#include <algorithm>
#include <chrono>
#include <random>
#include <sstream>

#include "agent/network.hpp"
#include "agent/random.hpp"
#include "agent/spread_trace.hpp"
#include "api/frames.hpp"
#include "api/hosted.hpp"
#include "api/requests.hpp"
#include "api/values.hpp"
#include "sim/map.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::api {
namespace {

using nlohmann::json;

// Every parameter of the learner, by name, into out (what an agent shows and stores).
void put_learner_params(agent::LearnerKind kind, const agent::LearnerParams& params, json& out) {
  for (const auto& f : agent::learner_param_fields()) {
    if (!f.applies_to(kind)) continue;
    if (f.number) out[f.name] = params.*(f.number);
    else if (f.flag) out[f.name] = params.*(f.flag);
    else out[f.name] = std::string(f.choice(params));
  }
}

// The most weights a linear agent may have (100 modules over 140 conditions have 987,100).
constexpr double k_max_linear_weights = 1e6;

json entry(const storage::NamedDocument& d, const char* field) {
  return {{"name", d.name}, {"builtin", d.builtin}, {field, d.document}};
}

std::string no_agent(std::int64_t id) { return "no agent " + std::to_string(id); }

}  // namespace

// ---- start-up and shutdown ----

AgentHost::AgentHost(storage::Store& store, Executor& executor, FrameSink& frames, Metrics& metrics,
                     const WorldKinds& worlds)
    : store_(store), executor_(executor), frames_(frames), metrics_(metrics), worlds_(worlds) {}

AgentHost::~AgentHost() {
  shutdown();
  // Even when a run outlived the shutdown's wait: the heartbeat and the listening end here.
  stop_cluster();
}

void AgentHost::start() {
  cluster_ = store_.cluster();
  for (const auto& name : sim::builtin_network_names()) {
    if (!store_.network(name)) {
      auto net = agent::parse_network(sim::builtin_network_json(name));
      store_.put_network({name, agent::to_json(net.value()), true});
    }
  }
  for (const auto& name : sim::builtin_map_names()) {
    if (!store_.map(name)) store_.put_map({name, sim::to_json(*sim::builtin_map(name)), true});
  }
  if (cluster_) {
    // Listening first, so that no change another replica makes from now on is missed; then
    // the runs a former process of this replica's name held are handed back, to be claimed
    // (and resumed) like any other whose lease ended. A runs of the others is not touched.
    cluster_->listen([this](const std::string& m) { on_cluster_message(m); }, [this] { resync(); });
    cluster_->release_own_runs();
  } else {
    store_.interrupt_unfinished_runs();
  }
  for (auto& record : store_.agents()) {
    const auto id = record.id;
    auto hosted = build(std::move(record));
    if (!hosted.ok()) continue;
    // Among replicas a robot's link is opened by the one running it, for the run.
    if (!cluster_) hosted.value()->link = connect(id, hosted.value()->record.world);
    std::lock_guard lock(mutex_);
    if (agents_.contains(id)) continue;  // a message of another replica hosted it already
    insert_by_id(by_id_, hosted.value());
    agents_[id] = std::move(hosted.value());
  }
  if (cluster_) {
    resync();  // the other replicas' runs
    cluster_thread_ = std::thread([this] { cluster_loop(); });
  }
}

std::shared_ptr<WorldLink> AgentHost::connect(std::int64_t agent, const json& world) {
  LinkHooks hooks;
  hooks.agent = agent;
  hooks.on_status = [this, agent](const json& status, bool connected) {
    if (connected) metrics_.bridge_connect(agent);
    publish(agent, FrameKind::link, link_frame(agent, status));
  };
  hooks.on_fault = [this, agent](std::string_view kind) { metrics_.bridge_fault(agent, kind); };
  hooks.log = [this, agent](std::string_view level, const std::string& line) {
    if (logger_) logger_(level, "agent " + std::to_string(agent) + ": " + line);
  };
  hooks.on_command_latency = [this](double seconds) { metrics_.bridge_latency(seconds); };
  return worlds_.connect(world, std::move(hooks));
}

void AgentHost::shutdown() {
  std::vector<std::shared_ptr<WorldLink>> links;
  {
    std::unique_lock lock(mutex_);
    stopping_ = true;
    for (auto& [id, h] : agents_) {
      h->cancel = true;
      if (h->link) h->link->interrupt();
    }
    cluster_wake_.notify_all();
    runs_done_.wait_for(lock, std::chrono::seconds(4), [&] { return active_runs_ == 0; });
    if (active_runs_ > 0) return;  // a run still holds its link; the destructor's call closes them
    for (auto& [id, h] : agents_) links.push_back(std::move(h->link));
  }
  stop_cluster();  // the runs are handed back (finish_run) by now
  links.clear();  // each robot gets a zero Twist and its link closes
}

void AgentHost::stop_cluster() {
  if (cluster_thread_.joinable()) cluster_thread_.join();  // it sees stopping_
  if (!cluster_) return;
  cluster_->stop_listening();
  if (relay_)
    for (const auto& [agent, r] : relayed_) relay_->stop(agent);
  relayed_.clear();
  if (std::exchange(left_, true)) return;
  try {
    cluster_->leave();
  } catch (const std::exception&) {  // the database is away: the entry ages out
  }
}

// Builds the in-memory agent from its record: network with its parameters, learner, Q.
Expected<std::shared_ptr<AgentHost::Hosted>> AgentHost::build(storage::AgentRecord record) {
  const auto kind = agent::learner_kind_from_string(record.learner);
  if (!kind) return bad_request("learner", "unknown learner \"" + record.learner + "\"");
  // The learner's own defaults (the paper's, or san-rl-consistent's sound ones), then the
  // overrides; the rest are the network's spreading parameters.
  agent::LearnerParams params = agent::default_params(*kind);
  json spreading = json::object();
  for (const auto& [key, value] : record.params.items()) {
    if (const auto* f = learner_param_field(key)) {
      if (f->number) params.*(f->number) = value.get<double>();
      else if (f->flag) params.*(f->flag) = value.get<bool>();
      else if (!value.is_string() || !f->set_choice(params, value.get<std::string>()))
        return bad_request("params." + std::string(f->name), std::string("expected ") + f->choices);
    } else {
      spreading[key] = value;
    }
  }
  if (auto e = agent::validate(params)) return bad_request("params." + e->path, e->message);
  auto net = compiled_network(record.network, spreading);
  if (!net.ok()) return net.error();
  if (params.values == agent::ValueKind::linear) {
    // A weight per feature, module and table: the features grow with the square of the
    // conditions, and each episode stores a touched module's every weight.
    const auto& n = net.value()->network();
    const double weights = static_cast<double>(agent::LinearValues::feature_count(n.conditions.size())) *
                           static_cast<double>(n.modules.size()) *
                           static_cast<double>(*kind == agent::LearnerKind::san_rl ? 1 : std::max<std::size_t>(n.goals.size(), 1));
    if (weights > k_max_linear_weights)
      return bad_request("params.values", "linear values on this network would take " + std::to_string(static_cast<long long>(weights)) +
                                              " weights, more than " + std::to_string(static_cast<long long>(k_max_linear_weights)) +
                                              " (fewer conditions, or values \"table\")");
  }
  auto h = std::make_shared<Hosted>();
  h->kind = *kind;
  h->params = params;
  h->net = std::move(net).value();
  h->learner = agent::make_learner(h->kind, h->net, params, record.seed);
  const auto& network = h->net->network();
  std::vector<double> w = network.default_priorities();
  for (std::size_t g = 0; g < network.goals.size(); ++g)
    if (record.priorities.contains(network.goals[g].name)) w[g] = record.priorities[network.goals[g].name].get<double>();
  (void)h->learner->set_priorities(w);
  load_values(*h->learner, store_.q_values(record.id));
  h->record = std::move(record);
  return h;
}

const AgentHost::json* AgentHost::network_document_locked(const std::string& name) {
  if (auto it = network_documents_.find(name); it != network_documents_.end()) return &it->second;
  auto doc = store_.network(name);
  if (!doc) return nullptr;
  return &network_documents_.emplace(name, std::move(doc->document)).first->second;
}

Expected<std::shared_ptr<const agent::SpreadingNetwork>> AgentHost::compiled_network(const std::string& name,
                                                                                    const json& spreading) {
  const auto key = name + '\n' + spreading.dump();
  std::lock_guard lock(networks_mutex_);
  if (auto it = compiled_.find(key); it != compiled_.end())
    if (auto shared = it->second.lock()) return shared;
  auto doc = network_document_locked(name);
  if (!doc) return not_found("no network \"" + name + "\"");
  json document = *doc;
  for (const auto& [k, value] : spreading.items()) document["params"][k] = value;
  // A miss compiles; drop the networks no agent holds any more, so the map stays as small as
  // the parameter sets in use.
  std::erase_if(compiled_, [](const auto& entry) { return entry.second.expired(); });
  auto& slot = compiled_[key];
  auto net = agent::network_from_json(document);
  if (!net.ok()) {
    compiled_.erase(key);
    return bad_request(net.error().path, net.error().message);  // already params.<key>
  }
  auto shared = std::make_shared<const agent::SpreadingNetwork>(std::move(net).value());
  slot = shared;
  return shared;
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

AgentHost::json AgentHost::health() {
  // Asked of the database outside the host's lock (it may take a connect timeout).
  const bool reachable = !cluster_ || cluster_->reachable();
  std::lock_guard lock(mutex_);
  json h = {{"status", stopping_ ? "stopping" : "ok"}, {"agents", agents_.size()}, {"active_runs", active_runs_},
            {"database", reachable ? "ok" : "unreachable"}};
  if (cluster_) h["replica"] = cluster_->replica();
  return h;
}

// ---- networks and maps ----

AgentHost::json AgentHost::list_networks() {
  json items = json::array();
  for (const auto& d : store_.networks()) items.push_back(entry(d, "network"));
  return {{"items", items}};
}

Expected<AgentHost::json> AgentHost::get_network(const std::string& name) {
  auto d = store_.network(name);
  if (!d) return not_found("no network \"" + name + "\"");
  return entry(*d, "network");
}

namespace {
// The designer's bounds: the values in one spread answer (a cycle holds one per module), and
// the time a policy at rest may take.
constexpr std::size_t k_max_spread_values = 1'000'000;
constexpr auto k_policy_budget = std::chrono::seconds(5);

// The routes beside /v1/networks/{name}: no network may take their names.
constexpr std::string_view k_reserved_network_names[] = {"validate", "spread", "policy"};

// A network document as POST /v1/networks checks it; an error's path is under prefix
// ("network." for a document inside a request). `stored`: it is to be stored (or checked as
// such), so the routes' names are refused too; a document only spread is not.
Expected<agent::Network> checked_network(const nlohmann::json& document, const std::string& prefix = "",
                                         bool stored = true) {
  const auto at = [&](const std::string& path) {
    if (prefix.empty()) return path;
    return path.empty() ? prefix.substr(0, prefix.size() - 1) : prefix + path;
  };
  auto net = agent::network_from_json(document);
  if (!net.ok()) {
    const agent::Error e{at(net.error().path), net.error().message};
    return invalid(e.path, e.what());
  }
  for (const auto reserved : k_reserved_network_names)
    if (stored && net.value().name == reserved) {
      const agent::Error e{at("name"), "\"" + std::string(reserved) + "\" is reserved (POST /v1/networks/" +
                                           std::string(reserved) + "); choose another name"};
      return invalid(e.path, e.what());
    }
  return std::move(net).value();
}
}  // namespace

void AgentHost::forget_network(const std::string& name, const json* unless_cached_is) {
  std::lock_guard lock(networks_mutex_);
  auto it = network_documents_.find(name);
  if (unless_cached_is && (it == network_documents_.end() || it->second == *unless_cached_is)) return;
  if (it != network_documents_.end()) network_documents_.erase(it);
  const auto prefix = name + '\n';
  std::erase_if(compiled_, [&](const auto& entry) { return entry.first.starts_with(prefix); });
}

Expected<agent::Network> AgentHost::network_of(const json& ref) {
  if (ref.is_object()) return checked_network(ref, "network.", false);
  const auto name = ref.get<std::string>();
  auto d = store_.network(name);
  if (!d) return not_found("no network \"" + name + "\"", "network");
  auto net = agent::network_from_json(d->document);
  if (!net.ok()) return invalid("network", net.error().what());  // stored documents were checked
  return std::move(net).value();
}

Expected<AgentHost::json> AgentHost::validate_network(const json& body) {
  auto net = checked_network(body);
  if (!net.ok()) return net.error();
  // With the network as it would be stored (its lists completed, every parameter written
  // out), so that a designer draws the links the daemon will use.
  return json{{"valid", true}, {"network", agent::to_json(net.value())}};
}

Expected<AgentHost::json> AgentHost::replace_network(const std::string& name, const json& body) {
  auto net = checked_network(body);
  if (!net.ok()) return net.error();
  if (net.value().name != name) {
    // What the path names is answered for first: a network that is not there, or built in.
    const auto there = store_.network(name);
    if (!there) return not_found("no network \"" + name + "\" (create it with POST /v1/networks)");
    if (there->builtin) return conflict("\"" + name + "\" is built in: save a copy under another name", "name");
    return invalid("name", "name: \"" + net.value().name + "\" is not the network's name in the path (\"" + name + "\")");
  }
  storage::NamedDocument doc{name, agent::to_json(net.value()), false};
  using Outcome = storage::Store::Replaced::Outcome;
  const auto replaced = store_.replace_network(doc);
  switch (replaced.outcome) {
    case Outcome::missing: return not_found("no network \"" + name + "\" (create it with POST /v1/networks)");
    case Outcome::builtin: return conflict("\"" + name + "\" is built in: save a copy under another name", "name");
    case Outcome::in_use:
      return conflict("agent " + std::to_string(replaced.agent) + " uses network \"" + name +
                          "\": delete its agents first, or save a copy under another name",
                      "name");
    case Outcome::replaced: break;
  }
  forget_network(name);
  return entry(doc, "network");
}

Expected<std::string> AgentHost::spread(const json& body) {
  auto request = parse_spread(body);
  if (!request.ok()) return request.error();
  auto& r = request.value();
  auto network = network_of(r.network);
  if (!network.ok()) return network.error();
  const auto& net = network.value();
  // The answer is held whole before it is sent: its size is bounded (about 25 bytes a value).
  if (static_cast<double>(r.cycles) * static_cast<double>(net.modules.size()) > k_max_spread_values)
    return bad_request("cycles", "at most " + std::to_string(k_max_spread_values) +
                                     " activations in one answer: this network has " + std::to_string(net.modules.size()) +
                                     " modules, so at most " +
                                     std::to_string(std::max<std::size_t>(1, k_max_spread_values / net.modules.size())) +
                                     " cycles");
  // The literals one at a time and then together, so that an error names the first item that
  // makes it (a condition given twice, or both ways, is only seen together). Truths ("C=0.7")
  // take the truth-valued spreading, as in the CLI.
  const bool truths = std::any_of(r.state.begin(), r.state.end(),
                                  [](const std::string& l) { return l.find('=') != std::string::npos; });
  std::string text;
  agent::SpreadQuery query;
  for (std::size_t i = 0; i < r.state.size(); ++i) {
    text += (i ? "," : "") + r.state[i];
    if (truths) {
      auto parsed = agent::parse_truths(net, text);
      if (!parsed.ok()) return bad_request("state[" + std::to_string(i) + "]", parsed.error().message);
      if (i + 1 == r.state.size()) query.truths = std::move(parsed).value();
    } else {
      auto parsed = agent::parse_state(net, text);
      if (!parsed.ok()) return bad_request("state[" + std::to_string(i) + "]", parsed.error().message);
      if (i + 1 == r.state.size()) query.state = std::move(parsed).value();
    }
  }
  if (r.state.empty()) query.state = agent::State(net.conditions.size());
  query.priorities = net.default_priorities();
  if (auto e = apply_priorities(net, r.priorities, "priorities.", query.priorities)) return *e;
  query.cycles = r.cycles;
  query.seed = r.seed;
  std::ostringstream out;
  const bool whole = agent::write_spread(out, std::make_shared<const agent::SpreadingNetwork>(net), query, [this] {
    std::lock_guard lock(mutex_);
    return stopping_;
  });
  if (!whole) return unavailable("the daemon is shutting down");
  return std::move(out).str();
}

Expected<AgentHost::json> AgentHost::network_policy(const json& body) {
  auto request = parse_network_policy(body);
  if (!request.ok()) return request.error();
  auto network = network_of(request.value().network);
  if (!network.ok()) return network.error();
  auto shared = std::make_shared<const agent::SpreadingNetwork>(std::move(network).value());
  const auto& net = shared->network();
  auto priorities = net.default_priorities();
  if (auto e = apply_priorities(net, request.value().priorities, "priorities.", priorities)) return *e;
  agent::ActionSelector selector(shared);
  agent::Rng rng(request.value().seed);
  const auto n = net.conditions.size();
  constexpr std::size_t k_listed = 1024;
  const std::size_t all = n >= 10 ? k_listed : std::size_t{1} << n;
  auto names = [&](const auto& modules) {
    json out = json::array();
    for (const auto x : modules) out.push_back(net.modules[x].name);
    return out;
  };
  // Each state is a decision of up to 1,000 cycles: a large network's list ends at the time
  // budget, and a shutdown does not wait for it.
  const auto deadline = std::chrono::steady_clock::now() + k_policy_budget;
  json items = json::array();
  for (std::size_t bits = 0; bits < all; ++bits) {
    if (std::chrono::steady_clock::now() > deadline) break;
    {
      std::lock_guard lock(mutex_);
      if (stopping_) return unavailable("the daemon is shutting down");
    }
    // The states in binary order of the conditions as listed: the first condition is the lowest bit.
    agent::State s(n);
    for (std::size_t c = 0; c < n && c < 64; ++c) s.set(c, ((bits >> c) & 1U) != 0);
    const auto choice = agent::choose_at_rest(selector, s, priorities, rng);
    items.push_back({{"state", state_json(net, s)},
                     {"selected", choice.module ? json(net.modules[*choice.module].name) : json(nullptr)},
                     {"cycles", choice.cycles},
                     {"executable", names(choice.executable)}});
  }
  // complete: every one of the 2^n states is listed (so not past ten conditions, nor when the
  // budget ran out).
  const bool complete = n <= 10 && items.size() == (std::size_t{1} << n);
  return json{{"network", net.name},
              {"priorities", priorities_json(net, priorities)},
              {"conditions", net.conditions},
              {"complete", complete},
              {"cycle_bound", agent::ActionSelector::k_max_cycles},
              {"policy", items}};
}

Expected<AgentHost::json> AgentHost::create_network(const json& body) {
  auto net = checked_network(body);
  if (!net.ok()) return net.error();
  storage::NamedDocument doc{net.value().name, agent::to_json(net.value()), false};
  if (!store_.put_network(doc)) return conflict("a network \"" + doc.name + "\" exists", "name");
  return entry(doc, "network");
}

AgentHost::json AgentHost::list_maps() {
  json items = json::array();
  for (const auto& d : store_.maps()) items.push_back(entry(d, "map"));
  return {{"items", items}};
}

Expected<AgentHost::json> AgentHost::get_map(const std::string& name) {
  auto d = store_.map(name);
  if (!d) return not_found("no map \"" + name + "\"");
  return entry(*d, "map");
}

Expected<AgentHost::json> AgentHost::create_map(const json& body) {
  auto map = sim::map_from_json(body);
  if (!map.ok()) return invalid(map.error().path, map.error().what());
  storage::NamedDocument doc{map.value().name, sim::to_json(map.value()), false};
  if (!store_.put_map(doc)) return conflict("a map \"" + doc.name + "\" exists", "name");
  return entry(doc, "map");
}

// ---- agents ----

AgentHost::json AgentHost::agent_json(const Hosted& h) {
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
  params["executability"] = p.executability;
  params["truth_step"] = p.truth_step;
  params["decision_period"] = p.decision_period;
  const json run = h.run ? run_json(*h.run) : json(nullptr);
  const json link = h.link ? h.link->status() : json(nullptr);
  return {{"id", r.id},         {"name", r.name},         {"network", r.network},       {"learner", r.learner},
          {"world", r.world},   {"params", params},       {"seed", r.seed},             {"priorities", r.priorities},
          {"episodes", r.episodes}, {"run", run},         {"link", link},               {"created_at", r.created_at}};
}

std::shared_ptr<const std::string> AgentHost::agent_text(Hosted& h) {
  Hosted::Shown now{h.revision, h.record.episodes, h.run ? h.run->id : 0, h.run ? h.run->completed : 0,
                    h.run ? static_cast<int>(h.run->status) : -1};
  // A robot agent's link status changes on the link's own thread: never cached.
  if (h.text && !h.link && h.shown == now) return h.text;
  auto text = std::make_shared<const std::string>(agent_json(h).dump(-1, ' ', false, json::error_handler_t::replace));
  if (!h.link) {
    h.text = text;
    h.shown = now;
  }
  return text;
}

std::string AgentHost::list_agents(std::int64_t offset, std::int64_t limit) {
  std::vector<std::shared_ptr<const std::string>> page;
  std::size_t total = 0;
  {
    std::lock_guard lock(mutex_);
    total = by_id_.size();
    const auto first = static_cast<std::size_t>(std::min<std::int64_t>(offset, static_cast<std::int64_t>(total)));
    const auto last = std::min(total, first + static_cast<std::size_t>(limit));
    page.reserve(last - first);
    for (auto i = first; i < last; ++i) page.push_back(agent_text(*by_id_[i]));
  }
  // The answer is assembled from the agents' own texts outside the lock.
  std::string out = "{\"total\":" + std::to_string(total) + ",\"offset\":" + std::to_string(offset) +
                    ",\"limit\":" + std::to_string(limit) + ",\"items\":[";
  std::size_t size = out.size() + 2;
  for (const auto& t : page) size += t->size() + 1;
  out.reserve(size);
  for (std::size_t i = 0; i < page.size(); ++i) {
    if (i) out += ',';
    out += *page[i];
  }
  out += "]}";
  return out;
}

Expected<AgentHost::json> AgentHost::create_agent(const json& body) {
  auto request = parse_create_agent(body);
  if (!request.ok()) return request.error();
  auto& req = request.value();
  auto stored_network = store_.network(req.network);
  if (!stored_network) return not_found("no network \"" + req.network + "\"", "network");
  // The agent is checked against the network as stored now, and created only if it is still
  // stored so (a PUT of the network may fall between the two).
  forget_network(req.network, &stored_network->document);
  storage::AgentRecord r;
  r.network = req.network;
  r.network_document = stored_network->document;
  r.learner = std::string(agent::to_string(req.learner));
  r.name = req.name.value_or(req.network);
  r.params = req.params;
  if (req.seed) {
    r.seed = *req.seed;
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
  put_learner_params(req.learner, probe.value()->params, r.params);
  const auto& network = probe.value()->net->network();
  auto world = worlds_.resolve(req.world, "world", network, store_);
  if (!world.ok()) return world.error();
  r.world = world.value()->document();
  auto binding = world.value()->bind(network);
  if (!binding.ok())
    return invalid("world", "network \"" + r.network + "\" cannot run in this world: " + binding.error().what());
  std::vector<double> w = network.default_priorities();
  if (auto e = apply_priorities(network, req.priorities, "priorities.", w)) return *e;
  r.priorities = priorities_json(network, w);
  storage::AgentRecord stored;
  try {
    stored = store_.create_agent(r);
  } catch (const storage::NetworkChanged& e) {
    forget_network(r.network);
    return conflict(std::string(e.what()) + ": try again", "network");
  }
  auto hosted = build(stored);
  if (!hosted.ok()) return hosted.error();
  if (!cluster_) hosted.value()->link = connect(stored.id, stored.world);
  std::lock_guard lock(mutex_);
  if (auto it = agents_.find(stored.id); it != agents_.end()) return agent_json(*it->second);  // heard of already
  agents_[stored.id] = hosted.value();
  insert_by_id(by_id_, hosted.value());
  return agent_json(*hosted.value());
}

Expected<std::shared_ptr<const std::string>> AgentHost::get_agent(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto it = agents_.find(id);
  if (it == agents_.end()) return not_found(no_agent(id));
  return agent_text(*it->second);
}

Expected<AgentHost::json> AgentHost::delete_agent(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  std::shared_ptr<WorldLink> link;
  {
    std::lock_guard change(h->changes);
    std::lock_guard lock(mutex_);
    auto it = agents_.find(id);
    if (h->deleted || it == agents_.end() || it->second != h) return not_found(no_agent(id));
    if (h->run && !h->remote) return conflict("agent " + std::to_string(id) + " has an active run; cancel it first");
    try {
      store_.delete_agent(id);  // refused while a run is unfinished, wherever it executes
    } catch (const storage::RunConflict&) {
      return conflict("agent " + std::to_string(id) + " has an active run; cancel it first");
    }
    h->deleted = true;
    link = std::move(h->link);
    agents_.erase(it);
    auto at = std::lower_bound(by_id_.begin(), by_id_.end(), id, [](const auto& a, std::int64_t v) { return a->record.id < v; });
    if (at != by_id_.end() && *at == h) by_id_.erase(at);
  }
  link.reset();  // a robot link stops the robot and closes, outside the locks
  frames_.end(id, "agent " + std::to_string(id) + " was deleted");
  return json(nullptr);
}

Expected<AgentHost::json> AgentHost::get_priorities(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  return priorities_json(h->net->network(), h->learner->priorities());
}

Expected<AgentHost::json> AgentHost::put_priorities(std::int64_t id, const json& body) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  // The whole change under the agent's change lock: two changes of different goals both
  // hold, and their frames go out in the order they were made.
  std::lock_guard change(h->changes);
  if (h->deleted) return not_found(no_agent(id));
  const auto& network = h->net->network();
  auto w = h->learner->priorities();
  if (auto e = apply_priorities(network, body, "", w)) return *e;
  // Only the goals this change names are merged into the stored ones: another replica may
  // have changed the others a moment ago, and both changes hold.
  json changed = json::object();
  for (std::size_t g = 0; g < network.goals.size(); ++g)
    if (body.contains(network.goals[g].name)) changed[network.goals[g].name] = w[g];
  // Store, then swap in. The commit runs under the change lock only (it orders this agent's
  // changes): the host's lock, which every read takes, is not held through a commit.
  const auto stored = store_.set_priorities(id, changed);
  (void)apply_priorities(network, stored.priorities, "", w);
  const auto priorities = priorities_json(network, w);
  {
    std::lock_guard lock(mutex_);
    (void)h->learner->set_priorities(w);
    h->record.priorities = priorities;
    h->record.revision = std::max(h->record.revision, stored.revision);
    ++h->revision;
  }
  publish(id, FrameKind::priorities, priorities_frame(id, priorities));
  return priorities;
}

Expected<AgentHost::json> AgentHost::put_world(std::int64_t id, const json& body) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  // One world change at a time: the stored world and the open link are always the same one.
  std::lock_guard change(h->changes);
  if (h->deleted) return not_found(no_agent(id));
  auto world = worlds_.resolve(body, "world", h->net->network(), store_);
  if (!world.ok()) return world.error();
  auto binding = world.value()->bind(h->net->network());
  if (!binding.ok()) return invalid("world", binding.error().what());
  const json document = world.value()->document();
  std::shared_ptr<WorldLink> old_link;
  {
    std::lock_guard lock(mutex_);
    if (h->run) return conflict("agent " + std::to_string(id) + " has an active run");
    h->record.revision = std::max(h->record.revision, store_.set_world(id, document));
    h->record.world = document;
    ++h->revision;
    old_link = std::move(h->link);
  }
  old_link.reset();  // the old robot stops and its link closes before the new one opens
  auto link = cluster_ ? nullptr : connect(id, document);
  std::lock_guard lock(mutex_);
  h->link = std::move(link);
  ++h->revision;
  return agent_json(*h);
}

// ---- runs (the run itself: agent_host_run.cpp) ----

Expected<AgentHost::json> AgentHost::start_run(std::int64_t id, const json& body) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  auto request = parse_start_run(body);
  if (!request.ok()) return request.error();
  storage::RunRecord run;
  run.agent_id = id;
  run.mode = request.value().mode;
  run.episodes = request.value().episodes;
  run.pace = request.value().pace;
  run.status = storage::RunStatus::queued;
  storage::RunRecord stored;
  {
    // After a world change in progress, not inside it: put_world opens the new link outside
    // the host's lock, and a run started then would find none.
    std::lock_guard change(h->changes);
    std::lock_guard lock(mutex_);
    if (stopping_) return unavailable("the daemon is shutting down");
    if (auto it = agents_.find(id); it == agents_.end() || it->second != h) return not_found(no_agent(id));
    // A run of another replica may have ended a moment ago (its message not here yet): the
    // database, which holds one unfinished run per agent, decides.
    if (h->run && !h->remote)
      return conflict("agent " + std::to_string(id) + " already has run " + std::to_string(h->run->id));
    try {
      stored = store_.create_run(run);
    } catch (const storage::RunConflict&) {  // started a moment ago through another replica
      return conflict("agent " + std::to_string(id) + " already has an unfinished run" +
                      (h->run ? " (run " + std::to_string(h->run->id) + ")" : std::string()));
    } catch (const storage::NoSuchAgent&) {  // deleted a moment ago through another replica
      return not_found(no_agent(id));
    }
    h->remote = false;
    h->run = stored;
    h->cancel = false;
    ++active_runs_;
  }
  publish(id, FrameKind::run, run_frame(id, stored), /*barrier=*/true);
  executor_.post([this, h, stored] { execute_run(h, stored); });
  return run_json(stored);
}

Expected<AgentHost::json> AgentHost::get_run(std::int64_t id, std::int64_t run) {
  if (!find(id)) return not_found(no_agent(id));
  auto r = store_.run(id, run);
  if (!r) return not_found("no run " + std::to_string(run) + " of agent " + std::to_string(id));
  return run_json(*r);
}

Expected<AgentHost::json> AgentHost::list_runs(std::int64_t id, std::int64_t offset, std::int64_t limit) {
  if (!find(id)) return not_found(no_agent(id));
  json items = json::array();
  for (const auto& r : store_.runs(id, offset, limit)) items.push_back(run_json(r));
  return json{{"total", store_.run_count(id)}, {"offset", offset}, {"limit", limit}, {"items", items}};
}

Expected<AgentHost::json> AgentHost::cancel_run(std::int64_t id, std::int64_t run) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  auto r = store_.run(id, run);
  if (!r) return not_found("no run " + std::to_string(run) + " of agent " + std::to_string(id));
  {
    std::unique_lock lock(mutex_);
    if (!h->run || h->run->id != run || h->remote) {
      // Another replica's run: it is asked to cancel it (or whichever claims it next).
      if (cluster_ && !storage::is_final(r->status)) {
        lock.unlock();
        store_.request_cancel(run);
      }
      return run_json(*r);  // finished already: nothing to do
    }
    if (h->run->status != storage::RunStatus::queued) {
      h->cancel = true;
      if (h->link) h->link->interrupt();  // a robot run waiting on odometry notices at once
      lock.unlock();
      // Among replicas, kept in the database too: if this replica stops before the run ends,
      // the one claiming it finishes it as cancelled rather than resuming it.
      if (cluster_) store_.request_cancel(run);
      return run_json(*r);
    }
    // Still waiting for a worker: cancelled at once, so the agent is free again now, not
    // when a worker gets to it (execute_run then finds it gone and does nothing).
    h->run.reset();
    h->cancel = false;
    --active_runs_;
  }
  store_.set_run_status(run, storage::RunStatus::cancelled);
  if (auto stored = store_.run(id, run)) r = stored;
  publish(id, FrameKind::run, run_frame(id, *r), /*barrier=*/true);
  runs_done_.notify_all();
  return run_json(*r);
}

// ---- reading back ----

Expected<AgentHost::json> AgentHost::episodes(std::int64_t id, std::optional<storage::RunMode> mode,
                                              std::int64_t offset, std::int64_t limit) {
  if (!find(id)) return not_found(no_agent(id));
  json items = json::array();
  for (const auto& e : store_.episodes(id, mode, offset, limit)) {
    items.push_back({{"index", e.index},
                     {"run_id", e.run_id ? json(*e.run_id) : json(nullptr)},
                     {"mode", storage::to_string(e.mode)},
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

Expected<AgentHost::json> AgentHost::q_table(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  // The stored table: always the one after the stored episodes, whatever a run is doing.
  return q_table_json(h->record.learner, *h->learner, store_.q_values(id));
}

Expected<AgentHost::json> AgentHost::policy(std::int64_t id) {
  auto h = find(id);
  if (!h) return not_found(no_agent(id));
  // A learner of its own, from the stored Q-table and the current priorities, so reading
  // the policy never touches the learner a run is using.
  auto probe = agent::make_learner(h->kind, h->net, h->params, 0);
  load_values(*probe, store_.q_values(id));
  (void)probe->set_priorities(h->learner->priorities());
  // Asked between states: a shutdown does not wait for a large network's every state.
  auto policy = policy_json(*probe, [this] {
    std::lock_guard lock(mutex_);
    return stopping_;
  });
  if (!policy) return unavailable("the daemon is shutting down");
  return std::move(*policy);
}

}  // namespace sanrl::api
