#include "sim/study.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include "agent/agent.hpp"
#include "sim/report_format.hpp"
#include "sim/statistics.hpp"
#include "sim/navigation_world.hpp"
#include "sim/svg.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::sim {
namespace {

using agent::EpisodeMode;
using agent::LearnerKind;
using nlohmann::ordered_json;

constexpr std::uint64_t k_train_stream = 21, k_test_stream = 22, k_reference_stream = 23, k_sweep_stream = 24;
constexpr std::size_t k_tests_per_block = 10, k_reference_episodes = 200;

// Every learner of the comparison: its name in the report, its kind, its settings, ω.
struct Entrant {
  std::string name;
  LearnerKind kind;
  agent::LearnerParams params;
  bool no_values = false;  // ω = 0: the network alone
  std::string color;
};

std::vector<Entrant> entrants() {
  using agent::default_params;
  // The sound estimates of issue 13 on the paper's two: γ = 1, and for SAN-RL first-visit,
  // visit-aware steps, the centred value term, the fallback and reward-to-go; for Q-learning
  // the bootstrap maximum over the modules that can run and the reward as it accrues.
  agent::LearnerParams sound_san = default_params(LearnerKind::san_rl);
  sound_san.gamma = 1;
  sound_san.first_visit = true;
  sound_san.alpha_min = 0.05;
  sound_san.centre = true;
  sound_san.fallback = true;
  sound_san.reward_to_go = true;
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

std::string csv_field(const std::string& s) { return s.find(',') == std::string::npos ? s : "\"" + s + "\""; }

}  // namespace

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

ReproduceOutput run_study(const Study& study, const ReproduceOptions& o) {
  if (o.runs == 0) throw std::invalid_argument("runs must be at least 1");
  if (o.block == 0 || o.train_episodes % o.block != 0)
    throw std::invalid_argument("train_episodes must be a multiple of block");
  if (!study.world || study.references.empty() || study.points.empty()) throw std::invalid_argument("empty study");
  auto progress = [&](const std::string& line) {
    if (o.progress) o.progress(line);
  };
  auto& world = *study.world;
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

  std::vector<std::unique_ptr<agent::Policy>> references;
  for (const auto& r : study.references)
    references.push_back(r.make ? r.make(net) : std::make_unique<PreferencePolicy>(net, r));
  auto mean_reward = [&](agent::Policy& policy, const std::vector<double>& w, std::uint64_t seed, std::size_t n) {
    const auto previous = policy.priorities();
    if (auto err = policy.set_priorities(w)) throw std::logic_error(err->what());
    double sum = 0;
    for (std::size_t e = 0; e < n; ++e)
      sum += agent::run_episode(policy, world, bind, agent::mix_seed(seed, e), EpisodeMode::test).reward;
    (void)policy.set_priorities(previous);
    return sum / static_cast<double>(n);
  };

  ReproduceOutput out;
  auto& report = out.report["study"];
  report["name"] = study.name;
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.train_episodes},
                        {"block", o.block},
                        {"tests_per_block", k_tests_per_block},
                        {"sweep_episodes", o.study_episodes},
                        {"points", study.points.size()}};

  // ---- the best reference at the training priorities: what "95 % of the best" refers to ----
  double best_return = -1;
  std::string best_name;
  for (std::size_t k = 0; k < references.size(); ++k) {
    const double r = mean_reward(*references[k], default_w, agent::mix_seed(o.seed, k_reference_stream),
                                 k_reference_episodes);
    report["references_at_training_priorities"][study.references[k].name] = r;
    if (best_name.empty() || r > best_return) {
      best_return = r;
      best_name = study.references[k].name;
    }
  }
  // Returns are in [-1, 0]: 95 % of the way from the floor of -1 to the best.
  const double threshold = -1 + 0.95 * (best_return + 1);
  report["best_reference"] = best_name;
  report["threshold_95"] = threshold;

  // ---- learning at the network's priorities: each block followed by greedy tests ----
  std::vector<std::vector<std::vector<double>>> block_means(n_learners);  // [learner][run][block]
  std::vector<std::vector<double>> wasted(n_learners), undecided(n_learners);  // per run, per episode
  std::vector<std::vector<std::unique_ptr<agent::Agent>>> trained(n_learners);
  for (std::size_t l = 0; l < n_learners; ++l) {
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_train_stream), r);  // every learner alike
      auto a = std::make_unique<agent::Agent>(
          agent::make_learner(learners[l].kind, learners[l].no_values ? net0 : net, learners[l].params, seed), seed);
      std::vector<double> means(blocks, 0.0);
      double w = 0, u = 0;
      for (std::size_t e = 0; e < o.train_episodes; ++e) {
        const auto t = a->run_episode(world, bind, EpisodeMode::train);
        w += static_cast<double>(t.wasted_decisions);
        u += static_cast<double>(t.undecided);
        if ((e + 1) % o.block == 0) {
          const auto b = e / o.block;
          means[b] = mean_reward(a->learner(), default_w,
                                 agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_test_stream), r), b),
                                 k_tests_per_block);
        }
      }
      block_means[l].push_back(std::move(means));
      wasted[l].push_back(w / static_cast<double>(o.train_episodes));
      undecided[l].push_back(u / static_cast<double>(o.train_episodes));
      trained[l].push_back(std::move(a));
    }
    progress("study " + study.name + ": " + learners[l].name + " trained");
  }

  // The best reference on the very episodes of each run's final block: the learner's final
  // block against it, paired.
  std::vector<double> reference_final(o.runs, 0.0);
  {
    std::size_t best_k = 0;
    for (std::size_t k = 0; k < study.references.size(); ++k)
      if (study.references[k].name == best_name) best_k = k;
    for (std::size_t r = 0; r < o.runs; ++r)
      reference_final[r] = mean_reward(
          *references[best_k], default_w,
          agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_test_stream), r), blocks - 1), k_tests_per_block);
  }
  svg::Chart learning_chart{study.name + ": greedy test reward while learning (mean of " + std::to_string(o.runs) +
                                " runs, 95 % band)",
                            "training episode", "mean test reward",
                            {}, {{"95 % of " + best_name, threshold, "#555555"}}, std::nullopt, ""};
  std::string learning_csv = "learner,block,last_episode,mean_test_reward,ci95_low,ci95_high\n";
  ordered_json learning = ordered_json::object();
  std::vector<Estimate> final_block(n_learners);
  std::vector<std::optional<std::size_t>> reach(n_learners);
  for (std::size_t l = 0; l < n_learners; ++l) {
    svg::Series series{learners[l].name, {}, {}, {}, {}, learners[l].color, false, false};
    ordered_json curve = ordered_json::array();
    for (std::size_t b = 0; b < blocks; ++b) {
      std::vector<double> values;
      for (const auto& run : block_means[l]) values.push_back(run[b]);
      const auto e = estimate_of(values);
      const auto last = (b + 1) * o.block;
      if (!reach[l] && e.mean >= threshold) reach[l] = last;
      series.x.push_back(static_cast<double>(last));
      series.y.push_back(e.mean);
      series.low.push_back(e.low);
      series.high.push_back(e.high);
      curve.push_back(e.mean);
      learning_csv += csv_field(learners[l].name) + "," + std::to_string(b) + "," + std::to_string(last) + "," +
                      fmt(e.mean, 6) + "," + fmt(e.low, 6) + "," + fmt(e.high, 6) + "\n";
      final_block[l] = e;
    }
    std::vector<double> per_run;
    for (const auto& run : block_means[l]) {
      auto it = std::find_if(run.begin(), run.end(), [&](double v) { return v >= threshold; });
      if (it != run.end()) per_run.push_back(static_cast<double>((static_cast<std::size_t>(it - run.begin()) + 1) * o.block));
    }
    std::vector<double> behind;
    for (std::size_t r = 0; r < o.runs; ++r) behind.push_back(block_means[l][r].back() - reference_final[r]);
    learning_chart.series.push_back(std::move(series));
    learning[learners[l].name] = {
        {"curve", curve},
        {"final_block", to_json(final_block[l])},
        {"final_block_minus_best_reference", to_json(estimate_of(behind))},
        {"episodes_to_95", reach[l] ? ordered_json(*reach[l]) : ordered_json(nullptr)},
        {"runs_reaching_95", per_run.size()},
        {"episodes_to_95_per_run", per_run.empty() ? ordered_json(nullptr) : to_json(estimate_of(per_run))},
        {"wasted_decisions_per_episode", to_json(estimate_of(wasted[l]))},
        {"undecided_decisions_per_episode", to_json(estimate_of(undecided[l]))}};
  }
  report["learning"] = learning;
  out.files.emplace_back(study.prefix + "_learning.csv", learning_csv);
  out.files.emplace_back(study.prefix + "_learning.svg", svg::line_chart(learning_chart));

  // ---- reconfiguration: every point met on the same episodes by every learner and reference ----
  std::vector<std::vector<double>> total_regret(n_learners, std::vector<double>(o.runs, 0.0));
  std::vector<double> eum(n_learners, 0.0);
  double eum_best = 0;
  ordered_json sweep = ordered_json::array();
  std::string sweep_csv = "learner,goal,priorities,mean_reward,best_reference,best_reference_reward,regret,ci95_low,ci95_high\n";
  std::vector<std::string> goals;
  for (const auto& p : study.points)
    if (std::find(goals.begin(), goals.end(), p.goal) == goals.end()) goals.push_back(p.goal);
  svg::Chart regret_chart{study.name + ": regret against the better reference, trained at the network's priorities (mean of " +
                              std::to_string(o.runs) + " runs, 95 % band)",
                          "swept priority (the others at their default)", "regret", {}, {}, std::nullopt, ""};
  std::vector<std::vector<svg::Series>> regret_series(goals.size());
  for (std::size_t g = 0; g < goals.size(); ++g)
    for (std::size_t l = 0; l < n_learners; ++l)
      regret_series[g].push_back({learners[l].name + ", " + goals[g], {}, {}, {}, {}, learners[l].color, g % 2 == 1, true});
  const auto points = static_cast<double>(study.points.size());
  for (std::size_t i = 0; i < study.points.size(); ++i) {
    const auto& pt = study.points[i];
    auto point_seed = [&](std::size_t r) {
      return agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), i), r);
    };
    std::vector<std::vector<double>> ref(references.size(), std::vector<double>(o.runs, 0.0));
    std::vector<double> ref_mean(references.size(), 0.0);
    for (std::size_t k = 0; k < references.size(); ++k)
      for (std::size_t r = 0; r < o.runs; ++r) {
        ref[k][r] = mean_reward(*references[k], pt.priorities, point_seed(r), o.study_episodes);
        ref_mean[k] += ref[k][r] / static_cast<double>(o.runs);
      }
    const auto best = static_cast<std::size_t>(std::max_element(ref_mean.begin(), ref_mean.end()) - ref_mean.begin());
    eum_best += ref_mean[best] / points;
    const auto g = static_cast<std::size_t>(std::find(goals.begin(), goals.end(), pt.goal) - goals.begin());
    const auto swept = study.network.find_goal(pt.goal).value();
    ordered_json priorities = ordered_json::object();
    std::string priorities_text;
    for (std::size_t j = 0; j < study.network.goals.size(); ++j) {
      priorities[study.network.goals[j].name] = pt.priorities[j];
      priorities_text += (j ? ";" : "") + study.network.goals[j].name + "=" + fmt(pt.priorities[j], 2);
    }
    for (std::size_t l = 0; l < n_learners; ++l) {
      std::vector<double> reward, regret;
      for (std::size_t r = 0; r < o.runs; ++r) {
        reward.push_back(mean_reward(trained[l][r]->learner(), pt.priorities, point_seed(r), o.study_episodes));
        regret.push_back(ref[best][r] - reward.back());
        total_regret[l][r] += regret.back();
      }
      const auto rw = estimate_of(reward), rg = estimate_of(regret);
      eum[l] += rw.mean / points;
      sweep.push_back({{"learner", learners[l].name},
                       {"goal", pt.goal},
                       {"priorities", priorities},
                       {"mean_reward", rw.mean},
                       {"best_reference", study.references[best].name},
                       {"best_reference_reward", ref_mean[best]},
                       {"regret", rg.mean},
                       {"regret_ci95", {rg.low, rg.high}}});
      sweep_csv += csv_field(learners[l].name) + "," + pt.goal + "," + priorities_text + "," + fmt(rw.mean, 6) + "," +
                   study.references[best].name + "," + fmt(ref_mean[best], 6) + "," + fmt(rg.mean, 6) + "," +
                   fmt(rg.low, 6) + "," + fmt(rg.high, 6) + "\n";
      auto& s = regret_series[g][l];
      s.x.push_back(pt.priorities[swept]);
      s.y.push_back(rg.mean);
      s.low.push_back(rg.low);
      s.high.push_back(rg.high);
    }
    progress("study " + study.name + ": point " + std::to_string(i + 1) + " of " + std::to_string(study.points.size()));
  }
  for (auto& per_goal : regret_series)
    for (auto& s : per_goal) regret_chart.series.push_back(std::move(s));
  report["sweep"] = sweep;
  ordered_json summary = ordered_json::object();
  for (std::size_t l = 0; l < n_learners; ++l) {
    std::vector<double> diff;
    for (std::size_t r = 0; r < o.runs; ++r) diff.push_back(total_regret[l][r] - total_regret[0][r]);
    summary[learners[l].name] = {{"total_regret", to_json(estimate_of(total_regret[l]))},
                                 {"minus_san_rl_total_regret", to_json(estimate_of(diff))},
                                 {"eum", eum[l]}};
  }
  summary["best reference"] = {{"eum", eum_best}};
  report["summary"] = summary;
  out.files.emplace_back(study.prefix + "_sweep.csv", sweep_csv);
  out.files.emplace_back(study.prefix + "_regret.svg", svg::line_chart(regret_chart));

  // ---- Markdown ----
  std::ostringstream md;
  md << "## Every learner on " << study.name << "\n\n"
     << o.runs << " runs per learner (seed " << o.seed << "), " << o.train_episodes
     << " training episodes at the network's priorities, " << k_tests_per_block << " greedy tests after every "
     << o.block << "; then, without retraining, " << study.points.size() << " priority vectors ("
     << o.study_episodes << " test episodes each per run), each learner and reference on the same episodes. "
     << "Regret is against the better of the references (";
  for (std::size_t k = 0; k < study.references.size(); ++k) md << (k ? ", " : "") << study.references[k].name;
  md << ") at each point; the total is summed over the points, per run. Intervals are 95 %.\n\n"
     << "| learner | total regret | minus san-rl (paired) | EUM | final block | final block minus " << best_name
     << " (paired) | episodes to 95 % of " << best_name
     << " | wasted / episode | undecided / episode |\n|---|---|---|---|---|---|---|---|---|\n";
  for (std::size_t l = 0; l < n_learners; ++l) {
    const auto& s = summary[learners[l].name];
    const auto& j = learning[learners[l].name];
    auto ci = [](const ordered_json& e) {
      return fmt(e["mean"].get<double>(), 4) + " [" + fmt(e["ci95"][0].get<double>(), 4) + ", " +
             fmt(e["ci95"][1].get<double>(), 4) + "]";
    };
    md << "| " << learners[l].name << " | " << ci(s["total_regret"]) << " | "
       << (l == 0 ? std::string("-") : ci(s["minus_san_rl_total_regret"])) << " | " << fmt(eum[l], 4) << " | "
       << fmt_ci(final_block[l]) << " | " << ci(j["final_block_minus_best_reference"]) << " | "
       << (reach[l] ? std::to_string(*reach[l]) : "not in " + std::to_string(o.train_episodes)) << " ("
       << j["runs_reaching_95"].get<std::size_t>() << " of " << o.runs << " runs) | "
       << fmt(j["wasted_decisions_per_episode"]["mean"].get<double>(), 2) << " | "
       << fmt(j["undecided_decisions_per_episode"]["mean"].get<double>(), 2) << " |\n";
  }
  md << "| best reference | 0 | | " << fmt(eum_best, 4) << " | | | | | |\n\n"
     << "Regret by point (`" << study.prefix << "_sweep.csv`, `" << study.prefix << "_regret.svg`):\n\n| priorities | better reference |";
  for (const auto& e : learners) md << " " << e.name << " |";
  md << "\n|---|---|";
  for (std::size_t l = 0; l < n_learners; ++l) md << "---|";
  md << "\n";
  for (std::size_t i = 0; i < study.points.size(); ++i) {
    const auto& first = sweep[i * n_learners];
    std::string text;
    for (const auto& [k, v] : first["priorities"].items()) text += (text.empty() ? "" : ", ") + k + " " + fmt(v.get<double>(), 2);
    md << "| " << text << " | " << first["best_reference"].get<std::string>() << " |";
    for (std::size_t l = 0; l < n_learners; ++l) md << " " << fmt(sweep[i * n_learners + l]["regret"].get<double>(), 4) << " |";
    md << "\n";
  }
  out.files.emplace_back(study.prefix + "_study.md", md.str());
  return out;
}

