// `sanrl reproduce --domain office`: the office robot of the paper's introduction, where the
// paper expects SAN-RL's advantage (it never tries a behaviour that cannot run) to show.
#include <algorithm>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "agent/agent.hpp"
#include "sim/reproduce.hpp"
#include "sim/report_format.hpp"
#include "sim/study.hpp"
#include "sim/svg.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::sim {
namespace {

using agent::EpisodeMode;
using nlohmann::ordered_json;

constexpr const char* k_names[] = {"san-rl", "q-learning", "san-rl-vector"};
constexpr const char* k_keys[] = {"san_rl", "q_learning", "san_rl_vector"};
constexpr agent::LearnerKind k_kinds[] = {agent::LearnerKind::san_rl, agent::LearnerKind::q_learning,
                                          agent::LearnerKind::san_rl_vector};
constexpr const char* k_colors[] = {"#1f77b4", "#ff7f0e", "#17becf"};
constexpr std::size_t k_san = 0, k_q = 1, k_vector = 2, k_count = 3;
constexpr std::uint64_t k_learning_stream = 11, k_sweep_stream = 12;
constexpr const char* k_order_names[] = {"trash-on-the-way", "mail-first"};
// The §4.4-like sweep: one goal's priority over these values, the other at 1.
constexpr double k_sweep[] = {0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0};
constexpr double k_urgent = 2.0;  // deliver_mail for the urgent package

// The two orders a person would script for the office robot: each goal's errand done start
// to finish, the trash first (on the way: the robot starts beside it) or the mail first.
// They are the reference of the sweep's regret, scripted policies run like the learners
// (through agent::run_episode).
class ErrandOrder final : public agent::ScriptedPolicy {
 public:
  ErrandOrder(std::shared_ptr<const agent::SpreadingNetwork> net, bool mail_first)
      : ScriptedPolicy(net), mail_first_(mail_first) {
    const auto& n = net->network();
    for (const char* c : {"AtMailroom", "AtOffice", "AtTrashBin", "HasMail", "HasTrash", "MailWaiting",
                          "TrashInOffice", "MailDelivered", "TrashCollected", "HandsFree"})
      cond_.push_back(n.find_condition(c).value());
    for (const char* m : {"GoToMailroom", "GoToOffice", "GoToTrashBin", "WaitForMail", "PickUpMail", "DeliverMail",
                          "PickUpTrash", "DumpTrash"})
      module_.push_back(n.find_module(m).value());
  }
  [[nodiscard]] std::optional<std::size_t> greedy_choice(const agent::State& s) const override {
    auto is = [&](std::size_t c) { return s.condition(cond_[c]); };
    enum { mailroom, office, bin, has_mail, has_trash, waiting, trash, delivered, collected };
    enum { go_mailroom, go_office, go_bin, wait, pick_mail, deliver, pick_trash, dump };
    auto mail = [&]() -> std::optional<std::size_t> {
      if (is(delivered)) return std::nullopt;
      if (is(has_mail)) return module_[is(office) ? deliver : go_office];
      if (!is(mailroom)) return module_[go_mailroom];
      return module_[is(waiting) ? pick_mail : wait];
    };
    auto trash_errand = [&]() -> std::optional<std::size_t> {
      if (is(collected)) return std::nullopt;
      if (is(has_trash)) return module_[is(bin) ? dump : go_bin];
      if (!is(office)) return module_[go_office];
      return is(trash) ? std::optional<std::size_t>(module_[pick_trash]) : std::nullopt;
    };
    auto first = mail_first_ ? mail() : trash_errand();
    return first ? first : (mail_first_ ? trash_errand() : mail());
  }

