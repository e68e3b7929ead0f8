// The subcommands as plain functions (commands/commands.h): called directly,
// without spawning the binary.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "commands/commands.h"
#include "commands/config.h"
#include "commands/stages.h"
#include "control/control_generator.h"
#include "motion/file_io.h"
#include "motion/tadb_io.h"
#include "tests/error_of.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;
namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  const std::string dir = (fs::temp_directory_path() / ("trajaug_commands_" + name)).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

TEST(Config, ParsesEverySectionOnceAndNamesAnUnknownOne) {
  const std::string dir = temp_dir("config");
  const Config c = Config::load(write_text(dir + "/c.yaml", "controls:\n  window_min_frames: 130\n"
                                                            "mann:\n  experts: 4\n"));
  EXPECT_EQ(c.controls.window_min_frames, 130);
  EXPECT_EQ(c.mann.experts, 4);
  EXPECT_FALSE(c.reproduce.has_value());
  EXPECT_EQ(c.section_text("mann"), "mann:\n" + c.yaml.map("mann").dump());

  const std::string bad = write_text(dir + "/bad.yaml", "import:\n  fps: 60\nmannn:\n  experts: 4\n");
  const std::string e = error_of([&] { Config::load(bad); });
  EXPECT_TRUE(has(e, "mannn")) << e;
  EXPECT_TRUE(has(e, "bad.yaml")) << e;
  // A bad value inside a section that this run would not use is still refused.
  const std::string bad_value = write_text(dir + "/v.yaml", "phases:\n  epochs: -3\n");
  EXPECT_TRUE(has(error_of([&] { Config::load(bad_value); }), "epochs"));
}

TEST(Config, NoFileMeansDefaults) {
  const Config c = Config::load("");
  EXPECT_TRUE(c.path.empty());
  EXPECT_EQ(c.mann.experts, MannTrainOptions{}.experts);
  EXPECT_EQ(c.threads, 1);
}

TEST(Commands, ParseSeeds) {
  EXPECT_EQ(parse_seeds("1,2,3"), (std::vector<uint64_t>{1, 2, 3}));
  EXPECT_TRUE(parse_seeds("").empty());
  EXPECT_TRUE(has(error_of([] { parse_seeds("1,2,"); }), "trailing comma"));
  EXPECT_TRUE(has(error_of([] { parse_seeds("1,x"); }), "'x'"));
  EXPECT_TRUE(has(error_of([] { parse_seeds("1,,2"); }), "found ''"));
}

TEST(Commands, ControlsWritesTheGeneratedTrajectoryOfTheConfig) {
  const std::string dir = temp_dir("controls");
  Config c = Config::load(write_text(dir + "/c.yaml", "controls:\n  seed: 7\n  window_min_frames: 120\n"
                                                      "  window_max_frames: 240\n"));
  run_controls(ControlsArgs{dir + "/a.csv", "", "", ""}, c);
  // The same function the library offers, with the same options, writes the same bytes.
  write_controls_csv(dir + "/b.csv", generate_controls_detailed(c.controls).trajectory);
  EXPECT_EQ(read_text_file(dir + "/a.csv", 1 << 26), read_text_file(dir + "/b.csv", 1 << 26));
  // A test set goes with its marked turns beside it.
  run_controls(ControlsArgs{dir + "/walk.csv", "", "walk", ""}, c);
  EXPECT_TRUE(fs::exists(dir + "/walk.turns.csv"));
  EXPECT_TRUE(has(error_of([&] { run_controls(ControlsArgs{dir + "/no/such/x.csv", "", "", ""}, c); }),
                  "does not exist"));
}

TEST(Commands, TestSetChoiceNamesWhatIsMissing) {
  const Config c = Config::load("");
  EXPECT_EQ(choose_test_set(c, "strafe", "", 60.0f).name, "strafe");
  EXPECT_TRUE(has(error_of([&] { choose_test_set(c, "recorded-walk", "", 60.0f); }), "--recorded"));
  const std::string rec = std::string(TRAJAUG_SOURCE_DIR) + "/data/holden-lmm/simulation_walk.bin";
  EXPECT_TRUE(has(error_of([&] { choose_test_set(c, "recorded-walk", rec, 30.0f); }), "60 Hz"));
  EXPECT_TRUE(has(error_of([&] { choose_test_set(c, "walk", "", 60.0f, 30.0f); }), "--test-set-fps"));
  EXPECT_TRUE(has(error_of([&] { choose_test_set(c, "jog", "", 60.0f); }), "jog"));
}

TEST(Commands, ReproduceNeedsAConfigFile) {
  const std::string e = error_of([] { run_reproduce_command(ReproduceArgs{}, Config::load("")); });
  // A build with LibTorch asks for the preset; one without says it cannot train.
  EXPECT_TRUE(has(e, "--config") || has(e, "no LibTorch")) << e;
}

}  // namespace
}  // namespace trajaug