namespace {
std::vector<double> steps(double from, double to, double step) {
  std::vector<double> v;
  for (int i = 0; from + step * i <= to + 1e-9; ++i) v.push_back(from + step * i);
  return v;
}
}  // namespace

ReproduceOutput study_navigation(const Map& map, const ReproduceOptions& options) {
  auto network = agent::parse_network(builtin_network_json("navigation"));
  if (!network) throw std::logic_error(network.error().what());
  NavigationWorld world(map);
  Study study{"the " + map.name + " map", "navigation", network.value(), &world,
              {{"always-go", {"GoToTarget"}, {}}, {"hide-when-enemy", {"Hide", "GoToTarget"}, {}}},
              {}};
  study.points = one_at_a_time(study.network, {"reach_target", "stay_safe"}, steps(0.5, 2.0, 0.1));
  return run_study(study, options);
}

ReproduceOutput study_office(const ReproduceOptions& options) {
  auto domain = builtin_symbolic_domain("office").value();
  SymbolicWorld world(domain);
  Study study{"the office domain", "office_study", domain.network, &world,
              {{"trash-on-the-way", {}, [](auto net) { return office_errand_order(std::move(net), false); }},
               {"mail-first", {}, [](auto net) { return office_errand_order(std::move(net), true); }}},
              {}};
  study.points = one_at_a_time(study.network, {"deliver_mail", "collect_trash"}, steps(0.5, 2.0, 0.25));
  return run_study(study, options);
}

ReproduceOutput study_jobs(const ReproduceOptions& options) {
  auto domain = builtin_symbolic_domain("jobs").value();
  SymbolicWorld world(domain);
  Study study{"the jobs domain", "jobs", domain.network, &world,
              {{"A first", {"DoA", "DoB"}, {}}, {"B first", {"DoB", "DoA"}, {}}},
              {}};
  study.points = one_at_a_time(study.network, {"goal_b"}, {0.5, 1, 1.1, 1.5, 2, 3, 5, 8, 10, 12});
  const auto more = one_at_a_time(study.network, {"goal_a"}, {1.5, 2, 4});
  study.points.insert(study.points.end(), more.begin(), more.end());
  return run_study(study, options);
}

}  // namespace sanrl::sim