 private:
  bool mail_first_;
  std::vector<std::size_t> cond_, module_;
};

// What a test episode shows besides its reward: when each errand was done.
struct Episodes {
  RunningStats reward, mail_time, trash_time, wasted;
  std::size_t mail_first = 0, n = 0;
  void add(const agent::EpisodeResult& r, const SymbolicWorld& w, std::size_t mail_goal, std::size_t trash_goal) {
    reward.add(r.reward);
    wasted.add(static_cast<double>(r.wasted_decisions));
    const auto& first = w.first_achieved();
    const double horizon = w.domain().horizon;
    mail_time.add(first[mail_goal].value_or(horizon));
    trash_time.add(first[trash_goal].value_or(horizon));
    mail_first += first[mail_goal].value_or(horizon + 1) < first[trash_goal].value_or(horizon + 1);
    ++n;
  }
  [[nodiscard]] ordered_json to_report() const {
    return {{"mean_reward", reward.mean()},
            {"reward", to_json(reward.estimate())},
            {"mail_time", mail_time.mean()},
            {"trash_time", trash_time.mean()},
            {"mail_first_fraction", n ? static_cast<double>(mail_first) / static_cast<double>(n) : 0.0},
            {"wasted_decisions", wasted.mean()},
            {"episodes", n}};
  }
};

}  // namespace

std::unique_ptr<agent::Policy> office_errand_order(std::shared_ptr<const agent::SpreadingNetwork> net, bool mail_first) {
  return std::make_unique<ErrandOrder>(std::move(net), mail_first);
}

