#include "agent/world.hpp"

#include <algorithm>
#include <numeric>
#include <optional>

namespace sanrl::agent {
namespace {
std::optional<std::size_t> find(const std::vector<std::string>& names, const std::string& name) {
  auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) return std::nullopt;
  return static_cast<std::size_t>(it - names.begin());
}
}  // namespace

WorldNames WorldNames::of(const World& world) {
  return {world.condition_names(), world.behaviour_names(), world.reward_literals(), world.sensor_names()};
}

Result<WorldBinding> WorldBinding::bind(const Network& net, const World& world) {
  return bind(net, WorldNames::of(world));
}

Result<WorldBinding> WorldBinding::bind(const Network& net, const WorldNames& world) {
  WorldBinding b;
  const auto& conditions = world.conditions;
  const auto& sensors = world.sensors;
  for (std::size_t c = 0; c < net.conditions.size(); ++c) {
    // A continuous condition reads a sensor of the world's (docs/algorithm.md §6).
    if (const auto* sensed = net.sensed(c)) {
      auto i = find(sensors, sensed->sensor);
      if (!i) {
        std::string provided;
        for (const auto& name : sensors) provided += (provided.empty() ? "" : ", ") + name;
        return Error{"conditions[" + std::to_string(c) + "].sensor",
                     "the world provides no sensor \"" + sensed->sensor + "\" (" +
                         (provided.empty() ? std::string("it provides none") : "it provides " + provided) + ")"};
      }
      b.condition.push_back(WorldBinding::k_sensed);
      b.sensor.resize(c + 1, WorldBinding::k_sensed);
      b.activator.resize(c + 1);
      b.sensor[c] = *i;
      b.activator[c] = sensed->activator;
      continue;
    }
    auto i = find(conditions, net.conditions[c]);
    if (!i) return Error{"conditions[" + std::to_string(c) + "]", "the world has no condition \"" + net.conditions[c] + "\""};
    b.condition.push_back(*i);
  }
  if (b.continuous()) {
    b.sensor.resize(net.conditions.size(), WorldBinding::k_sensed);
    b.activator.resize(net.conditions.size());
  }
  const auto& behaviours = world.behaviours;
  for (std::size_t x = 0; x < net.modules.size(); ++x) {
    auto i = find(behaviours, net.modules[x].name);
    if (!i) return Error{"modules[" + std::to_string(x) + "].name", "the world has no behaviour \"" + net.modules[x].name + "\""};
    b.behaviour.push_back(*i);
  }
  const auto& rewards = world.reward_literals;
  for (std::size_t g = 0; g < net.goals.size(); ++g) {
    const auto literal = net.literal_name(net.goals[g].literal);
    auto i = find(rewards, literal);
    if (!i) return Error{"goals[" + std::to_string(g) + "].literal", "the world has no reward component for \"" + literal + "\""};
    b.component.push_back(*i);
  }
  return b;
}

State WorldBinding::sense(const World& world) const {
  State s(condition.size());
  for (std::size_t c = 0; c < condition.size(); ++c) s.set(c, world.condition(condition[c]));
  return s;
}

void discretise(std::span<const double> truths, State& s) {
  if (s.size() != truths.size()) s = State(truths.size());
  for (std::size_t c = 0; c < truths.size(); ++c) s.set(c, truths[c] >= 0.5);
}

std::vector<double> truths_of(const State& s) {
  std::vector<double> truths(s.size());
  for (std::size_t c = 0; c < s.size(); ++c) truths[c] = s.condition(c) ? 1.0 : 0.0;
  return truths;
}

bool World::run_ticks(const WorldBinding& binding, State& s, std::size_t& ticks, std::size_t max_ticks) {
  return run_ticks_on(*this, binding, s, ticks, max_ticks);
}

void reward_weights(std::span<const double> priorities, std::span<double> weights) {
  const double total = std::accumulate(priorities.begin(), priorities.end(), 0.0);
  for (std::size_t g = 0; g < weights.size(); ++g)
    weights[g] = total > 0 ? priorities[g] / total : 1.0 / static_cast<double>(weights.size());
}

double combine_reward(std::span<const double> components, std::span<const double> priorities) {
  // reward_weights and the inner product fused, with no vector of weights: evaluations call
  // this for every episode at every point of a sweep. The same operations in the same order.
  const double total = std::accumulate(priorities.begin(), priorities.end(), 0.0);
  double sum = 0.0;
  for (std::size_t g = 0; g < components.size(); ++g) {
    const double w = total > 0 ? priorities[g] / total : 1.0 / static_cast<double>(components.size());
    sum = sum + components[g] * w;
  }
  return sum;
}

}  // namespace sanrl::agent
