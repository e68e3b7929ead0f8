// `trajaug view` (commands/view_command.cpp) called as a function: what it
// writes for a .tadb range and a clip file, and how it refuses bad arguments.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "commands/commands.h"
#include "commands/config.h"
#include "motion/file_io.h"
#include "motion/tadb_io.h"
#include "report/player_clip.h"
#include "tests/error_of.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;
namespace fs = std::filesystem;

struct ViewFixture : ::testing::Test {
  void SetUp() override {
    // One folder per test and process: ctest runs this file's tests side by side.
    dir = (fs::temp_directory_path() / ("trajaug_view_command_" +
                                        std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) +
                                        "_" + std::to_string(::getpid())))
              .string();
    fs::remove_all(dir);
    fs::create_directories(dir);
    db = dir + "/db.tadb";
    save_tadb(db, test_fixture::procedural_database(0.3, 2.0));
    const std::string three = dir + "/three.cjs";
    write_file_atomic(three, "exports.REVISION = '170';\n", 26);
    setenv("TRAJAUG_THREE_JS", three.c_str(), 1);
  }
  void TearDown() override {
    unsetenv("TRAJAUG_THREE_JS");
    fs::remove_all(dir);
  }
  std::string view_error(const std::vector<std::string>& files) {
    return error_of([&] { run_view(ViewArgs{files, dir + "/out", "", ""}, Config{}); });
  }
  std::string dir, db;
};

TEST_F(ViewFixture, WritesThePageAClipPerFileAndReadsClipsBack) {
  run_view(ViewArgs{{db + ":1:10-70", db}, dir + "/out", "", ""}, Config{});
  const std::string html = read_text_file(dir + "/out/index.html", 1 << 20);
  EXPECT_TRUE(has(html, "<script src=\"clips/00.clip.js\"></script>\n<script src=\"clips/01.clip.js\"></script>"));
  EXPECT_TRUE(fs::exists(dir + "/out/player/three.js"));
  const PlayerClip a = read_player_clip_file(dir + "/out/clips/00.clip.js");
  EXPECT_EQ(a.frames, 60);
  EXPECT_TRUE(has(a.label, "db.tadb range 1"));
  const PlayerClip b = read_player_clip_file(dir + "/out/clips/01.clip.js");
  const MotionDatabase d = load_tadb(db);
  EXPECT_EQ(b.frames, d.ranges[0].length());  // no range: range 0, whole
  // A clip file is an input too (reproduce's eval/ clips).
  run_view(ViewArgs{{dir + "/out/clips/00.clip.js"}, dir + "/again", "", ""}, Config{});
  EXPECT_EQ(read_player_clip_file(dir + "/again/clips/00.clip.js").positions, a.positions);
}

TEST_F(ViewFixture, RefusesBadRangesAndFiles) {
  EXPECT_TRUE(has(view_error({db + ":9"}), "range 9 of a database with 2 ranges"));
  EXPECT_TRUE(has(view_error({db + ":x"}), "the range 'x' is not a non-negative integer"));
  EXPECT_TRUE(has(view_error({db + ":0:5"}), "frames '5' are not FIRST-END"));
  EXPECT_TRUE(has(view_error({db + ":0:50-20"}), "frames 50 to 20 of range 0"));
  EXPECT_TRUE(has(view_error({db + ":0:0-999999"}), "expected 0 <= FIRST < END <="));
  EXPECT_TRUE(has(view_error({dir + "/missing.bvh"}), "missing.bvh"));
  EXPECT_TRUE(has(view_error({}), "give FILES"));
  EXPECT_TRUE(has(error_of([&] { run_view(ViewArgs{{db}, "", "", dir}, Config{}); }), "--report DIR takes no FILES"));
  EXPECT_FALSE(fs::exists(dir + "/out/index.html"));
}

}  // namespace
}  // namespace trajaug