ReproduceOutput reproduce_office(const ReproduceOptions& o) {
  if (o.runs == 0) throw std::invalid_argument("runs must be at least 1");
  if (o.block == 0 || o.train_episodes % o.block != 0)
    throw std::invalid_argument("train_episodes must be a multiple of block");
  auto progress = [&](const std::string& line) {
    if (o.progress) o.progress(line);
  };
  SymbolicDomain domain = builtin_symbolic_domain("office").value();
  if (o.omega) domain.network.params.omega = *o.omega;
  auto net = std::make_shared<const agent::SpreadingNetwork>(domain.network);
  const auto& network = net->network();
  SymbolicWorld world(domain);
  const auto binding = agent::WorldBinding::bind(network, world).value();
  const auto mail = *network.find_goal("deliver_mail");
  const auto trash = *network.find_goal("collect_trash");
  auto weights = [&](double p_mail, double p_trash) {
    std::vector<double> w(network.goals.size(), 1.0);
    w[mail] = p_mail;
    w[trash] = p_trash;
    return w;
  };

  ReproduceOutput out;
  auto& report = out.report;
  report["domain"] = "office";
  report["paper"] = "Gaines et al. 2002, SAN-RL, section 1 (the office robot) and section 5 (more complicated domains)";
  report["settings"] = {{"runs", o.runs},
                        {"seed", o.seed},
                        {"train_episodes", o.train_episodes},
                        {"tests_per_episode", o.tests_per_episode},
                        {"block", o.block},
                        {"sweep_episodes", o.sweep_episodes},
                        {"gamma", o.learner.gamma},
                        {"alpha", o.learner.alpha},
                        {"epsilon", o.learner.epsilon},
                        {"omega", network.params.omega}};
  report["world"] = to_json(domain);

  // ---- learning at equal priorities: each training episode followed by greedy tests ----
  const std::size_t blocks = o.train_episodes / o.block;
  std::vector<std::vector<double>> block_means[k_count];  // [learner][run][block]
  std::vector<double> wasted[k_count], decisions[k_count];  // per run, per training episode
  std::vector<std::unique_ptr<agent::Agent>> trained[k_count];
  for (std::size_t l = 0; l < k_count; ++l) {
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_learning_stream), r);  // every learner alike
      auto a = std::make_unique<agent::Agent>(agent::make_learner(k_kinds[l], net, o.learner, seed), seed);
      std::vector<double> means(blocks, 0.0);
      double w = 0, d = 0;
      for (std::size_t e = 0; e < o.train_episodes; ++e) {
        const auto t = a->run_episode(world, binding, EpisodeMode::train);
        w += static_cast<double>(t.wasted_decisions);
        d += static_cast<double>(t.decisions);
        double test = 0;
        for (std::size_t k = 0; k < o.tests_per_episode; ++k)
          test += a->run_episode(world, binding, EpisodeMode::test).reward;
        means[e / o.block] += test / static_cast<double>(o.tests_per_episode * o.block);
      }
      block_means[l].push_back(std::move(means));
      wasted[l].push_back(w / static_cast<double>(o.train_episodes));
      decisions[l].push_back(d / static_cast<double>(o.train_episodes));
      trained[l].push_back(std::move(a));
    }
    progress("reproduce office: " + std::string(k_names[l]) + " trained, " + std::to_string(o.runs) + " runs of " +
             std::to_string(o.train_episodes) + " episodes");
  }

  // The mean curve (over runs) of each learner; the best observed return is the best point of
  // any of them. Returns are in [-1, 0], so "95 % of the best" is measured from the floor:
  // threshold = −1 + 0.95 (best + 1), i.e. within 5 % of the way from the worst return to the best.
  std::vector<Estimate> curve[k_count];
  double best = -1;
  for (std::size_t l = 0; l < k_count; ++l)
    for (std::size_t b = 0; b < blocks; ++b) {
      std::vector<double> values;
      for (const auto& run : block_means[l]) values.push_back(run[b]);
      curve[l].push_back(estimate_of(values));
      best = std::max(best, curve[l].back().mean);
    }
  const double threshold = -1 + 0.95 * (best + 1);
  report["learning"]["best_observed_return"] = best;
  report["learning"]["threshold_95"] = threshold;
  svg::Chart chart{"Office: test reward while learning (mean of " + std::to_string(o.runs) + " runs, 95 % band)",
                   "training episode", "mean test reward", {}, {{"95 % of the best observed", threshold, "#555555"}},
                   std::nullopt, ""};
  std::string csv = "learner,block,last_episode,mean_test_reward,ci95_low,ci95_high\n";
  std::optional<std::size_t> reach[k_count];
  for (std::size_t l = 0; l < k_count; ++l) {
    svg::Series series{k_names[l], {}, {}, {}, {}, k_colors[l], l == k_vector, true};
    ordered_json points = ordered_json::array(), band = ordered_json::array();
    for (std::size_t b = 0; b < blocks; ++b) {
      const auto& e = curve[l][b];
      const auto last = (b + 1) * o.block;
      if (!reach[l] && e.mean >= threshold) reach[l] = last;
      series.x.push_back(static_cast<double>(last));
      series.y.push_back(e.mean);
      series.low.push_back(e.low);
      series.high.push_back(e.high);
      points.push_back(e.mean);
      band.push_back({e.low, e.high});
      csv += std::string(k_names[l]) + "," + std::to_string(b) + "," + std::to_string(last) + "," + fmt(e.mean, 6) +
             "," + fmt(e.low, 6) + "," + fmt(e.high, 6) + "\n";
    }
    // Per run: the first block at or above the threshold (runs are noisier than their mean).
    std::vector<double> per_run;
    std::size_t runs_reaching = 0;
    for (const auto& run : block_means[l]) {
      auto it = std::find_if(run.begin(), run.end(), [&](double v) { return v >= threshold; });
      if (it == run.end()) continue;
      ++runs_reaching;
      per_run.push_back(static_cast<double>((static_cast<std::size_t>(it - run.begin()) + 1) * o.block));
    }
    chart.series.push_back(std::move(series));
    const auto w = estimate_of(wasted[l]);
    const auto d = estimate_of(decisions[l]);
    report["learning"][k_keys[l]] = {
        {"curve", points},
        {"band", band},
        {"episodes_to_95", reach[l] ? ordered_json(*reach[l]) : ordered_json(nullptr)},
        {"runs_reaching_95", runs_reaching},
        {"episodes_to_95_per_run", per_run.empty() ? ordered_json(nullptr) : to_json(estimate_of(per_run))},
        {"final_block", to_json(curve[l].back())},
        {"wasted_decisions_per_episode", to_json(w)},
        {"decisions_per_episode", d.mean},
        {"wasted_fraction", d.mean > 0 ? w.mean / d.mean : 0.0}};
  }
  out.files.emplace_back("office_learning.csv", csv);
  out.files.emplace_back("office_learning.svg", svg::line_chart(chart));

  // ---- reconfiguration: trained at 1:1, then priorities changed with no retraining ----
  // Every learner, and the two scripted orders, meet the same episodes at a point (the seeds
  // depend only on the point, the run and the episode), so the regret is paired.
  ErrandOrder orders[] = {ErrandOrder(net, false), ErrandOrder(net, true)};
  auto run_at = [&](agent::Policy& learner, const std::vector<double>& w, std::uint64_t point_seed) {
    Episodes result;
    const auto previous = learner.priorities();
    if (auto err = learner.set_priorities(w)) throw std::logic_error(err->what());
    for (std::size_t e = 0; e < o.sweep_episodes; ++e) {
      const auto r = agent::run_episode(learner, world, binding, agent::mix_seed(point_seed, e), EpisodeMode::test);
      result.add(r, world, mail, trash);
    }
    (void)learner.set_priorities(previous);
    return result;
  };
  struct Point {
    double p_mail, p_trash;
    const char* goal;
  };
  std::vector<Point> points;
  for (double p : k_sweep) points.push_back({p, 1.0, "deliver_mail"});
  for (double p : k_sweep) points.push_back({1.0, p, "collect_trash"});
  constexpr std::size_t k_sweepers[] = {k_san, k_vector};
  std::vector<double> total_regret[2] = {std::vector<double>(o.runs, 0.0), std::vector<double>(o.runs, 0.0)};
  ordered_json sweep = ordered_json::array();
  std::string sweep_csv = "learner,goal,priority,mean_reward,best_order,best_order_reward,regret,mail_first_fraction\n";
  svg::Chart regret_chart{"Office: regret against the better scripted order, trained at 1:1", "deliver_mail priority",
                          "mean regret", {}, {}, std::nullopt, ""};
  svg::Series regret_series[2] = {{"san-rl", {}, {}, {}, {}, k_colors[k_san], false, true},
                                  {"san-rl-vector", {}, {}, {}, {}, k_colors[k_vector], true, true}};
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& pt = points[i];
    const auto w = weights(pt.p_mail, pt.p_trash);
    double order_reward[2] = {0, 0};
    std::vector<double> per_run_best(o.runs, 0.0);
    std::vector<std::vector<double>> per_run_order(2, std::vector<double>(o.runs, 0.0));
    for (std::size_t r = 0; r < o.runs; ++r) {
      const auto point_seed = agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), i), r);
      for (std::size_t k = 0; k < 2; ++k) {
        per_run_order[k][r] = run_at(orders[k], w, point_seed).reward.mean();
        order_reward[k] += per_run_order[k][r] / static_cast<double>(o.runs);
      }
    }
    const std::size_t best_order = order_reward[1] > order_reward[0] ? 1 : 0;
    for (std::size_t s = 0; s < 2; ++s) {
      const auto l = k_sweepers[s];
      Episodes all;
      std::vector<double> regret;
      for (std::size_t r = 0; r < o.runs; ++r) {
        const auto point_seed = agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), i), r);
        const auto at = run_at(trained[l][r]->learner(), w, point_seed);
        regret.push_back(per_run_order[best_order][r] - at.reward.mean());
        total_regret[s][r] += regret.back();
        all.mail_first += at.mail_first;
        all.n += at.n;
        all.reward.add(at.reward.mean());
      }
      const auto rg = estimate_of(regret);
      auto j = ordered_json{{"learner", k_names[l]}, {"goal", pt.goal}, {"priority", pt.goal[0] == 'd' ? pt.p_mail : pt.p_trash},
                            {"priorities", {{"deliver_mail", pt.p_mail}, {"collect_trash", pt.p_trash}}},
                            {"mean_reward", all.reward.mean()},
                            {"mail_first_fraction", static_cast<double>(all.mail_first) / static_cast<double>(all.n)},
                            {"best_order", k_order_names[best_order]},
                            {"best_order_reward", order_reward[best_order]},
                            {"orders", {{k_order_names[0], order_reward[0]}, {k_order_names[1], order_reward[1]}}},
                            {"regret", rg.mean},
                            {"regret_ci95", {rg.low, rg.high}}};
      sweep_csv += std::string(k_names[l]) + "," + pt.goal + "," + fmt(j["priority"].get<double>(), 2) + "," +
                   fmt(all.reward.mean(), 6) + "," + k_order_names[best_order] + "," +
                   fmt(order_reward[best_order], 6) + "," + fmt(rg.mean, 6) + "," +
                   fmt(j["mail_first_fraction"].get<double>(), 4) + "\n";
      if (pt.goal[0] == 'd') {
        regret_series[s].x.push_back(pt.p_mail);
        regret_series[s].y.push_back(rg.mean);
        regret_series[s].low.push_back(rg.low);
        regret_series[s].high.push_back(rg.high);
      }
      sweep.push_back(std::move(j));
    }
  }
  for (auto& s : regret_series) regret_chart.series.push_back(std::move(s));
  report["reconfigure"]["sweep"] = sweep;
  for (std::size_t s = 0; s < 2; ++s)
    report["reconfigure"]["total_regret"][k_names[k_sweepers[s]]] = to_json(estimate_of(total_regret[s]));
  {
    std::vector<double> diff;
    for (std::size_t r = 0; r < o.runs; ++r) diff.push_back(total_regret[1][r] - total_regret[0][r]);
    report["reconfigure"]["vector_minus_san_rl_total_regret"] = to_json(estimate_of(diff));
  }
  // The urgent package: the same trained agents at 1:1 and at deliver_mail 2:1, pooled over runs.
  for (const auto l : k_sweepers) {
    for (const auto& [key, w] : {std::pair{"equal", weights(1, 1)}, std::pair{"mail_urgent", weights(k_urgent, 1)}}) {
      Episodes pooled;
      for (std::size_t r = 0; r < o.runs; ++r) {
        const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream + 1), r);
        auto& learner = trained[l][r]->learner();
        const auto previous = learner.priorities();
        (void)learner.set_priorities(w);
        for (std::size_t e = 0; e < o.sweep_episodes; ++e)
          pooled.add(agent::run_episode(learner, world, binding, agent::mix_seed(seed, e), EpisodeMode::test), world,
                     mail, trash);
        (void)learner.set_priorities(previous);
      }
      report["reconfigure"][key][k_names[l]] = pooled.to_report();
      report["reconfigure"][key]["priorities"] = {{"deliver_mail", w[mail]}, {"collect_trash", w[trash]}};
    }
  }
  out.files.emplace_back("office_sweep.csv", sweep_csv);
  out.files.emplace_back("office_sweep_regret.svg", svg::line_chart(regret_chart));
  progress("reproduce office: reconfiguration done");

  // ---- report.md ----
  {
    const auto& learn = report["learning"];
    const auto& rc = report["reconfigure"];
    std::ostringstream md;
    auto reach_text = [&](const char* key) {
      const auto& v = learn[key]["episodes_to_95"];
      return v.is_null() ? std::string("not within ") + std::to_string(o.train_episodes) + " episodes"
                         : "episode " + std::to_string(v.get<std::size_t>());
    };
    md << "# SAN-RL on the office domain (the paper's introduction)\n\n"
       << o.runs << " runs per learner, seed " << o.seed << ", " << o.train_episodes << " training episodes each "
       << "followed by " << o.tests_per_episode << " greedy tests, gamma " << o.learner.gamma << ", alpha "
       << o.learner.alpha << ", epsilon " << o.learner.epsilon << ". Intervals are 95 % confidence intervals.\n\n"
       << "## Learning at equal priorities (`office_learning.svg`)\n\nBest observed return " << fmt(best, 4)
       << "; 95 % of it, from the floor of -1: " << fmt(threshold, 4) << ".\n\n"
       << "| learner | mean curve reaches 95 % | runs reaching it | final block | wasted decisions per training "
          "episode |\n|---|---|---|---|---|\n";
    for (std::size_t l = 0; l < k_count; ++l) {
      const auto& j = learn[k_keys[l]];
      md << "| " << k_names[l] << " | " << reach_text(k_keys[l]) << " | " << j["runs_reaching_95"].get<std::size_t>()
         << " of " << o.runs << " | " << fmt_ci(curve[l].back()) << " | "
         << fmt(j["wasted_decisions_per_episode"]["mean"].get<double>(), 2) << " ("
         << fmt(100 * j["wasted_fraction"].get<double>(), 1) << " % of its decisions) |\n";
    }
    md << "\n## The urgent package: trained at 1:1, then deliver_mail " << k_urgent << " (no retraining)\n\n"
       << "| learner | priorities | reward | mail delivered at (s) | trash collected at (s) | mail first |\n"
          "|---|---|---|---|---|---|\n";
    for (const auto l : k_sweepers)
      for (const char* key : {"equal", "mail_urgent"}) {
        const auto& j = rc[key][k_names[l]];
        md << "| " << k_names[l] << " | " << key << " | " << fmt(j["mean_reward"].get<double>()) << " | "
           << fmt(j["mail_time"].get<double>(), 1) << " | " << fmt(j["trash_time"].get<double>(), 1) << " | "
           << fmt(100 * j["mail_first_fraction"].get<double>(), 0) << " % |\n";
      }
    const auto& d = rc["vector_minus_san_rl_total_regret"];
    md << "\n## Sweep regret (`office_sweep_regret.svg`)\n\nEach goal's priority over 0.5 .. 2.0, the other at 1; "
          "regret against the better of the two scripted orders (trash-on-the-way, mail-first) on the same episodes, "
          "summed over the 14 points. san-rl "
       << fmt_ci(estimate_of(total_regret[0]), 4) << ", san-rl-vector " << fmt_ci(estimate_of(total_regret[1]), 4)
       << "; vector minus san-rl, paired by run: " << fmt(d["mean"].get<double>(), 4) << " ["
       << fmt(d["ci95"][0].get<double>(), 4) << ", " << fmt(d["ci95"][1].get<double>(), 4) << "].\n\n"
       << "| goal | priority | better order | san-rl: reward, regret, mail first | san-rl-vector |\n"
          "|---|---|---|---|---|\n";
    for (std::size_t i = 0; i + 1 < sweep.size(); i += 2) {
      md << "| " << sweep[i]["goal"].get<std::string>() << " | " << fmt(sweep[i]["priority"].get<double>(), 2)
         << " | " << sweep[i]["best_order"].get<std::string>() << " " << fmt(sweep[i]["best_order_reward"].get<double>())
         << " |";
      for (std::size_t s = 0; s < 2; ++s)
        md << " " << fmt(sweep[i + s]["mean_reward"].get<double>()) << ", " << fmt(sweep[i + s]["regret"].get<double>(), 4)
           << ", " << fmt(100 * sweep[i + s]["mail_first_fraction"].get<double>(), 0) << " % |";
      md << "\n";
    }
    out.files.emplace_back("report.md", md.str());
  }
  return out;
}

}  // namespace sanrl::sim
