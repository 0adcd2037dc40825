// `sanrl reproduce --domain office`: the office robot of the paper's introduction.
#include "experiments/office.hpp"

#include <algorithm>
#include <stdexcept>

#include "agent/agent.hpp"
#include "experiments/learning_curve.hpp"
#include "experiments/parallel.hpp"
#include "experiments/priority_guard.hpp"

namespace sanrl::experiments {
namespace {

using agent::EpisodeMode;

constexpr const char* k_names[] = {"san-rl", "q-learning", "san-rl-vector"};
constexpr const char* k_keys[] = {"san_rl", "q_learning", "san_rl_vector"};
constexpr agent::LearnerKind k_kinds[] = {agent::LearnerKind::san_rl, agent::LearnerKind::q_learning,
                                          agent::LearnerKind::san_rl_vector};
constexpr const char* k_colors[] = {"#1f77b4", "#ff7f0e", "#17becf"};
// Seed streams, apart from the navigation experiments' and the study's.
constexpr std::uint64_t k_learning_stream = 11, k_sweep_stream = 12;
// The §4.4-like sweep: one goal's priority over these values, the other at 1.
constexpr double k_sweep[] = {0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0};

// The errand orders are the reference of the sweep's regret, scripted policies run like the
// learners (through agent::run_episode).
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

// What Errands counts of one test episode.
struct ErrandEpisode {
  double reward = 0, wasted = 0, mail_time = 0, trash_time = 0;
  bool mail_first = false;
};

ErrandEpisode errand_episode(const agent::EpisodeResult& r, const sim::SymbolicWorld& w, std::size_t mail_goal,
                             std::size_t trash_goal) {
  const auto& first = w.first_achieved();
  const double horizon = w.domain().horizon;
  return {r.reward, static_cast<double>(r.wasted_decisions), first[mail_goal].value_or(horizon),
          first[trash_goal].value_or(horizon),
          first[mail_goal].value_or(horizon + 1) < first[trash_goal].value_or(horizon + 1)};
}

void add(Errands& e, const ErrandEpisode& episode) {
  e.reward.add(episode.reward);
  e.wasted.add(episode.wasted);
  e.mail_time.add(episode.mail_time);
  e.trash_time.add(episode.trash_time);
  e.mail_first += episode.mail_first;
  ++e.n;
}

// What a thread reconfigures on: its own world and errand orders (a policy's priorities are
// set for each point, so no two threads share one).
struct OfficeBench {
  sim::SymbolicWorld world;
  ErrandOrder orders[2];
  OfficeBench(const sim::SymbolicDomain& domain, const std::shared_ptr<const agent::SpreadingNetwork>& net)
      : world(domain), orders{ErrandOrder(net, false), ErrandOrder(net, true)} {}
};

}  // namespace

std::unique_ptr<agent::Policy> office_errand_order(std::shared_ptr<const agent::SpreadingNetwork> net, bool mail_first) {
  return std::make_unique<ErrandOrder>(std::move(net), mail_first);
}

OfficeResult run_office(const ReproduceOptions& o) {
  o.check();
  OfficeResult result;
  result.options = o;
  result.options.progress = nullptr;
  result.domain = sim::builtin_symbolic_domain("office").value();
  if (o.omega) result.domain.network.params.omega = *o.omega;
  const auto& domain = result.domain;
  auto net = std::make_shared<const agent::SpreadingNetwork>(domain.network);
  const auto& network = net->network();
  result.omega = network.params.omega;
  sim::SymbolicWorld world(domain);
  const auto binding = agent::WorldBinding::bind(network, world).value();
  const auto mail = *network.find_goal("deliver_mail");
  const auto trash = *network.find_goal("collect_trash");
  auto weights = [&](double p_mail, double p_trash) {
    std::vector<double> w(network.goals.size(), 1.0);
    w[mail] = p_mail;
    w[trash] = p_trash;
    return w;
  };

  // ---- learning at equal priorities: each training episode followed by greedy tests ----
  const CurveSchedule schedule{o.train_episodes, o.block, o.tests_per_episode};
  std::array<std::vector<TrainingRun>, k_office_learners> trained;
  for (std::size_t l = 0; l < k_office_learners; ++l) {
    trained[l] = train_runs(
        k_kinds[l], net, o.learner, o.runs, agent::mix_seed(o.seed, k_learning_stream),
        [&]() -> std::unique_ptr<agent::World> { return std::make_unique<sim::SymbolicWorld>(domain); }, binding,
        schedule, {}, o.threads);
    o.note_progress("reproduce office: " + std::string(k_names[l]) + " trained, " + std::to_string(o.runs) + " runs of " +
             std::to_string(o.train_episodes) + " episodes");
  }
  // The mean curve (over runs) of each learner; the best observed return is the best point of
  // any of them. Returns are in [-1, 0], so "95 % of the best" is measured from the floor:
  // threshold = −1 + 0.95 (best + 1), i.e. within 5 % of the way from the worst return to the best.
  for (std::size_t l = 0; l < k_office_learners; ++l) {
    result.learners[l].curve = curve_over_runs(trained[l]);
    for (const auto& e : result.learners[l].curve) result.best = std::max(result.best, e.mean);
  }
  result.threshold = -1 + 0.95 * (result.best + 1);
  for (std::size_t l = 0; l < k_office_learners; ++l) {
    auto& learner = result.learners[l];
    learner.name = k_names[l];
    learner.key = k_keys[l];
    learner.color = k_colors[l];
    learner.episodes_to_95 = episodes_to(learner.curve, result.threshold, o.block);
    // Per run: the first block at or above the threshold (runs are noisier than their mean).
    std::vector<double> per_run, wasted, decisions;
    for (const auto& run : trained[l]) {
      if (const auto e = episodes_to(run.block_means, result.threshold, o.block)) per_run.push_back(static_cast<double>(*e));
      wasted.push_back(run.wasted / static_cast<double>(o.train_episodes));
      decisions.push_back(run.decisions / static_cast<double>(o.train_episodes));
    }
    learner.runs_reaching_95 = per_run.size();
    if (!per_run.empty()) learner.episodes_to_95_per_run = estimate_of(per_run);
    learner.wasted = estimate_of(wasted);
    learner.decisions = estimate_of(decisions);
  }

  // ---- reconfiguration: trained at 1:1, then priorities changed with no retraining ----
  // Every learner, and the two scripted orders, meet the same episodes at a point (the seeds
  // depend only on the point, the run and the episode), so the regret is paired.
  auto run_at = [&](OfficeBench& bench, agent::Policy& learner, const std::vector<double>& w,
                    std::uint64_t point_seed) {
    Errands errands;
    const ScopedPriorities at(learner, w);
    for (std::size_t e = 0; e < o.sweep_episodes; ++e)
      add(errands, errand_episode(agent::run_episode(learner, bench.world, binding, agent::mix_seed(point_seed, e),
                                                     EpisodeMode::test),
                                  bench.world, mail, trash));
    return errands;
  };
  struct Point {
    double p_mail, p_trash;
    const char* goal;
  };
  std::vector<Point> points;
  for (double p : k_sweep) points.push_back({p, 1.0, "deliver_mail"});
  for (double p : k_sweep) points.push_back({1.0, p, "collect_trash"});
  auto point_seed = [&](std::size_t i, std::size_t r) {
    return agent::mix_seed(agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream), i), r);
  };
  // The urgent package: the same trained agents at 1:1 and at deliver_mail 2:1, pooled over runs.
  result.urgency[0] = {"equal", 1, 1, {}};
  result.urgency[1] = {"mail_urgent", k_urgent, 1, {}};
  // Everything run r's agents meet, on a thread of its own (its agents are reconfigured at
  // each point, so one thread has them); merged below in the order of the runs.
  struct RunSweep {
    std::vector<std::array<Errands, 2>> order, sweeper;                 // by point, then order or sweeper
    std::array<std::array<std::vector<ErrandEpisode>, 2>, 2> urgency;  // by sweeper, setting
  };
  const auto by_run = parallel_map<RunSweep>(
      o.runs, o.threads, [&] { return OfficeBench(domain, net); },
      [&](OfficeBench& bench, std::size_t r) {
        RunSweep run;
        for (std::size_t i = 0; i < points.size(); ++i) {
          const auto w = weights(points[i].p_mail, points[i].p_trash);
          auto& order = run.order.emplace_back();
          for (std::size_t k = 0; k < 2; ++k) order[k] = run_at(bench, bench.orders[k], w, point_seed(i, r));
          auto& sweeper = run.sweeper.emplace_back();
          for (std::size_t s = 0; s < 2; ++s)
            sweeper[s] = run_at(bench, trained[k_office_sweepers[s]][r].agent->learner(), w, point_seed(i, r));
        }
        const auto seed = agent::mix_seed(agent::mix_seed(o.seed, k_sweep_stream + 1), r);
        for (std::size_t s = 0; s < 2; ++s)
          for (std::size_t u = 0; u < 2; ++u) {
            auto& learner = trained[k_office_sweepers[s]][r].agent->learner();
            const ScopedPriorities at(learner, weights(result.urgency[u].p_mail, result.urgency[u].p_trash));
            for (std::size_t e = 0; e < o.sweep_episodes; ++e)
              run.urgency[s][u].push_back(errand_episode(
                  agent::run_episode(learner, bench.world, binding, agent::mix_seed(seed, e), EpisodeMode::test),
                  bench.world, mail, trash));
          }
        return run;
      });

  std::vector<double> total_regret[2] = {std::vector<double>(o.runs, 0.0), std::vector<double>(o.runs, 0.0)};
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& pt = points[i];
    std::array<double, 2> order_reward{0, 0};
    std::vector<std::vector<double>> per_run_order(2, std::vector<double>(o.runs, 0.0));
    for (std::size_t r = 0; r < o.runs; ++r)
      for (std::size_t k = 0; k < 2; ++k) {
        per_run_order[k][r] = by_run[r].order[i][k].reward.mean();
        order_reward[k] += per_run_order[k][r] / static_cast<double>(o.runs);
      }
    const std::size_t best_order = order_reward[1] > order_reward[0] ? 1 : 0;
    for (std::size_t s = 0; s < 2; ++s) {
      OfficePoint point;
      point.sweeper = s;
      point.goal = pt.goal;
      point.priority = pt.goal[0] == 'd' ? pt.p_mail : pt.p_trash;
      point.p_mail = pt.p_mail;
      point.p_trash = pt.p_trash;
      point.best_order = best_order;
      point.order_reward = order_reward;
      RunningStats reward;
      std::vector<double> regret;
      for (std::size_t r = 0; r < o.runs; ++r) {
        const auto& at = by_run[r].sweeper[i][s];
        regret.push_back(per_run_order[best_order][r] - at.reward.mean());
        total_regret[s][r] += regret.back();
        point.mail_first += at.mail_first;
        point.episodes += at.n;
        reward.add(at.reward.mean());
      }
      point.mean_reward = reward.mean();
      point.regret = estimate_of(regret);
      result.sweep.push_back(std::move(point));
    }
  }
  for (std::size_t s = 0; s < 2; ++s) result.total_regret[s] = estimate_of(total_regret[s]);
  result.vector_minus_san_rl = paired_difference(total_regret[1], total_regret[0]);
  for (std::size_t s = 0; s < 2; ++s)
    for (std::size_t u = 0; u < 2; ++u)
      for (const auto& run : by_run)
        for (const auto& episode : run.urgency[s][u]) add(result.urgency[u].by_sweeper[s], episode);
  o.note_progress("reproduce office: reconfiguration done");
  return result;
}

}  // namespace sanrl::experiments
