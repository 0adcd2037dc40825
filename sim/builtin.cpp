// The built-in maps, networks and symbolic worlds are the files of examples/, built into the
// library (sim/CMakeLists.txt lists them; examples.hpp): the maps go through parse_map like a
// user's file, the networks and worlds are handed out as their text. What each file is, and
// why its numbers are what they are, is said here beside its name.
#include <stdexcept>
#include <string>

#include "sim/examples.hpp"
#include "sim/map.hpp"
#include "sim/symbolic_world.hpp"

namespace sanrl::sim {
namespace {

// examples/maps/paper.json:
// The paper's map (§4.1, Figure 2; docs/navigation-world.md), calibrated: A = always-go and B =
// hide-when-enemy (Figure 5) must be within 0.02 of each other with B ahead at priorities
// 1.0 : 1.0, and A ahead at reach_target 1.1 : stay_safe 1.0, each with 95 % confidence.
// Two numbers differ from the first design's guess (hide_beta 10°, hit_k 0.9).
//
// - hide_beta 10° -> 24°. Forced by the geometry, not by the criteria: Hide heads along the
//   tangent to the 6 m fire circle turned β outward, so it closes in until the heading is
//   square to the enemy, i.e. it orbits at r / cos β. With β = 10° that is 6.09 m, inside
//   the 6.5 m sensor range: Hide never halts and B times out in every episode (measured).
//   Hide escapes only for β > acos(6 / 6.5) = 22.6°. Over 23°..26° B's time barely moves
//   (10.6-10.7 s); 24° leaves a margin above 22.6°.
// - hit_k 0.9 m -> 1.0 m. With β = 24° alone, R(B) − R(A) at 1.0 : 1.0 was +0.0037
//   (100,000 episodes per policy), inside (0, 0.02) but near its lower end, while the gap it
//   must cross at 1.1 : 1.0 is only about 0.0105 wide. k = 1.0 (p = 1/6 at the 6 m edge,
//   0.2 from 5 m in) makes A a little more dangerous and centres the difference in that
//   window: exactly +0.0063 at 1.0 : 1.0 and −0.0040 at 1.1 : 1.0 (expected_outcome, which
//   runs every hit/miss sequence; the sampled paired CIs agree, see
//   tests/sim/calibration_test.cpp).
//
// B is not untouchable: turning away at the 6.5 m sensor edge takes it to 5.75 m (a
// 0.8 m turning radius at 180 °/s), so the enemy's first shot comes at about 5.94 m and
// hits about one time in six; it never dies. Seeds were never tuned.
constexpr std::string_view k_paper_map_file = "maps/paper.json";

// examples/maps/fig6.json:
// The transfer map (§4.3, Figure 6): twice as long, three enemies of the paper's kind. The
// straight line from the start to the target runs through the fire ranges of the first two
// (2 m and 3 m off the line); the third, 8 m off it, stands beside the way round the second,
// so a robot that hides meets it too (and Hide steers from two enemies at once).
constexpr std::string_view k_fig6_map_file = "maps/fig6.json";

// examples/maps/ambush.json:
// A held-out kind of danger (issue 13): one enemy astride the path that fires twice as often
// and hits from further away (hit_k 1.6 m, at most 0.35 a shot), else the paper's map. Running
// straight at it dies in about two episodes of three, hiding never dies, so hide-when-enemy
// beats always-go at every reach_target priority up to 5 (stay_safe 1): a map where the
// paper's goal-driven flip at reach_target 1.1 drives the robot into fire.
constexpr std::string_view k_ambush_map_file = "maps/ambush.json";

// examples/maps/lookout.json:
// Where knowing how near the enemy is pays (issue 18): a robot that sees 10 m, an enemy astride
// the path that fires only within 5 m (every 1.5 s, at most 0.3 a shot, half the health a
// hit). Hiding at first sight (hide-when-enemy) circles the enemy at the edge of sight until
// the time limit and never arrives; running straight takes fire; hiding only while EnemyNear
// holds (within 5.5 m, its truth 1/2) skirts the fire range and gets round unhurt: at equal
// priorities always-go −0.29, hide-when-enemy −0.50, the scripted hide-when-near −0.16
// (`sanrl reproduce --domain navigation-continuous`).
constexpr std::string_view k_lookout_map_file = "maps/lookout.json";

// examples/networks/navigation.json: the paper's network (Figure 3).
constexpr std::string_view k_navigation_network_file = "networks/navigation.json";

// examples/networks/navigation-continuous.json: the paper's network with two continuous
// conditions beside its booleans (docs/algorithm.md §6), read from the simulator's sensors:
// EnemyNear, the nearest enemy's distance on an inverse ramp from 8 m (0) to 3 m (1), inside
// the 6 m fire range by 0.4; and HealthLow, health on an inverse ramp from 0.9 (0) to 0.3 (1),
// so that one hit (health 0.4) makes it 5/6 true and the full health of the start 0. Neither is
// a precondition, an effect or a goal: the spreading is the paper's (in {Enemy} at 1:1 the
// same tie, whatever the two truths), and what the robot makes of being near an enemy with
// its health low is for the learned values to say. (An effect would change it: Hide adding
// !EnemyNear would halve its share of stay_safe.)
constexpr std::string_view k_navigation_continuous_network_file = "networks/navigation-continuous.json";

// examples/networks/office.json:
// The office robot of the paper's introduction: it delivers mail and collects trash. Mail
// comes in a basket (carrying it leaves the hands free), trash needs the hands. The robot
// starts in the office beside the trash, the package is on its way to the mailroom. Under
// equal priorities the better order is trash on the way (pick it up, dump it, then fetch
// and deliver the mail); for an urgent package (deliver_mail raised) it is mail first.
// Each trip is for its errand: GoToMailroom while the mail is neither in the basket nor
// delivered, GoToTrashBin with the trash in hand, GoToOffice (the way back for both) at any
// time. Written as !AtX alone, every GoTo was a predecessor of every other (each deletes the
// others' At-literal), so activation went round the three of them: the network alone (ω 0)
// walked from the office to the bin and back until the horizon at collect_trash 0.5, with
// GoToTrashBin beating the PickUpTrash beside it (issue 13). Measured at ω 0 over the
// 14-point sweep (100 episodes a point), the old network finished both errands in 81 % of
// episodes with a regret of 1.42 against the better errand order; this one finishes them
// in 100 %, with a regret of 0.78. Of the 24 variants of the GoTo preconditions measured,
// two had a lower regret at ω 0, but trained SAN-RL then no longer fetched an urgent package
// first; this one still does.
// WaitForMail is written in the network as making MailWaiting true (that is what it is
// for); in the world its effect is nothing, the mail comes by itself (event mail_arrives).
constexpr std::string_view k_office_network_file = "networks/office.json";

// examples/worlds/office.json:
// Its world. Walking between rooms takes 4 s and goes astray one time in ten; trash is
// fiddly (2 s, 80 %). Mail arrives at the mailroom at 0.5 per second (2 s on average, so it
// is usually there when the robot is), new trash at 0.05 per second. A goal's component is
// the time to achieve it over the 60 s horizon. Without failures the trash-on-the-way order
// takes 7 s for the trash and 17 s for the mail (reward −0.2 at 1:1), mail first 10 s and
// 17 s (−0.225); at deliver_mail 2 : 1 mail first is the better, −0.206 against −0.228.
constexpr std::string_view k_office_world_file = "worlds/office.json";

// examples/networks/jobs.json and examples/worlds/jobs.json:
// Two jobs, weighted shortest job first: A takes 1 s, B 9 s, each succeeds four times in five
// (a failure costs its duration and leaves the job to do). A goal's component is its job's
// completion time over the 60 s horizon, so the reward-optimal order is A first unless
// goal_b / goal_a > 9 (the ratio of the durations), while the network's goal term sides
// with the higher priority: the paper's rule flips to B first at goal_b 1.1.
constexpr std::string_view k_jobs_network_file = "networks/jobs.json";
constexpr std::string_view k_jobs_world_file = "worlds/jobs.json";

// The text of examples/<path>; a path not in sim/CMakeLists.txt's list is a build mistake.
std::string_view example(std::string_view path) {
  for (const auto& file : examples::all())
    if (file.name == path) return file.data;
  throw std::logic_error("examples/" + std::string(path) + " is not built in (sim/CMakeLists.txt)");
}

}  // namespace

std::optional<Map> builtin_map(std::string_view name) {
  std::string_view text;
  if (name == "paper") text = example(k_paper_map_file);
  else if (name == "fig6") text = example(k_fig6_map_file);
  else if (name == "ambush") text = example(k_ambush_map_file);
  else if (name == "lookout") text = example(k_lookout_map_file);
  else return std::nullopt;
  auto map = parse_map(text);
  if (!map) throw std::logic_error("built-in map " + std::string(name) + " is invalid: " + map.error().what());
  return std::move(map).value();
}

std::vector<std::string> builtin_map_names() { return {"paper", "fig6", "ambush", "lookout"}; }

std::string_view builtin_network_json(std::string_view name) {
  if (name == "navigation") return example(k_navigation_network_file);
  if (name == "navigation-continuous") return example(k_navigation_continuous_network_file);
  if (name == "office") return example(k_office_network_file);
  if (name == "jobs") return example(k_jobs_network_file);
  return {};
}

std::vector<std::string> builtin_network_names() { return {"navigation", "navigation-continuous", "office", "jobs"}; }

std::string_view builtin_symbolic_json(std::string_view name) {
  if (name == "office") return example(k_office_world_file);
  if (name == "jobs") return example(k_jobs_world_file);
  return {};
}

std::string_view builtin_symbolic_network(std::string_view name) {
  if (name == "office") return example(k_office_network_file);
  if (name == "jobs") return example(k_jobs_network_file);
  return {};
}

std::vector<std::string> builtin_symbolic_names() { return {"office", "jobs"}; }

}  // namespace sanrl::sim
