// The report page (report/reproduce_report.h, report/player_page.h): what
// report.html holds and links, the clips it picks, and the page without three.js.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>

#include "motion/file_io.h"
#include "report/player_clip.h"
#include "report/player_page.h"
#include "report/reproduce_report.h"
#include "tests/error_of.h"

namespace trajaug {
namespace {

namespace fs = std::filesystem;
using test_fixture::error_of;
using test_fixture::has;

void write(const std::string& path, const std::string& text) { write_file_atomic(path, text); }

PlayerClip clip(const std::string& dataset, const std::string& controller, const std::string& set) {
  PlayerClip c;
  c.label = dataset + " " + controller;
  c.group = set;
  c.dataset = dataset;
  c.controller = controller;
  c.frames = 3;
  c.joint_names = {"Simulation", "Hips"};
  c.parents = {-1, 0};
  c.positions.assign(6, Vec3(0.0f, 0.5f, 0.0f));
  c.responsiveness_s = std::numeric_limits<double>::quiet_NaN();
  return c;
}

// A reproduce folder: table1.md, figures, and clips of two sets, of the
// first seed and another one, one whose run failed since (no .json).
std::string reproduce_folder() {
  // One folder per test and process: ctest runs the tests of this file side by side.
  const std::string dir = ::testing::TempDir() + "/trajaug_report_test_" +
                          ::testing::UnitTest::GetInstance()->current_test_info()->name() + "_" +
                          std::to_string(::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir + "/eval");
  fs::create_directories(dir + "/figures");
  write(dir + "/table1.md", "# Table 1\n\n| Dataset | FS walk |\n|---|---|\n| TrajAug | 0.0109 \xe2\x9c\x97 1/3 |\n");
  write(dir + "/figures/eval_walk.png", "png");
  write(dir + "/figures/test_sets.png", "png");
  auto add = [&](const std::string& id, const PlayerClip& c, uint64_t seed, bool json) {
    const std::string stem = dir + "/eval/" + id + "." + c.controller + ".seed" + std::to_string(seed) + "." + c.group;
    write_player_clip_file(stem + ".clip.js", c);
    if (json) write(stem + ".json", "{}\n");
  };
  add("trajaug", clip("TrajAug", "lmm", "walk"), 1, true);
  add("original", clip("Original", "lmm", "walk"), 1, true);
  add("original", clip("Original", "mann", "walk"), 1, true);
  add("original", clip("Original", "mann", "run"), 1, true);
  add("manual", clip("Manual", "mann", "walk"), 2, true);   // another seed
  add("manual", clip("Manual", "lmm", "walk"), 1, false);  // its run failed since
  return dir;
}

struct ThreeJs {  // $TRAJAUG_THREE_JS for one test
  explicit ThreeJs(const std::string& path) { setenv("TRAJAUG_THREE_JS", path.c_str(), 1); }
  ~ThreeJs() { unsetenv("TRAJAUG_THREE_JS"); }
};

TEST(ReproduceReport, TableFiguresAndTheClipsOfTheFirstSeedInOrder) {
  const std::string dir = reproduce_folder();
  const std::string three = dir + "/three.cjs";
  write(three, "exports.REVISION = '170';\n");
  ThreeJs env(three);
  write_reproduce_report(dir, ReportLayout{{"walk", "run"}, {"mann", "lmm"}, {"Original", "Manual", "TrajAug"}, 1});
  const std::string html = read_text_file(dir + "/report.html", 1 << 20);
  EXPECT_TRUE(has(html, "<td>0.0109 \xe2\x9c\x97 1/3</td>"));  // Table 1 as table1.md has it
  EXPECT_LT(html.find("figures/test_sets.png"), html.find("figures/eval_walk.png"));
  // Sets in layout order, then controllers (rows), then datasets (columns); seed 2 and the failed run left out.
  const std::vector<std::string> order = {"eval/original.mann.seed1.walk.clip.js", "eval/original.lmm.seed1.walk.clip.js",
                                          "eval/trajaug.lmm.seed1.walk.clip.js", "eval/original.mann.seed1.run.clip.js"};
  size_t at = 0;
  for (const std::string& s : order) {
    const size_t next = html.find("<script src=\"" + s + "\">");
    ASSERT_NE(next, std::string::npos) << s;
    EXPECT_GT(next, at) << s;
    at = next;
  }
  EXPECT_FALSE(has(html, "seed2"));
  EXPECT_FALSE(has(html, "manual.lmm"));
  EXPECT_TRUE(has(html, "{groups: [\"walk\", \"run\"], columns: 3}"));
  EXPECT_TRUE(has(read_text_file(dir + "/player/three.js", 1 << 20), "self.THREE = exports;"));
  EXPECT_TRUE(fs::exists(dir + "/player/player.js"));
  EXPECT_TRUE(fs::exists(dir + "/player/player.css"));
}

TEST(ReproduceReport, WithoutThreeJsThePageSaysSoAndKeepsTheTable) {
  const std::string dir = reproduce_folder();
  ThreeJs env(dir + "/no/three.cjs");
  write_reproduce_report(dir, ReportLayout{{"walk"}, {"mann"}, {"Original"}, 1});
  const std::string html = read_text_file(dir + "/report.html", 1 << 20);
  EXPECT_TRUE(has(html, "The player is missing: player: three.js is not at " + dir + "/no/three.cjs"));
  EXPECT_TRUE(has(html, "scripts/setup.sh"));
  EXPECT_TRUE(has(html, "<h1>Table 1</h1>"));
  EXPECT_FALSE(has(html, "player.js"));
  EXPECT_TRUE(fs::exists(dir + "/player/player.css"));
  // `trajaug view` refuses instead.
  EXPECT_TRUE(has(error_of([&] { write_player_page(dir + "/v/index.html", PlayerPage{}); }), "three.js is not at"));
}

TEST(ReproduceReport, LayoutFromTable1Json) {
  const std::string dir = reproduce_folder();
  write(dir + "/table1.json", "{\n  \"format\": \"trajaug-table1\", \"seeds\": [1, 2],\n  \"datasets\": [\"Original\"], "
                              "\"controllers\": [\"mann\"], \"test_sets\": [\"run\", \"walk\"]\n}\n");
  ThreeJs env(dir + "/no/three.cjs");
  write_reproduce_report(dir);
  const std::string html = read_text_file(dir + "/report.html", 1 << 20);
  EXPECT_TRUE(has(html, "seed 1, full budget"));
  write(dir + "/table1.json", "{\"datasets\": [\"Original\"]}\n");
  EXPECT_TRUE(has(error_of([&] { write_reproduce_report(dir); }), "table1.json: expected a reproduce folder's"));
}

}  // namespace
}  // namespace trajaug
