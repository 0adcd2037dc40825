#include "experiments/study.hpp"

#include <algorithm>
#include <stdexcept>

#include "agent/agent.hpp"
#include "experiments/learning_curve.hpp"
#include "experiments/parallel.hpp"

namespace sanrl::experiments {
namespace {

using agent::LearnerKind;

// Seed streams, apart from the paper's experiments' and the office's.
constexpr std::uint64_t k_train_stream = 21, k_test_stream = 22, k_reference_stream = 23, k_sweep_stream = 24;

// In each state, the first module of the list that can run; none when none can.
class PreferencePolicy final : public agent::ScriptedPolicy {
 public:
  PreferencePolicy(std::shared_ptr<const agent::SpreadingNetwork> net, const ReferencePolicy& reference)
      : ScriptedPolicy(net) {
    for (const auto& name : reference.modules) {
      const auto x = net->network().find_module(name);
      if (!x) throw std::invalid_argument("reference " + reference.name + ": no module " + name);
      order_.push_back(*x);
    }
  }
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const agent::State& s) const override {
    for (const auto x : order_)
      if (network().executable(x, s)) return x;
    return std::nullopt;
  }

 private:
  std::vector<std::size_t> order_;
};

}  // namespace

agent::LearnerParams sound_san_rl_params() {
  agent::LearnerParams p = agent::default_params(LearnerKind::san_rl);
  p.gamma = 1;
  p.first_visit = true;
  p.alpha_min = 0.05;
  p.centre = true;
  p.fallback = true;
  p.reward_to_go = true;
  return p;
}

std::vector<Entrant> entrants() {
  using agent::default_params;
  // The sound estimates of issue 13 on the paper's two (sound_san_rl_params for SAN-RL); for
  // Q-learning the bootstrap maximum over the modules that can run and the reward as it accrues.
  const agent::LearnerParams sound_san = sound_san_rl_params();
  agent::LearnerParams sound_q = default_params(LearnerKind::q_learning);
  sound_q.gamma = 1;
  sound_q.executable_max = true;
  sound_q.reward_to_go = true;
  return {{"san-rl", LearnerKind::san_rl, default_params(LearnerKind::san_rl), false, "#1f77b4"},
          {"q-learning", LearnerKind::q_learning, default_params(LearnerKind::q_learning), false, "#ff7f0e"},
          {"san-rl (sound)", LearnerKind::san_rl, sound_san, false, "#aec7e8"},
          {"q-learning (sound)", LearnerKind::q_learning, sound_q, false, "#ffbb78"},
          {"san-rl-vector", LearnerKind::san_rl_vector, default_params(LearnerKind::san_rl_vector), false, "#17becf"},
          {"san-rl-consistent", LearnerKind::san_rl_consistent, default_params(LearnerKind::san_rl_consistent), false,
           "#2ca02c"},
          {"san-rl (omega 0)", LearnerKind::san_rl, default_params(LearnerKind::san_rl), true, "#7f7f7f"}};
}

std::vector<StudyPoint> one_at_a_time(const agent::Network& network, const std::vector<std::string>& goals,
                                      const std::vector<double>& values) {
  std::vector<StudyPoint> points;
  for (const auto& goal : goals) {
    const auto g = network.find_goal(goal);
    if (!g) throw std::invalid_argument("no goal " + goal);
    for (const double v : values) {
      auto w = network.default_priorities();
      w[*g] = v;
      points.push_back({goal, std::move(w)});
    }
  }
  return points;
}

