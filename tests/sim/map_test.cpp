// Maps: the file format and its validation (every error names its path), and the built-in
// maps and network, which are the files in examples/.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sim/map.hpp"
#include "sim/symbolic_world.hpp"

namespace {

using namespace sanrl::sim;
using nlohmann::json;

// The repository root (tests/CMakeLists.txt): not __FILE__, which ccache's base_dir makes relative.
std::filesystem::path source_root() { return SANRL_SOURCE_DIR; }

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  EXPECT_TRUE(in) << "cannot read " << p;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

const char* const k_valid = R"({
  "name": "test",
  "start": {"x": 0, "y": 0},
  "target": {"x": 20, "y": 0},
  "enemies": [{"position": {"x": 10, "y": 0}}]
})";

TEST(MapFile, OnlyNameStartAndTargetAreRequiredTheRestHasTheDefaults) {
  const auto m = parse_map(R"({"name": "bare", "start": {"x": 1, "y": 2}, "target": {"x": 5, "y": 2}})");
  ASSERT_TRUE(m.ok()) << m.error().what();
  const Map defaults;
  EXPECT_EQ(m.value().name, "bare");
  EXPECT_EQ(m.value().start.x, 1.0);
  EXPECT_EQ(m.value().target.x, 5.0);
  EXPECT_TRUE(m.value().enemies.empty());
  EXPECT_EQ(m.value().robot.speed, defaults.robot.speed);
  EXPECT_EQ(m.value().robot.hide_beta, defaults.robot.hide_beta);
  EXPECT_EQ(m.value().tick, defaults.tick);
  EXPECT_EQ(m.value().time_limit, defaults.time_limit);
}

TEST(MapFile, AnEnemyNeedsOnlyItsPosition) {
  const auto m = parse_map(k_valid);
  ASSERT_TRUE(m.ok()) << m.error().what();
  ASSERT_EQ(m.value().enemies.size(), 1U);
  EXPECT_EQ(m.value().enemies[0].position.x, 10.0);
  EXPECT_EQ(m.value().enemies[0].fire_range, Enemy{}.fire_range);
}

TEST(MapFile, RoundTripsThroughToJson) {
  for (const auto& name : builtin_map_names()) {
    const auto once = to_json(*builtin_map(name));
    const auto again = map_from_json(once);
    ASSERT_TRUE(again.ok()) << again.error().what();
    EXPECT_EQ(to_json(again.value()), once) << name;
  }
}

struct BadMap {
  const char* patch;  // a JSON merge patch onto k_valid (null deletes a key)
  const char* path;
  const char* message;  // a part of the message
};

class MapValidation : public ::testing::TestWithParam<BadMap> {};

TEST_P(MapValidation, NamesThePathOfTheProblem) {
  auto doc = json::parse(k_valid);
  doc.merge_patch(json::parse(GetParam().patch));
  const auto m = parse_map(doc.dump());
  ASSERT_FALSE(m.ok()) << "accepted: " << doc.dump();
  EXPECT_EQ(m.error().path, GetParam().path) << m.error().what();
  EXPECT_NE(m.error().message.find(GetParam().message), std::string::npos) << m.error().what();
}

INSTANTIATE_TEST_SUITE_P(
    Fields, MapValidation,
    ::testing::Values(
        BadMap{R"({"name": null})", "name", "missing required key"},
        BadMap{R"({"start": null})", "start", "missing required key"},
        BadMap{R"({"target": null})", "target", "missing required key"},
        BadMap{R"({"colour": "red"})", "colour", "unknown key"},
        BadMap{R"({"name": "my map"})", "name", "invalid map name"},
        BadMap{R"({"name": ".."})", "name", "not only dots"},  // /v1/maps/.. is /v1/ to a client
        BadMap{R"({"name": 3})", "name", "expected a string, got a number"},
        BadMap{R"({"start": {"z": 1}})", "start.z", "unknown key"},
        BadMap{R"({"start": {"y": null}})", "start.y", "missing required key"},
        BadMap{R"({"start": {"x": "0"}})", "start.x", "expected a number, got a string"},
        BadMap{R"({"target": [20, 0]})", "target", "expected an object, got an array"},
        BadMap{R"({"heading": "east"})", "heading", "expected a number, got a string"},
        BadMap{R"({"target_radius": 0})", "target_radius", "must be > 0"},
        BadMap{R"({"enemies": {}})", "enemies", "expected an array, got an object"},
        BadMap{R"({"enemies": [{"position": {"x": 1, "y": 1}}, {"position": {"x": 5, "y": 1}, "fire_range": 0}]})",
               "enemies[1].fire_range", "must be > 0"},
        BadMap{R"({"enemies": [{"fire_range": 3}]})", "enemies[0].position", "missing required key"},
        BadMap{R"({"enemies": [{"position": {"x": 1}}]})", "enemies[0].position.y", "missing required key"},
        BadMap{R"({"enemies": [{"position": {"x": 1, "y": 1}, "range": 3}]})", "enemies[0].range", "unknown key"},
        BadMap{R"({"enemies": [{"position": {"x": 1, "y": 1}, "fire_interval": 0}]})", "enemies[0].fire_interval",
               "must be > 0"},
        BadMap{R"({"enemies": [{"position": {"x": 1, "y": 1}, "hit_k": -1}]})", "enemies[0].hit_k", "must be >= 0"},
        BadMap{R"({"enemies": [{"position": {"x": 1, "y": 1}, "hit_p_max": 1.5}]})", "enemies[0].hit_p_max",
               "must be in [0, 1]"},
        BadMap{R"({"enemies": [3]})", "enemies[0]", "expected an object, got a number"},
        BadMap{R"({"robot": 3})", "robot", "expected an object, got a number"},
        BadMap{R"({"robot": {"legs": 4}})", "robot.legs", "unknown key"},
        BadMap{R"({"robot": {"speed": -1}})", "robot.speed", "must be > 0"},
        BadMap{R"({"robot": {"max_turn_rate": 0}})", "robot.max_turn_rate", "must be > 0"},
        BadMap{R"({"robot": {"sensor_range": -1}})", "robot.sensor_range", "must be >= 0"},
        BadMap{R"({"robot": {"hit_damage": -0.1}})", "robot.hit_damage", "must be >= 0"},
        BadMap{R"({"robot": {"hit_slowdown": 0}})", "robot.hit_slowdown", "must be in (0, 1]"},
        BadMap{R"({"robot": {"hit_slowdown": 1.2}})", "robot.hit_slowdown", "must be in (0, 1]"},
        BadMap{R"({"robot": {"hide_beta": 95}})", "robot.hide_beta", "must be in [0, 90]"},
        BadMap{R"({"tick": 0})", "tick", "must be > 0"},
        BadMap{R"({"tick": 100})", "tick", "must not exceed time_limit"},
        BadMap{R"({"tick": 1e-9, "time_limit": 1})", "tick", "more than 10,000,000 ticks"},
        BadMap{R"({"time_limit": -5})", "time_limit", "must be > 0"},
        BadMap{R"({"idle_time": -1})", "idle_time", "must be >= 0"},
        BadMap{R"({"start": {"x": 19.8}})", "start", "already within target_radius"},
        BadMap{R"({"time_limit": 5})", "time_limit", "does not reach the target"}));

