#include "experiments/continuous.hpp"

#include <array>
#include <memory>
#include <string_view>
#include <utility>
#include <stdexcept>

#include "agent/agent.hpp"
#include "agent/random.hpp"
#include "experiments/learning_curve.hpp"
#include "experiments/parallel.hpp"
#include "experiments/study.hpp"
#include "sim/navigation_world.hpp"
#include "sim/policies.hpp"

namespace sanrl::experiments {
namespace {

// Seed streams of their own, apart from the paper's experiments' and the study's.
constexpr std::uint64_t k_train_stream = 31, k_test_stream = 32;

// Hide when the enemy is in sight and `also` holds too (discretised: its truth at least 1/2),
// else GoToTarget: what sensing it buys on a map, with nothing learnt.
class HideWhen final : public agent::ScriptedPolicy {
 public:
  HideWhen(std::shared_ptr<const agent::SpreadingNetwork> net, std::string_view also) : ScriptedPolicy(net) {
    const auto& n = network();
    const auto go = n.find_module("GoToTarget"), hide = n.find_module("Hide");
    const auto enemy = n.find_condition("Enemy"), condition = n.find_condition(also);
    if (!go || !hide || !enemy || !condition) throw std::invalid_argument("hide-when: not the navigation-continuous network");
    go_ = *go, hide_ = *hide, enemy_ = *enemy, also_ = *condition;
  }
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const agent::State& s) const override {
    if (s.condition(enemy_) && s.condition(also_) && network().executable(hide_, s)) return hide_;
    if (network().executable(go_, s)) return go_;
    return std::nullopt;
  }