StudyResult run_study(const Study& study, const ReproduceOptions& o) {
  o.check();
  if (!study.make_world || study.references.empty() || study.points.empty()) throw std::invalid_argument("empty study");
  const auto own_world = study.make_world();  // this thread's
  auto& world = *own_world;
  agent::Network network = study.network;
  if (o.omega) network.params.omega = *o.omega;
  const auto net = std::make_shared<const agent::SpreadingNetwork>(network);
  agent::Network without_values = study.network;
  without_values.params.omega = 0;
  const auto net0 = std::make_shared<const agent::SpreadingNetwork>(without_values);
  const auto binding = agent::WorldBinding::bind(study.network, world);
  if (!binding.ok()) throw std::invalid_argument(binding.error().what());
  const auto& bind = binding.value();
  const auto learners = entrants();
  const std::size_t n_learners = learners.size(), blocks = o.train_episodes / o.block;
  const auto default_w = study.network.default_priorities();

  StudyResult result;
  result.name = study.name;
  result.prefix = study.prefix;
  result.options = o;
  result.options.progress = nullptr;
  for (const auto& g : study.network.goals) result.goal_names.push_back(g.name);
  for (const auto& p : study.points)
    if (std::find(result.swept_goals.begin(), result.swept_goals.end(), p.goal) == result.swept_goals.end())
      result.swept_goals.push_back(p.goal);

  // The references, a set per thread (a policy's priorities are set for each point).
  auto make_references = [&] {
    std::vector<std::unique_ptr<agent::Policy>> policies;
    for (const auto& r : study.references)
      policies.push_back(r.make ? r.make(net) : std::make_unique<PreferencePolicy>(net, r));
    return policies;
  };
  const auto references = make_references();
  for (const auto& r : study.references) result.references.push_back(r.name);
  auto mean_reward = [&](agent::Policy& policy, const std::vector<double>& w, std::uint64_t seed, std::size_t n) {
    return mean_test_reward(policy, world, bind, w, seed, n);
  };

  // ---- the best reference at the training priorities: what "95 % of the best" refers to ----
  double best_return = -1;
  std::size_t best_k = 0;
  for (std::size_t k = 0; k < references.size(); ++k) {
    const double r = mean_reward(*references[k], default_w, agent::mix_seed(o.seed, k_reference_stream),
                                 k_reference_episodes);
    result.reference_at_training.push_back(r);
    if (result.best_reference.empty() || r > best_return) {
      best_return = r;
      best_k = k;
      result.best_reference = study.references[k].name;
    }
  }
  // Returns are in [-1, 0]: 95 % of the way from the floor of -1 to the best.
  result.threshold = -1 + 0.95 * (best_return + 1);

  // ---- learning at the network's priorities: each block followed by greedy tests ----
  auto block_seed = [&](std::size_t r, std::size_t b) {
    return agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_test_stream), r), b);
  };
  CurveHooks hooks;
  hooks.block_test = [&](agent::Agent& a, agent::World& run_world, std::size_t r, std::size_t b) {
    return mean_test_reward(a.learner(), run_world, bind, default_w, block_seed(r, b), k_tests_per_block);
  };
  const CurveSchedule schedule{o.train_episodes, o.block, 0};
  std::vector<std::vector<TrainingRun>> trained(n_learners);
  for (std::size_t l = 0; l < n_learners; ++l) {
    trained[l] = train_runs(learners[l].kind, learners[l].no_values ? net0 : net, learners[l].params, o.runs,
                            agent::mix_seed(o.seed, k_train_stream), study.make_world, bind, schedule, hooks,
                            o.threads);
    o.note_progress("study " + study.name + ": " + learners[l].name + " trained");
  }

  // The best reference on the very episodes of each run's final block: the learner's final
  // block against it, paired.
  std::vector<double> reference_final(o.runs, 0.0);
  for (std::size_t r = 0; r < o.runs; ++r)
    reference_final[r] = mean_reward(*references[best_k], default_w, block_seed(r, blocks - 1), k_tests_per_block);
  for (std::size_t l = 0; l < n_learners; ++l) {
    StudyLearner s;
    s.name = learners[l].name;
    s.color = learners[l].color;
    s.curve = curve_over_runs(trained[l]);
    s.final_block = s.curve.empty() ? Estimate{} : s.curve.back();
    s.episodes_to_95 = episodes_to(s.curve, result.threshold, o.block);
    std::vector<double> per_run, behind, wasted, undecided;
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto& run = trained[l][r];
      if (const auto e = episodes_to(run.block_means, result.threshold, o.block)) per_run.push_back(static_cast<double>(*e));
      behind.push_back(run.block_means.back() - reference_final[r]);
      wasted.push_back(run.wasted / static_cast<double>(o.train_episodes));
      undecided.push_back(run.undecided / static_cast<double>(o.train_episodes));
    }
    s.runs_reaching_95 = per_run.size();
    if (!per_run.empty()) s.episodes_to_95_per_run = estimate_of(per_run);
    s.final_block_minus_best_reference = estimate_of(behind);
    s.wasted = estimate_of(wasted);
    s.undecided = estimate_of(undecided);
    result.learners.push_back(std::move(s));
  }

  // ---- reconfiguration: every point met on the same episodes by every learner and reference ----
  // Run r's trained agents and the references through every point, a run per item (its agents
  // are reconfigured at each point, so one thread has them): mean rewards by point, then
  // reference or learner; merged below in the order of the runs.
  auto point_seed = [&](std::size_t i, std::size_t r) {
    return agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), i), r);
  };
  struct Bench {
    std::unique_ptr<agent::World> world;
    std::vector<std::unique_ptr<agent::Policy>> references;
  };
  struct RunSweep {
    std::vector<std::vector<double>> reference, learner;  // by point, then reference or learner
  };
  const auto by_run = parallel_map<RunSweep>(
      o.runs, o.threads, [&] { return Bench{study.make_world(), make_references()}; },
      [&](Bench& bench, std::size_t r) {
        RunSweep run;
        for (std::size_t i = 0; i < study.points.size(); ++i) {
          const auto& w = study.points[i].priorities;
          auto& ref = run.reference.emplace_back();
          for (const auto& policy : bench.references)
            ref.push_back(mean_test_reward(*policy, *bench.world, bind, w, point_seed(i, r), o.study_episodes));
          auto& learned = run.learner.emplace_back();
          for (std::size_t l = 0; l < n_learners; ++l)
            learned.push_back(mean_test_reward(trained[l][r].agent->learner(), *bench.world, bind, w, point_seed(i, r),
                                               o.study_episodes));
        }
        return run;
      });
  o.note_progress("study " + study.name + ": " + std::to_string(study.points.size()) + " points of the sweep done");
  std::vector<std::vector<double>> total_regret(n_learners, std::vector<double>(o.runs, 0.0));
  const auto points = static_cast<double>(study.points.size());
  for (std::size_t i = 0; i < study.points.size(); ++i) {
    const auto& pt = study.points[i];
    std::vector<std::vector<double>> ref(references.size(), std::vector<double>(o.runs, 0.0));
    std::vector<double> ref_mean(references.size(), 0.0);
    for (std::size_t k = 0; k < references.size(); ++k)
      for (std::size_t r = 0; r < o.runs; ++r) {
        ref[k][r] = by_run[r].reference[i][k];
        ref_mean[k] += ref[k][r] / static_cast<double>(o.runs);
      }
    StudyPointResult p;
    p.goal = pt.goal;
    p.priorities = pt.priorities;
    p.swept = pt.priorities[study.network.find_goal(pt.goal).value()];
    p.best = static_cast<std::size_t>(std::max_element(ref_mean.begin(), ref_mean.end()) - ref_mean.begin());
    p.best_reward = ref_mean[p.best];
    result.eum_best += ref_mean[p.best] / points;
    for (std::size_t l = 0; l < n_learners; ++l) {
      std::vector<double> reward, regret;
      for (std::size_t r = 0; r < o.runs; ++r) {
        reward.push_back(by_run[r].learner[i][l]);
        regret.push_back(ref[p.best][r] - reward.back());
        total_regret[l][r] += regret.back();
      }
      p.reward.push_back(estimate_of(reward));
      p.regret.push_back(estimate_of(regret));
      result.learners[l].eum += p.reward.back().mean / points;
    }
    result.points.push_back(std::move(p));
  }
  for (std::size_t l = 0; l < n_learners; ++l) {
    result.learners[l].total_regret = estimate_of(total_regret[l]);
    result.learners[l].minus_san_rl_total_regret = paired_difference(total_regret[l], total_regret[0]);
  }
  return result;
}

}  // namespace sanrl::experiments
