// User test sets (eval/test_sets.h): a controls CSV (gamepad log or the CSV
// `trajaug controls` writes) with its turns from FILE.turns.csv or detected from
// the stick; each malformed file names the file, the line and the fault.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "control/control_generator.h"
#include "control/recorded_control.h"
#include "eval/reproduce.h"
#include "eval/test_sets.h"
#include "motion/error.h"
#include "motion/yaml_config.h"
#include "tests/error_of.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() /
                 ("trajaug_user_sets_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

void expect_same_controls(const TestSet& a, const TestSet& b, float tol) {
  ASSERT_EQ(a.controls.num_frames(), b.controls.num_frames());
  EXPECT_EQ(a.controls.window_starts, b.controls.window_starts);
  for (int f = 0; f < a.controls.num_frames(); ++f) {
    const ControlInput& x = a.controls.inputs[f];
    const ControlInput& y = b.controls.inputs[f];
    ASSERT_EQ(x.gait_class(), y.gait_class()) << "frame " << f;
    ASSERT_NEAR((x.stick - y.stick).norm(), 0.0f, tol) << "frame " << f;
    ASSERT_NEAR((x.facing - y.facing).norm(), 0.0f, tol) << "frame " << f;
  }
}

void expect_same_turns(const std::vector<TestTurn>& a, const std::vector<TestTurn>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].start, b[k].start) << "turn " << k;
    EXPECT_EQ(a[k].end, b[k].end) << "turn " << k;
    EXPECT_EQ(a[k].label, b[k].label) << "turn " << k;
  }
}

// The scripted strafe set written as a gamepad log and its turns reads back
// exactly: same controls, same turns, same nominal path; named by the stem.
TEST(UserTestSet, GamepadRoundTripKeepsControlsTurnsAndPath) {
  const std::string dir = temp_dir("gamepad");
  const TestSet set = scripted_test_set("strafe");
  write_control_csv(dir + "/mine.csv", set.controls);
  write_test_turns_csv(dir + "/mine.turns.csv", set);
  const TestSet back = user_test_set(dir + "/mine.csv", SimulationOptions{}, 60.0f);
  EXPECT_EQ(back.name, "mine");
  expect_same_controls(set, back, 0.0f);
  expect_same_turns(set.turns, back.turns);
  // The nominal path is rebuilt from the stick as the script built it.
  ASSERT_EQ(back.controls.path.size(), set.controls.path.size());
  for (size_t f = 0; f < set.controls.path.size(); ++f) {
    ASSERT_NEAR((back.controls.path[f] - set.controls.path[f]).norm(), 0.0f, 1e-3f) << "frame " << f;
  }
}

// The CSV `trajaug controls --test-set` writes (write_controls_csv, 6 decimals)
// reads back too, so a written set can be edited and scored.
TEST(UserTestSet, ControlsCsvRoundTrip) {
  const std::string dir = temp_dir("controls");
  for (const std::string& name : scripted_test_set_names()) {
    const TestSet set = scripted_test_set(name);
    write_controls_csv(dir + "/" + name + "_copy.csv", set.controls);
    write_test_turns_csv(dir + "/" + name + "_copy.turns.csv", set);
    const TestSet back = user_test_set(dir + "/" + name + "_copy.csv", SimulationOptions{}, 60.0f);
    EXPECT_EQ(back.name, name + "_copy");
    expect_same_controls(set, back, 2e-6f);
    expect_same_turns(set.turns, back.turns);
    const double nominal = (set.controls.path.back() - set.controls.path.front()).norm();
    const double read = (back.controls.path.back() - back.controls.path.front()).norm();
    EXPECT_NEAR(read, nominal, 1e-2) << name;
  }
}

// Without FILE.turns.csv the turns come from the stick (detect_turns): the
// walk set's five star turns and two reversals are found.
TEST(UserTestSet, TurnsAreDetectedWithoutATurnsFile) {
  const std::string dir = temp_dir("detect");
  const TestSet set = scripted_test_set("walk");
  write_control_csv(dir + "/walk_log.csv", set.controls);
  const TestSet back = user_test_set(dir + "/walk_log.csv", SimulationOptions{}, 60.0f);
  const std::vector<TestTurn> detected = detect_turns(back.controls);
  expect_same_turns(back.turns, detected);
  ASSERT_EQ(back.turns.size(), set.turns.size());
  for (size_t k = 0; k < set.turns.size(); ++k) {
    // Each marked turn lies inside its detected window.
    EXPECT_LE(back.turns[k].start, set.turns[k].start) << k;
    EXPECT_GE(back.turns[k].end, set.turns[k].end) << k;
  }
}

TEST(UserTestSet, NamesAndPaths) {
  EXPECT_TRUE(is_test_set_file("a/b/mine.csv"));
  EXPECT_TRUE(is_test_set_file("MINE.CSV"));
  EXPECT_FALSE(is_test_set_file("walk"));
  EXPECT_EQ(test_set_display_name("a/b/mine.csv"), "mine");
  EXPECT_EQ(test_set_display_name("recorded-run"), "recorded-run");
  EXPECT_EQ(test_turns_path("a/b/mine.csv"), "a/b/mine.turns.csv");
}

