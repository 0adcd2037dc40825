#pragma once
// A tiny world for engine tests: the navigation world's names, but its conditions follow a
// script of ticks, so an episode's decisions are known in advance.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "agent/world.hpp"

namespace sanrl::test {

class ScriptedWorld final : public agent::World {
 public:
  struct Step {
    std::size_t tick;      // from this tick on ...
    bool at_target, enemy;  // ... these hold
  };

  // The episode ends at the first tick where AtTarget holds; every behaviour halts after
  // `behaviour_ticks` ticks; the reward components are fixed.
  ScriptedWorld(std::vector<Step> script, std::size_t behaviour_ticks, double time_component,
                double health_component)
      : script_(std::move(script)),
        behaviour_ticks_(behaviour_ticks),
        time_component_(time_component),
        health_component_(health_component) {}

  std::vector<std::string> condition_names() const override { return {"Enemy", "AtTarget"}; }
  std::vector<std::string> behaviour_names() const override { return {"Hide", "GoToTarget"}; }
  std::vector<std::string> reward_literals() const override { return {"!Enemy", "AtTarget"}; }
  // One sensor, "level", whose reading is a function of the tick (0 until one is given).
  std::vector<std::string> sensor_names() const override { return {"level"}; }
  double sensor(std::size_t) const override { return level_ ? level_(tick_) : 0.0; }
  void set_level(std::function<double(std::size_t)> level) { level_ = std::move(level); }

  void reset(std::uint64_t) override {
    tick_ = 0;
    started_.clear();
    running_ = false;
  }
  bool condition(std::size_t i) const override {
    const Step& s = current();
    return i == 0 ? s.enemy : s.at_target;
  }
  void start(std::size_t behaviour) override {
    started_.push_back(behaviour);
    running_ = true;
    run_ticks_ = 0;
  }
  void stop() override { running_ = false; }
  void tick() override {
    ++tick_;
    if (running_ && ++run_ticks_ >= behaviour_ticks_) running_ = false;
    halted_ = !running_;
  }
  bool halted() const override { return halted_; }
  bool episode_over() const override { return current().at_target; }
  std::string outcome_name() const override { return episode_over() ? "reached" : "running"; }
  double time() const override { return static_cast<double>(tick_); }
  double reward_component(std::size_t i) const override { return i == 0 ? health_component_ : time_component_; }
  // What each component has accrued from a tick on (0 before): for learners of reward-to-go.
  void accrue(std::size_t from_tick, double health, double time) { accrued_.push_back({from_tick, health, time}); }
  double reward_accrued(std::size_t i) const override {
    double health = 0, time = 0;
    for (const auto& a : accrued_)
      if (a.tick <= tick_) {
        health = a.health;
        time = a.time;
      }
    return i == 0 ? health : time;
  }

  // Behaviours started this episode, by this world's behaviour index (0 Hide, 1 GoToTarget).
  const std::vector<std::size_t>& started() const { return started_; }

 private:
  const Step& current() const {
    const Step* s = &script_.front();
    for (const auto& step : script_)
      if (step.tick <= tick_) s = &step;
    return *s;
  }

  struct Accrued {
    std::size_t tick;
    double health, time;
  };
  std::vector<Step> script_;
  std::vector<Accrued> accrued_;
  std::size_t behaviour_ticks_;
  double time_component_, health_component_;
  std::size_t tick_ = 0, run_ticks_ = 0;
  bool running_ = false, halted_ = false;
  std::vector<std::size_t> started_;
  std::function<double(std::size_t)> level_;
};

}  // namespace sanrl::test