 private:
  std::size_t go_ = 0, hide_ = 0, enemy_ = 0, also_ = 0;
};

// The scripted ones and the condition each adds to Enemy.
const std::vector<std::pair<std::string, std::string>>& scripted() {
  static const std::vector<std::pair<std::string, std::string>> list{{"hide-when-near", "EnemyNear"},
                                                                     {"hide-when-hurt", "HealthLow"}};
  return list;
}

struct Entrant {
  std::string name, network, color;
  agent::ValueKind values;
};

std::vector<Entrant> entrants() {
  return {{"san-rl (boolean)", "navigation", "#1f77b4", agent::ValueKind::table},
          {"san-rl (continuous, table)", "navigation-continuous", "#2ca02c", agent::ValueKind::table},
          {"san-rl (continuous, linear)", "navigation-continuous", "#d62728", agent::ValueKind::linear}};
}

std::shared_ptr<const agent::SpreadingNetwork> builtin_net(const std::string& name, const ReproduceOptions& o) {
  auto network = agent::parse_network(sim::builtin_network_json(name));
  if (!network) throw std::logic_error(network.error().what());
  if (o.omega) network.value().params.omega = *o.omega;
  return std::make_shared<const agent::SpreadingNetwork>(network.value());
}

ContinuousMapResult run_map(const sim::Map& map, const ReproduceOptions& o) {
  const auto boolean = builtin_net("navigation", o), continuous = builtin_net("navigation-continuous", o);
  const WorldFactory make_world = [map]() -> std::unique_ptr<agent::World> {
    return std::make_unique<sim::NavigationWorld>(map);
  };
  const auto probe = make_world();
  auto bind = [&](const agent::SpreadingNetwork& net) {
    auto b = agent::WorldBinding::bind(net.network(), *probe);
    if (!b.ok()) throw std::invalid_argument(b.error().what());
    return b.value();
  };
  const auto bind_boolean = bind(*boolean), bind_continuous = bind(*continuous);
  const auto w = boolean->network().default_priorities();
  const auto test_seed = [&](std::size_t r) { return agent::mix_seed(agent::mix_seed(o.seed, k_test_stream), r); };

  ContinuousMapResult result;
  result.map = map.name;
  // The fixed policies and the scripted continuous ones on each run's test episodes.
  struct Fixed {
    std::vector<double> fixed, scripted;
  };
  struct Bench {
    std::unique_ptr<agent::World> world;
    std::vector<std::unique_ptr<agent::Policy>> fixed, scripted;
  };
  const std::array kinds{sim::FixedPolicyKind::always_go, sim::FixedPolicyKind::hide_when_enemy};
  for (const auto kind : kinds) result.fixed_names.emplace_back(sim::to_string(kind));
  const auto fixed_runs = parallel_map<Fixed>(
      o.runs, o.threads,
      [&] {
        Bench b{make_world(), {}, {}};
        for (const auto kind : kinds) b.fixed.push_back(std::make_unique<sim::FixedPolicy>(boolean, kind));
        for (const auto& [name, also] : scripted()) b.scripted.push_back(std::make_unique<HideWhen>(continuous, also));
        return b;
      },
      [&](Bench& b, std::size_t r) {
        Fixed f;
        for (auto& p : b.fixed)
          f.fixed.push_back(mean_test_reward(*p, *b.world, bind_boolean, w, test_seed(r), o.study_episodes));
        for (auto& p : b.scripted)
          f.scripted.push_back(mean_test_reward(*p, *b.world, bind_continuous, w, test_seed(r), o.study_episodes));
        return f;
      });
  const auto over_runs = [&](auto member, std::size_t k) {
    std::vector<double> v;
    for (const auto& f : fixed_runs) v.push_back((f.*member)[k]);
    return v;
  };
  for (std::size_t k = 0; k < kinds.size(); ++k) result.fixed.push_back(estimate_of(over_runs(&Fixed::fixed, k)));
  for (std::size_t k = 1; k < kinds.size(); ++k)
    if (result.fixed[k].mean > result.fixed[result.best_fixed].mean) result.best_fixed = k;
  const auto best = over_runs(&Fixed::fixed, result.best_fixed);
  const auto& best_estimate = result.fixed[result.best_fixed];
  for (std::size_t k = 0; k < scripted().size(); ++k) {
    const auto v = over_runs(&Fixed::scripted, k);
    result.scripted.push_back({scripted()[k].first, estimate_of(v), paired_difference(v, best)});
  }

  // The learners: trained, then tested greedily on the same episodes as the fixed policies.
  const CurveSchedule schedule{o.continuous_train_episodes, o.continuous_train_episodes, 0};
  for (const auto& e : entrants()) {
    const bool is_boolean = e.network == "navigation";
    auto params = sound_san_rl_params();
    params.values = e.values;
    const auto& binding = is_boolean ? bind_boolean : bind_continuous;
    auto runs = train_runs(agent::LearnerKind::san_rl, is_boolean ? boolean : continuous, params, o.runs,
                           agent::mix_seed(o.seed, k_train_stream), make_world, binding, schedule, {}, o.threads);
    const auto rewards = parallel_map<double>(o.runs, o.threads, make_world, [&](auto& world, std::size_t r) {
      return mean_test_reward(runs[r].agent->learner(), *world, binding, w, test_seed(r), o.study_episodes);
    });
    std::vector<double> decisions;
    for (const auto& run : runs) decisions.push_back(run.decisions / static_cast<double>(o.continuous_train_episodes));
    ContinuousLearner l{e.name, e.network, e.color, estimate_of(rewards), paired_difference(rewards, best),
                        estimate_of(decisions), false};
    // One run has no interval (its half-width is 0): no verdict from it.
    l.beats = o.runs >= 2 && l.reward.low > best_estimate.high;
    result.learners.push_back(std::move(l));
    o.note_progress("continuous " + map.name + ": " + e.name + " trained and tested");
  }
  return result;
}

}  // namespace

ContinuousResult run_continuous(const std::vector<sim::Map>& maps, const ReproduceOptions& o) {
  if (o.runs == 0 || o.continuous_train_episodes == 0 || o.study_episodes == 0)
    throw std::invalid_argument("runs, training and test episodes must be at least 1");
  ContinuousResult result;
  result.options = o;
  result.options.progress = nullptr;
  result.omega = builtin_net("navigation-continuous", o)->network().params.omega;
  result.learner = sound_san_rl_params();
  for (const auto& map : maps) {
    result.maps.push_back(run_map(map, o));
    for (const auto& l : result.maps.back().learners)
      if (l.beats) result.beaten_on.push_back(map.name + ": " + l.name);
  }
  return result;
}

}  // namespace sanrl::experiments