// Each malformed file names the file, the line and what was expected.
TEST(UserTestSet, MissingFileIsNamed) {
  const std::string dir = temp_dir("missing");
  const std::string msg = error_of([&] { user_test_set(dir + "/nope.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/nope.csv") && has(msg, "no such test set file")) << msg;
}

TEST(UserTestSet, BadHeaderNamesFileAndLine) {
  const std::string dir = temp_dir("header");
  write_text(dir + "/bad.csv", "\n# no\nframe,x,z\n0,0,1\n");
  const std::string msg = error_of([&] { user_test_set(dir + "/bad.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/bad.csv:2") && has(msg, "expected the header")) << msg;
}

TEST(UserTestSet, BadNumberNamesFileAndLine) {
  const std::string dir = temp_dir("number");
  write_text(dir + "/g.csv", "frame,stick_x,stick_z,gait,facing_x,facing_z\n0,0,1,walk,0,1\n1,0,1x,walk,0,1\n");
  std::string msg = error_of([&] { user_test_set(dir + "/g.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/g.csv:3") && has(msg, "stick_z") && has(msg, "'1x'")) << msg;
  // The same in a `controls` CSV, and a row with two gait classes.
  const TestSet set = scripted_test_set("run");
  std::string text = controls_csv(set.controls);
  const size_t line3 = text.find('\n', text.find('\n', text.find('\n') + 1) + 1) + 1;  // start of line 4
  std::string broken = text;
  broken.replace(broken.find(',', line3), 1, ",nan_");
  write_text(dir + "/c.csv", broken);
  msg = error_of([&] { user_test_set(dir + "/c.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/c.csv:4") && has(msg, "path_x")) << msg;
  write_text(dir + "/d.csv", text.substr(0, line3) + "2,0,0,0,1,1,0,0,1,0,1,0,0,1\n");
  msg = error_of([&] { user_test_set(dir + "/d.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/d.csv:4") && has(msg, "both 1")) << msg;
}

TEST(UserTestSet, TurnsOutsideTheFramesNameTheTurnsFileAndLine) {
  const std::string dir = temp_dir("turns");
  const TestSet set = scripted_test_set("run");
  write_control_csv(dir + "/r.csv", set.controls);
  const int n = set.controls.num_frames();
  write_text(dir + "/r.turns.csv", "turn,start,end,label\n0,10,20,a\n1," + std::to_string(n - 5) + "," +
                                       std::to_string(n + 3) + ",late\n");
  std::string msg = error_of([&] { user_test_set(dir + "/r.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/r.turns.csv:3") && has(msg, "inside the set's " + std::to_string(n) + " frames")) << msg;
  write_text(dir + "/r.turns.csv", "turn,start,end,label\n0,10,20,a\n1,15,30,overlap\n");
  msg = error_of([&] { user_test_set(dir + "/r.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/r.turns.csv:3") && has(msg, "before the previous turn ends")) << msg;
  write_text(dir + "/r.turns.csv", "turn,begin,end,label\n");
  msg = error_of([&] { user_test_set(dir + "/r.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/r.turns.csv:1") && has(msg, "turn,start,end,label")) << msg;
  write_text(dir + "/r.turns.csv", "turn,start,end,label\n0,ten,20,a\n");
  msg = error_of([&] { user_test_set(dir + "/r.csv", SimulationOptions{}, 60.0f); });
  EXPECT_TRUE(has(msg, dir + "/r.turns.csv:2") && has(msg, "column start")) << msg;
  // A header alone: a set without turns (no responsiveness), not an error.
  write_text(dir + "/r.turns.csv", "turn,start,end,label\n");
  EXPECT_TRUE(user_test_set(dir + "/r.csv", SimulationOptions{}, 60.0f).turns.empty());
}

TEST(UserTestSet, ARateOtherThanTheDatabasesIsRefused) {
  const std::string dir = temp_dir("rate");
  write_control_csv(dir + "/r.csv", scripted_test_set("run").controls);
  const std::string msg = error_of([&] { user_test_set(dir + "/r.csv", SimulationOptions{}, 60.0f, 30.0f); });
  EXPECT_TRUE(has(msg, dir + "/r.csv") && has(msg, "recorded at 30 Hz") && has(msg, "database runs at 60 Hz")) << msg;
  EXPECT_EQ(user_test_set(dir + "/r.csv", SimulationOptions{}, 30.0f, 30.0f).controls.fps, 30.0f);
}

// reproduce.test_sets takes paths beside names: relative to the config, read
// (and refused) at load, named by their stem.
TEST(UserTestSet, ReproduceSettingsAcceptPaths) {
  const std::string dir = temp_dir("settings");
  write_control_csv(dir + "/mine.csv", scripted_test_set("walk").controls);
  const std::string base = "seeds: [1]\nrecorded_walk: x.bin\n";
  ReproduceSettings s =
      ReproduceSettings::from_yaml(YamlMap::load_string(base + "test_sets: [walk, mine.csv]\n", "cfg"), dir);
  ASSERT_EQ(s.test_sets.size(), 2u);
  EXPECT_EQ(s.test_sets[1], dir + "/mine.csv");
  std::string msg = error_of(
      [&] { ReproduceSettings::from_yaml(YamlMap::load_string(base + "test_sets: [gone.csv]\n", "cfg"), dir); });
  EXPECT_TRUE(has(msg, dir + "/gone.csv")) << msg;
  write_control_csv(dir + "/walk.csv", scripted_test_set("walk").controls);
  msg = error_of(
      [&] { ReproduceSettings::from_yaml(YamlMap::load_string(base + "test_sets: [walk.csv]\n", "cfg"), dir); });
  EXPECT_TRUE(has(msg, "like the built-in set")) << msg;
  std::filesystem::create_directories(dir + "/b");
  write_control_csv(dir + "/b/mine.csv", scripted_test_set("walk").controls);
  msg = error_of([&] {
    ReproduceSettings::from_yaml(YamlMap::load_string(base + "test_sets: [mine.csv, b/mine.csv]\n", "cfg"), dir);
  });
  EXPECT_TRUE(has(msg, "two test sets are named 'mine'")) << msg;
}

}  // namespace
}  // namespace trajaug