TEST(MapValidation, ANumberJsonCannotHoldIsReportedWhereItStands) {
  auto text = json::parse(k_valid);
  text["tick"] = 12345.5;
  std::string s = text.dump();
  s.replace(s.find("12345.5"), 7, "1e999");
  const auto m = parse_map(s);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.error().path, "tick");
  EXPECT_NE(m.error().message.find("number out of range"), std::string::npos) << m.error().what();
}

TEST(MapValidation, TheDocumentMustBeAnObjectOfJson) {
  const auto array = parse_map("[1]");
  ASSERT_FALSE(array.ok());
  EXPECT_EQ(array.error().what(), "(document): expected an object, got an array");
  const auto broken = parse_map(R"({"name": )");
  ASSERT_FALSE(broken.ok());
  EXPECT_NE(broken.error().message.find("not valid JSON"), std::string::npos) << broken.error().what();
}

TEST(BuiltinMaps, AreThePaperMapAndTheTransferMap) {
  EXPECT_EQ(builtin_map_names(), (std::vector<std::string>{"paper", "fig6", "ambush", "lookout"}));
  EXPECT_FALSE(builtin_map("nowhere").has_value());
  const Map paper = *builtin_map("paper");
  EXPECT_EQ(paper.name, "paper");
  EXPECT_EQ(paper.start.x, 0.0);
  EXPECT_EQ(paper.heading, 0.0);
  EXPECT_EQ(paper.target.x, 20.0);
  ASSERT_EQ(paper.enemies.size(), 1U);
  EXPECT_EQ(paper.enemies[0].position.x, 10.0);
  EXPECT_EQ(paper.enemies[0].position.y, 0.0);
}

TEST(BuiltinMaps, Fig6PutsTheStraightPathThroughTheFireOfAtLeastTwoOfItsEnemies) {
  const Map m = *builtin_map("fig6");
  ASSERT_GE(m.enemies.size(), 3U);
  const double dx = m.target.x - m.start.x, dy = m.target.y - m.start.y;
  const double length2 = dx * dx + dy * dy;
  std::size_t crossed = 0;
  for (const auto& e : m.enemies) {
    // The distance from the enemy to the segment start-target.
    const double t = std::clamp(((e.position.x - m.start.x) * dx + (e.position.y - m.start.y) * dy) / length2, 0.0, 1.0);
    const double d = std::hypot(m.start.x + t * dx - e.position.x, m.start.y + t * dy - e.position.y);
    if (d < e.fire_range) ++crossed;
  }
  EXPECT_GE(crossed, 2U);
}

TEST(BuiltinMaps, AreTheExampleFiles) {
  for (const auto& name : builtin_map_names()) {
    const auto file = parse_map(read_file(source_root() / "examples" / "maps" / (name + ".json")));
    ASSERT_TRUE(file.ok()) << name << ": " << file.error().what();
    EXPECT_EQ(to_json(file.value()), to_json(*builtin_map(name))) << name;
  }
}

TEST(BuiltinNetwork, AreTheExampleFilesExactly) {
  EXPECT_EQ(builtin_network_names(), (std::vector<std::string>{"navigation", "navigation-continuous", "office", "jobs"}));  // office, jobs: symbolic_world_test
  for (const auto& name : builtin_network_names())
    EXPECT_EQ(std::string(builtin_network_json(name)), read_file(source_root() / "examples" / "networks" / (name + ".json")))
        << name;
  for (const auto& name : builtin_symbolic_names())
    EXPECT_EQ(std::string(builtin_symbolic_json(name)), read_file(source_root() / "examples" / "worlds" / (name + ".json")))
        << name;
  EXPECT_TRUE(builtin_network_json("other").empty());
}

}  // namespace
