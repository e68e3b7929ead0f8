#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "tests/cli/cli_run.h"
#include "tests/fixtures.h"

#include <yaml-cpp/yaml.h>  // reads the JSON of reproduce --plan

namespace {

using trajaug_test::CliRun;
using trajaug_test::binary;
using trajaug_test::run;

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("trajaug_cli_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

TEST(Cli, VersionAndHelp) {
  const CliRun v = run("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.output.find("trajaug "), std::string::npos);
  const CliRun h = run("--help");
  EXPECT_EQ(h.code, 0);
  for (const char* sub : {"synth-capture", "import", "info", "export"}) {
    EXPECT_NE(h.output.find(sub), std::string::npos) << sub;
  }
}

// Exit codes: 0 success, 2 a usage error (CLI11), 1 bad input (trajaug::Error),
// 3 an internal error; a crash is a signal, which the shell run() goes through
// reports as 128 + the signal (134 for an abort). The tests assert the exact
// code, so a crash never passes for a refusal.
TEST(Cli, NoSubcommandIsAUsageError) { EXPECT_EQ(run("").code, 2); }

TEST(Cli, UnknownConfigKeyNamesKeyAndFile) {
  const std::string dir = temp_dir("cfg");
  const std::string cfg = dir + "/bad.yaml";
  std::ofstream(cfg) << "import:\n  fps: 60\n  mirorr: true\n";
  const CliRun r = run("--config " + cfg + " info " + cfg);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("mirorr"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("bad.yaml"), std::string::npos) << r.output;
}

TEST(Cli, OutOfRangeConfigValueIsRefused) {
  const std::string dir = temp_dir("range");
  const std::string cfg = dir + "/range.yaml";
  std::ofstream(cfg) << "import:\n  fps: -5\n";
  const CliRun r = run("--config " + cfg + " import " + dir + " --profile lafan1 --out " + dir + "/x.tadb");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("import.fps"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.tadb"));
}

}  // namespace

namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Two reproduce folders hold the same bytes in every file of `a` (the logs
// aside; table1.md and report.html show the wall time, report.html the
// folder's name; table1.json is compared without its wall_s). Returns how
// many files were compared. (Its callers need LibTorch: unused without it.)
[[maybe_unused]] int expect_same_outputs(const std::string& a, const std::string& b, const std::string& what) {
  int compared = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = std::filesystem::relative(e.path(), a).string();
    if (rel.rfind("logs/", 0) == 0 || rel == "table1.md" || rel == "table1.json" || rel == "report.html") continue;
    if (!std::filesystem::exists(b + "/" + rel)) {
      ADD_FAILURE() << rel << " is missing " << what;
      continue;
    }
    EXPECT_EQ(read_all(e.path().string()), read_all(b + "/" + rel)) << rel << " differs " << what;
    ++compared;
  }
  auto without_wall = [](std::string text) {
    const size_t at = text.find("\"wall_s\": ");
    return at == std::string::npos ? text : text.erase(at, text.find(',', at) - at);
  };
  EXPECT_EQ(without_wall(read_all(a + "/table1.json")), without_wall(read_all(b + "/table1.json"))) << what;
  return compared;
}

// The procedural capture, imported mirrored: the issue's end-to-end command line.
TEST(CliPipeline, SynthImportInfoShowsTheForwardBias) {
  const std::string dir = temp_dir("pipeline");
  const CliRun s = run("--threads 3 synth-capture --out " + dir + "/cap --seed 2 --minutes 2");
  ASSERT_EQ(s.code, 0) << s.output;
  for (const char* take : {"walk1_subject5", "run1_subject5", "pushAndStumble1_subject5"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/cap/" + take + ".bvh")) << take;
    EXPECT_TRUE(std::filesystem::exists(dir + "/cap/" + take + ".contacts.csv")) << take;
  }
  const CliRun i = run("--threads 3 import " + dir + "/cap --profile lafan1 --mirror --out " + dir + "/s.tadb");
  ASSERT_EQ(i.code, 0) << i.output;
  const CliRun info = run("info " + dir + "/s.tadb");
  ASSERT_EQ(info.code, 0) << info.output;
  EXPECT_NE(info.output.find("3 original, 3 mirrored"), std::string::npos) << info.output;
  // "  forward     N  P% ###": the forward share must dominate.
  const auto pos = info.output.find("  forward");
  ASSERT_NE(pos, std::string::npos) << info.output;
  const std::string row = info.output.substr(pos, info.output.find('\n', pos) - pos);
  const double pct = std::stod(row.substr(row.find('%') - 5, 5));
  EXPECT_GT(pct, 80.0) << row;
  EXPECT_LT(pct, 90.0) << row;

  // Same seed, same bytes, on 3 threads and on 1 (explicit counts: the default,
  // all cores, is 1 on a one-core machine).
  const CliRun s2 = run("--threads 1 synth-capture --out " + dir + "/cap2 --seed 2 --minutes 2");
  ASSERT_EQ(s2.code, 0);
  EXPECT_EQ(read_all(dir + "/cap/walk1_subject5.bvh"), read_all(dir + "/cap2/walk1_subject5.bvh"));
  const CliRun i2 = run("--threads 1 import " + dir + "/cap2 --profile lafan1 --mirror --out " + dir + "/s2.tadb");
  ASSERT_EQ(i2.code, 0);
  EXPECT_EQ(read_all(dir + "/s.tadb"), read_all(dir + "/s2.tadb"));

  // Exports: Holden database.bin and one BVH per range, which info can read.
  const CliRun h = run("export " + dir + "/s.tadb --holden " + dir + "/database.bin");
  ASSERT_EQ(h.code, 0) << h.output;
  EXPECT_GT(std::filesystem::file_size(dir + "/database.bin"), 1000u);
  const CliRun b = run("export " + dir + "/s.tadb --bvh " + dir + "/bvh");
  ASSERT_EQ(b.code, 0) << b.output;
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/bvh")) files += e.path().extension() == ".bvh";
  EXPECT_EQ(files, 6);
  const CliRun bi = run("info " + dir + "/cap/run1_subject5.bvh");
  EXPECT_EQ(bi.code, 0);
  EXPECT_NE(bi.output.find("labels with profile 'lafan1'"), std::string::npos) << bi.output;
}

struct BadBvh {
  const char* name;
  std::string text;
  int line;
  const char* phrase;
};

std::string good_bvh() {
  return "HIERARCHY\n"                                                                  // 1
         "ROOT Hips\n"                                                                  // 2
         "{\n"                                                                          // 3
         "  OFFSET 0 0 0\n"                                                             // 4
         "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"   // 5
         "  JOINT Leg\n"                                                                // 6
         "  {\n"                                                                        // 7
         "    OFFSET 0 -40 0\n"                                                         // 8
         "    CHANNELS 3 Zrotation Yrotation Xrotation\n"                               // 9
         "    End Site\n"                                                               // 10
         "    {\n"                                                                      // 11
         "      OFFSET 0 -40 0\n"                                                       // 12
         "    }\n"                                                                      // 13
         "  }\n"                                                                        // 14
         "}\n"                                                                          // 15
         "MOTION\n"                                                                     // 16
         "Frames: 2\n"                                                                  // 17
         "Frame Time: 0.033333\n"                                                       // 18
         "0 90 0 0 0 0 0 0 0\n"                                                         // 19
         "1 90 0 0 0 0 0 0 0\n";                                                        // 20
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const auto p = s.find(from);
  if (p != std::string::npos) s.replace(p, from.size(), to);
  return s;
}

// Each malformed input of the issue's list: one line naming file and line, exit
// code 1, and no output file.
TEST(CliErrors, MalformedBvhGivesOneLineErrorAndNoOutput) {
  const std::string g = good_bvh();
  const std::vector<BadBvh> cases = {
      {"empty", "", 1, "empty file"},
      {"no_hierarchy", replace(g, "HIERARCHY\n", "HIERARCH\n"), 1, "HIERARCHY"},
      {"no_motion", replace(g, "MOTION\n", "MOTON\n"), 16, "MOTION"},
      {"unbalanced", replace(g, "  }\n}\nMOTION", "  }\nMOTION"), 15, "unbalanced"},
      {"bad_channel", replace(g, "CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"), 9, "unknown channel"},
      {"duplicate_joint", replace(g, "JOINT Leg", "JOINT Hips"), 6, "duplicate joint"},
      {"bad_frames", replace(g, "Frames: 2", "Frames: two"), 17, "Frames:"},
      {"missing_frames", replace(g, "Frames: 2\n", ""), 17, "Frames:"},
      {"zero_frame_time", replace(g, "Frame Time: 0.033333", "Frame Time: 0"), 18, "positive"},
      {"negative_frame_time", replace(g, "Frame Time: 0.033333", "Frame Time: -0.03"), 18, "positive"},
      {"missing_frame_time", replace(g, "Frame Time: 0.033333", "Frame Time:"), 18, "no value"},
      {"too_few", replace(g, "1 90 0 0 0 0 0 0 0\n", "1 90 0 0 0 0 0 0\n"), 20, "too few"},
      {"too_many", replace(g, "1 90 0 0 0 0 0 0 0\n", "1 90 0 0 0 0 0 0 0 0\n"), 20, "too many"},
      {"fewer_lines", replace(g, "Frames: 2", "Frames: 3"), 17, "fewer frame lines"},
      {"more_lines", g + "2 90 0 0 0 0 0 0 0\n", 21, "more frame lines"},
      {"non_numeric", replace(g, "1 90 0 0", "1 9x0 0 0"), 20, "expected a number"},
      {"nan", replace(g, "1 90 0 0", "1 nan 0 0"), 20, "not finite"},
      {"inf", replace(g, "1 90 0 0", "1 inf 0 0"), 20, "not finite"},
  };
  const std::string dir = temp_dir("bad");
  for (const BadBvh& c : cases) {
    const std::string file = dir + "/" + c.name + ".bvh";
    std::ofstream(file, std::ios::binary) << c.text;
    const std::string out = dir + "/" + c.name + ".tadb";
    const CliRun r = run("import " + file + " --profile lafan1 --out " + out);
    EXPECT_EQ(r.code, 1) << c.name << ": " << r.output;
    const std::string where = file + ":" + std::to_string(c.line) + ":";
    EXPECT_NE(r.output.find(where), std::string::npos) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.phrase), std::string::npos) << c.name << ": " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << c.name << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << c.name;
    const CliRun i = run("info " + file);
    EXPECT_EQ(i.code, 1) << c.name;
  }
}

TEST(CliErrors, CorruptDatabaseIsRefusedByInfoAndExport) {
  const std::string dir = temp_dir("corrupt");
  ASSERT_EQ(run("synth-capture --out " + dir + "/cap --minutes 0.5 --seed 5").code, 0);
  ASSERT_EQ(run("import " + dir + "/cap --profile lafan1 --out " + dir + "/s.tadb").code, 0);
  std::string bytes = read_all(dir + "/s.tadb");
  bytes[bytes.size() / 2] ^= 0x40;
  std::ofstream(dir + "/bad.tadb", std::ios::binary) << bytes;
  const CliRun i = run("info " + dir + "/bad.tadb");
  EXPECT_EQ(i.code, 1);
  EXPECT_NE(i.output.find("bad.tadb"), std::string::npos) << i.output;
  EXPECT_NE(i.output.find("CRC"), std::string::npos) << i.output;
  const CliRun e = run("export " + dir + "/bad.tadb --holden " + dir + "/out.bin");
  EXPECT_EQ(e.code, 1);
  EXPECT_FALSE(std::filesystem::exists(dir + "/out.bin"));
}

TEST(CliErrors, ImportOfAnUnknownProfileNamesTheChoices) {
  const std::string dir = temp_dir("profile");
  std::ofstream(dir + "/a.bvh") << good_bvh();
  const CliRun r = run("import " + dir + "/a.bvh --profile nosuch --out " + dir + "/a.tadb");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("lafan1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cmu"), std::string::npos) << r.output;
}

}  // namespace

namespace {

TEST(CliErrors, UsageErrorsExitWithTwo) {
  EXPECT_EQ(run("import").code, 2);
  EXPECT_EQ(run("--threads -3 info x").code, 2);
  EXPECT_EQ(run("nosuchcommand").code, 2);
}

TEST(CliPipeline, HoldenDatabaseImportsBack) {
  const std::string dir = temp_dir("holden");
  ASSERT_EQ(run("synth-capture --out " + dir + "/cap --minutes 0.5 --seed 9").code, 0);
  ASSERT_EQ(run("import " + dir + "/cap --profile lafan1 --out " + dir + "/a.tadb").code, 0);
  ASSERT_EQ(run("export " + dir + "/a.tadb --holden " + dir + "/database.bin").code, 0);
  const CliRun r = run("import " + dir + "/database.bin --holden --profile lafan1 --out " + dir + "/b.tadb");
  ASSERT_EQ(r.code, 0) << r.output;
  const CliRun a = run("info " + dir + "/a.tadb"), b = run("info " + dir + "/b.tadb");
  // Same frames, gait histogram and contacts; ranges lose their names in that format.
  auto from = [](const std::string& s, const char* key) { return s.substr(s.find(key)); };
  EXPECT_EQ(from(a.output, "gait (by frames)"), from(b.output, "gait (by frames)"));
  // Without names for a profile other than lafan1, the import asks for them.
  const CliRun c = run("import " + dir + "/database.bin --holden --profile cmu --out " + dir + "/c.tadb");
  EXPECT_EQ(c.code, 1);
  EXPECT_NE(c.output.find("--names-from"), std::string::npos) << c.output;
}

TEST(CliPipeline, InfoOnAShortBvhStillSummarises) {
  const std::string dir = temp_dir("short");
  std::ofstream(dir + "/short.bvh") << good_bvh();
  const CliRun r = run("info " + dir + "/short.bvh --profile " + std::string(TRAJAUG_SOURCE_DIR) +
                       "/tests/data/two_joint_profile.yaml");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("2 frames"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("no labels"), std::string::npos) << r.output;
}

}  // namespace

namespace {

TEST(CliPipeline, ControlsAndAugmentWithTheTinyPreset) {
  const std::string dir = temp_dir("augment");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  const CliRun c = run("--config " + cfg + " controls --out " + dir + "/controls.csv --plot-data " + dir + "/fig");
  ASSERT_EQ(c.code, 0) << c.output;
  const std::string csv = read_all(dir + "/controls.csv");
  EXPECT_EQ(csv.substr(0, csv.find('\n')).find("frame,path_x"), 0u) << csv.substr(0, 200);
  EXPECT_TRUE(std::filesystem::exists(dir + "/fig.segments.csv"));
  EXPECT_EQ(read_all(dir + "/controls.csv"), read_all(dir + "/fig.csv"));
  ASSERT_EQ(run("--config " + cfg + " synth-capture --out " + dir + "/cap").code, 0);
  ASSERT_EQ(run("--config " + cfg + " import " + dir + "/cap --profile lafan1 --out " + dir + "/src.tadb").code, 0);
  const CliRun a = run("--threads 3 --config " + cfg + " augment --source " + dir + "/src.tadb --out " + dir + "/aug.tadb");
  ASSERT_EQ(a.code, 0) << a.output;
  EXPECT_NE(a.output.find("source:"), std::string::npos);
  EXPECT_NE(a.output.find("gait x direction of travel"), std::string::npos) << a.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/aug.tadb.controls.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/aug.tadb.cells.csv"));
  // The streamed output passes info.
  const CliRun i = run("info " + dir + "/aug.tadb");
  EXPECT_EQ(i.code, 0) << i.output;
  // Deterministic whatever the thread count (3 above, 1 here: explicit counts).
  ASSERT_EQ(run("--threads 1 --config " + cfg + " augment --source " + dir + "/src.tadb --out " + dir + "/aug1.tadb").code, 0);
  EXPECT_EQ(read_all(dir + "/aug.tadb"), read_all(dir + "/aug1.tadb"));
}

}  // namespace

namespace {

// A capture of one still pose imports (with a warning) even though its motion
// cannot normalise matching features.
TEST(CliPipeline, StillCaptureImportsWithoutFeatureStatistics) {
  const std::string dir = temp_dir("still");
  ASSERT_EQ(run("synth-capture --out " + dir + "/cap --minutes 0.5 --seed 3").code, 0);
  const std::string take = read_all(dir + "/cap/walk1_subject5.bvh");
  const std::string head = take.substr(0, take.find("MOTION"));
  const size_t ft = take.find("Frame Time:");
  const size_t first = take.find('\n', ft) + 1;
  const std::string row = take.substr(first, take.find('\n', first) - first);
  std::string still = head + "MOTION\nFrames: 20\nFrame Time: 0.033333\n";
  for (int i = 0; i < 20; ++i) still += row + "\n";
  std::ofstream(dir + "/still.bvh") << still;
  const CliRun r = run("import " + dir + "/still.bvh --profile lafan1 --out " + dir + "/still.tadb");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("no feature normalisation stored"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/still.tadb"));
}

}  // namespace

namespace {

// `train lmm` with the tiny preset on the embedded source: all three nets (and
// the compressor) train, the losses in the CSV logs fall, and the folder has
// the reference layout.
TEST(CliPipeline, TrainLmmWithTheTinyPreset) {
  const std::string dir = temp_dir("lmm");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  ASSERT_EQ(run("--config " + cfg + " synth-capture --out " + dir + "/cap").code, 0);
  ASSERT_EQ(run("--config " + cfg + " import " + dir + "/cap --profile lafan1 --out " + dir + "/src.tadb").code, 0);
  const CliRun t = run("--config " + cfg + " train lmm --db " + dir + "/src.tadb --out " + dir + "/lmm");
#ifdef TRAJAUG_HAVE_TORCH
  ASSERT_EQ(t.code, 0) << t.output;
  EXPECT_NE(t.output.find("final loss"), std::string::npos) << t.output;
  for (const char* f : {"decompressor.bin", "stepper.bin", "projector.bin", "features_norm.txt", "features.bin",
                        "latent.bin", "decompressor.ckpt"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/lmm/" + f)) << f;
  }
  for (const char* n : {"decompressor", "stepper", "projector"}) {
    // First and last rows of the loss log: the total (third column) falls.
    std::ifstream in(dir + "/lmm/" + n + "_loss.csv");
    std::string header, line, first, last;
    std::getline(in, header);
    EXPECT_EQ(header.rfind("step,lr,loss,", 0), 0u) << header;
    while (std::getline(in, line)) {
      if (first.empty()) first = line;
      last = line;
    }
    auto loss = [](const std::string& row) {
      const size_t a = row.find(',') + 1, b = row.find(',', a) + 1;
      return std::stod(row.substr(b, row.find(',', b) - b));
    };
    ASSERT_FALSE(first.empty()) << n;
    EXPECT_LT(loss(last), 0.7 * loss(first)) << n << ": " << first << " -> " << last;
  }
  // A resume of a finished run trains nothing and rewrites the same nets.
  const std::string before = read_all(dir + "/lmm/stepper.bin");
  const CliRun r = run("--config " + cfg + " train lmm --db " + dir + "/src.tadb --out " + dir + "/lmm --resume --only stepper");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(read_all(dir + "/lmm/stepper.bin"), before);
  EXPECT_EQ(run("--config " + cfg + " train lmm --db " + dir + "/src.tadb --out " + dir + "/x --only walker").code, 2);
#else
  EXPECT_EQ(t.code, 1);
  EXPECT_NE(t.output.find("no LibTorch"), std::string::npos) << t.output;
#endif
}

}  // namespace

namespace {

// `phases` with the tiny preset writes a database with phases that `info`
// summarises, and keeps its checkpoint in OUT.pae; `train mann` trains on it.
TEST(CliPipeline, PhasesAndMannWithTheTinyPreset) {
  const std::string dir = temp_dir("phases");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  ASSERT_EQ(run("--config " + cfg + " synth-capture --out " + dir + "/cap").code, 0);
  ASSERT_EQ(run("--config " + cfg + " import " + dir + "/cap --profile lafan1 --out " + dir + "/src.tadb").code, 0);
  const CliRun p = run("--config " + cfg + " phases --db " + dir + "/src.tadb --out " + dir + "/ph.tadb");
#ifdef TRAJAUG_HAVE_TORCH
  ASSERT_EQ(p.code, 0) << p.output;
  EXPECT_NE(p.output.find("phases: 5 channels"), std::string::npos) << p.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/ph.tadb.pae/pae.ckpt"));
  const CliRun i = run("info " + dir + "/ph.tadb");
  ASSERT_EQ(i.code, 0) << i.output;
  EXPECT_NE(i.output.find("channel 4"), std::string::npos) << i.output;
  const CliRun m = run("--config " + cfg + " train mann --db " + dir + "/ph.tadb --out " + dir + "/mann");
  ASSERT_EQ(m.code, 0) << m.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/mann/mann.bin"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/mann/mann_loss.csv"));
  // A database without phases is refused with the step to take.
  const CliRun no = run("--config " + cfg + " train mann --db " + dir + "/src.tadb --out " + dir + "/mann2");
  EXPECT_EQ(no.code, 1);
  EXPECT_NE(no.output.find("trajaug phases"), std::string::npos) << no.output;
#else
  EXPECT_EQ(p.code, 1);
  EXPECT_NE(p.output.find("no LibTorch"), std::string::npos) << p.output;
#endif
}

}  // namespace

namespace {

// `synth-capture --from-lmm` writes LaFAN1-form takes from the reference nets
// that import with the lafan1 profile; its options need --from-lmm.
TEST(CliPipeline, SynthCaptureFromTheReferenceNets) {
  const std::string dir = temp_dir("lmmcap");
  TRAJAUG_SKIP_WITHOUT_SHARED(trajaug::test_fixture::kReferenceNets);
  const std::string nets = trajaug::test_fixture::reference_nets();
  const CliRun c = run("synth-capture --from-lmm " + nets + " --out " + dir + "/cap --minutes 0.3 --takes 1 --seed 3");
  ASSERT_EQ(c.code, 0) << c.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/cap/lmm_loco01_subject5.bvh")) << c.output;
  EXPECT_TRUE(std::filesystem::exists(dir + "/cap/lmm_loco01_subject5.contacts.csv"));
  const CliRun i = run("import " + dir + "/cap --profile lafan1 --out " + dir + "/src.tadb");
  ASSERT_EQ(i.code, 0) << i.output;
  const CliRun bias = run("synth-capture --out " + dir + "/p --direction-bias 0.5");
  EXPECT_EQ(bias.code, 2) << bias.output;  // a usage error: the option needs --from-lmm
  EXPECT_NE(bias.output.find("--from-lmm"), std::string::npos) << bias.output;
  const CliRun missing = run("synth-capture --from-lmm " + dir + "/nowhere --out " + dir + "/q");
  EXPECT_EQ(missing.code, 2) << missing.output;  // a usage error: the folder does not exist
  EXPECT_NE(missing.output.find("nowhere"), std::string::npos) << missing.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/q"));
}

// `controls --test-set` writes a set and its marked turns; recorded sets need
// their recording; `eval` scores motion matching on a set.
TEST(CliPipeline, TestSetsAndEvalOfMotionMatching) {
  const std::string dir = temp_dir("eval");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  const CliRun c = run("controls --test-set strafe --out " + dir + "/strafe.csv");
  ASSERT_EQ(c.code, 0) << c.output;
  EXPECT_EQ(read_all(dir + "/strafe.turns.csv").rfind("turn,start,end,label\n0,", 0), 0u);
  const CliRun no = run("controls --test-set recorded-walk --out " + dir + "/rw.csv");
  EXPECT_EQ(no.code, 1);
  EXPECT_NE(no.output.find("--recorded"), std::string::npos) << no.output;
  const std::string rec = std::string(TRAJAUG_SOURCE_DIR) + "/data/holden-lmm/simulation_walk.bin";
  EXPECT_EQ(run("controls --test-set recorded-walk --recorded " + rec + " --out " + dir + "/rw.csv").code, 0);
  EXPECT_EQ(run("controls --test-set jog --out " + dir + "/j.csv").code, 1);
  ASSERT_EQ(run("--config " + cfg + " synth-capture --out " + dir + "/cap").code, 0);
  ASSERT_EQ(run("--config " + cfg + " import " + dir + "/cap --profile lafan1 --out " + dir + "/src.tadb").code, 0);
  const CliRun e = run("--config " + cfg + " eval --controller mm --model " + dir + "/src.tadb --test-set run --json " +
                       dir + "/run.json --path-csv " + dir + "/run.path.csv --bvh " + dir + "/bvh");
  ASSERT_EQ(e.code, 0) << e.output;
  EXPECT_NE(e.output.find("foot skating (Eq. 5)"), std::string::npos) << e.output;
  EXPECT_NE(read_all(dir + "/run.json").find("\"turns_completed\": "), std::string::npos);
  // Motion matching on its own data goes where the stick says: the gate passes it.
  EXPECT_NE(e.output.find("follows the stick: yes"), std::string::npos) << e.output;
  EXPECT_NE(read_all(dir + "/run.json").find("\"follow\": {\"follows\": true"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir + "/bvh/mm_run_r0.bvh"));
  // A learned controller needs the database of its skeleton.
  const CliRun m = run("eval --controller lmm --model " + dir + " --test-set walk");
  EXPECT_EQ(m.code, 1);
  EXPECT_NE(m.output.find("--db"), std::string::npos) << m.output;
}

// The tiny preset runs the whole chain: every cell of Table 1 is finite; the
// learning curve (every net also after half its budget) is in the table; two
// jobs and one give the same bytes; a rerun finds every stage current, and a
// change to the MANN section redoes the MANN training only.
TEST(CliPipeline, ReproduceWithTheTinyPreset) {
  const std::string dir = temp_dir("reproduce");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  const CliRun r = run("--config " + cfg + " reproduce --out " + dir + "/out --no-figures --jobs 2");
#ifdef TRAJAUG_HAVE_TORCH
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"table1.md", "table1.csv", "table1.json", "datasets/manual.tadb", "datasets/trajaug.tadb",
                        "phases/trajaug.tadb", "models/trajaug/seed1/mann/mann.bin", "models/manual/seed1/lmm/stepper.bin",
                        "models/trajaug/seed1/mann/p50/mann.bin", "models/manual/seed1/lmm_p50/stepper.bin",
                        "eval/original.lmm.seed1.p50.walk.json", "eval/trajaug.mann.seed1.p50.run.json",
                        "coverage/manual.coverage_density.csv", "test_sets/walk.turns.csv", "logs/mann_trajaug_seed1.log"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/out/" + f)) << f;
  }
  // Both stages ran at once at some point, and each running stage's lines
  // reach the terminal under its name.
  {
    bool two = false;  // a log line "...; running: A, B)"
    std::stringstream lines(r.output);
    for (std::string line; std::getline(lines, line);) {
      const size_t at = line.find("; running: ");
      two = two || (at != std::string::npos && line.find(", ", at) != std::string::npos);
    }
    EXPECT_TRUE(two) << r.output;
  }
  EXPECT_NE(r.output.find("[phases_trajaug] "), std::string::npos) << r.output;
  {
    const std::string json = read_all(dir + "/out/table1.json");
    EXPECT_NE(json.find("\"budget_fractions\": [0.5, 1]"), std::string::npos);
    EXPECT_NE(json.find("\"budget\": 0.5, \"runs\": 1"), std::string::npos);  // a curve point
    EXPECT_NE(json.find("\"network\": \"stepper\", \"seed\": 1, \"budget\": 0.5, \"iterations\": 50"),
              std::string::npos);
    EXPECT_NE(json.find("\"network\": \"mann\", \"seed\": 1, \"budget\": 1, \"iterations\": "), std::string::npos);
    EXPECT_NE(read_all(dir + "/out/table1.md").find("## Learning curves"), std::string::npos);
    // Every training stage records where it trained; one machine here, so the
    // table names one.
    EXPECT_NE(json.find("\"kernels\": \"cpu "), std::string::npos);
    EXPECT_EQ(json.find("\"kernels\": null"), std::string::npos);
    const std::string md = read_all(dir + "/out/table1.md");
    const size_t on = md.find("\nTrained on: cpu ");
    ASSERT_NE(on, std::string::npos) << md;
    const std::string line = md.substr(on + 1, md.find('\n', on + 1) - on - 1);
    EXPECT_NE(line.find("; OpenBLAS "), std::string::npos) << line;
    EXPECT_NE(line.find("; oneDNN "), std::string::npos) << line;
  }
  {
    // report.html plays every controller on every test set: one clip per
    // dataset x controller x set (the first seed, full budget), each listed.
    const std::string html = read_all(dir + "/out/report.html");
    int clips = 0;
    for (const char* d : {"original", "manual", "trajaug"}) {
      for (const char* c : {"mann", "lmm", "mm"}) {
        for (const char* set : {"walk", "strafe", "run"}) {
          const std::string clip = std::string("eval/") + d + "." + c + ".seed1." + set + ".clip.js";
          EXPECT_TRUE(std::filesystem::exists(dir + "/out/" + clip)) << clip;
          clips += html.find(clip) != std::string::npos;
        }
      }
    }
    EXPECT_EQ(clips, 27) << "report.html lists " << clips << " of the 27 clips";
    // In a real browser: every test set plays its 9 clips (tests/report/report_check.mjs),
    // where Chromium and the npm modules are installed (scripts/setup.sh); the
    // player's own browser test (ctest report_browser) says when they are not.
    const std::string src = TRAJAUG_SOURCE_DIR, modules = src + "/third_party/node/node_modules";
    if (std::filesystem::exists("/usr/bin/chromium") && std::filesystem::exists(modules + "/puppeteer-core") &&
        std::system("command -v node > /dev/null 2>&1") == 0) {
      const trajaug_test::CliRun b = trajaug_test::run_shell("node " + src + "/tests/report/report_check.mjs " + dir +
                                                             "/out/report.html 9 " + dir + " /usr/bin/chromium " + modules);
      EXPECT_EQ(b.code, 0) << b.output;
      EXPECT_NE(b.output.find("all checks passed"), std::string::npos) << b.output;
    } else {
      std::cout << "report.html not opened in a browser: no /usr/bin/chromium, node or " << modules << "\n";
    }
  }
  // One job: the same bytes in every file (the table's wall time aside:
  // table1.md and report.html show it, and report.html the folder's name).
  const CliRun one = run("--config " + cfg + " --log-level warn reproduce --out " + dir + "/one --no-figures --jobs 1");
  ASSERT_EQ(one.code, 0) << one.output;
  {
    EXPECT_GT(expect_same_outputs(dir + "/out", dir + "/one", "between --jobs 2 and 1"), 150);
    std::filesystem::remove_all(dir + "/one");
  }
  // Every run of every cell was scored: a finite foot skating mean, and a
  // finite responsiveness mean unless the run completed none of its turns
  // (a 100-iteration LMM may not turn at all; the table then shows "—" and
  // reproduce says so, and only then).
  std::ifstream csv(dir + "/out/table1.csv");
  std::string line;
  std::getline(csv, line);
  int cells = 0, unturned = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
    ASSERT_GE(cols.size(), 11u) << line;
    EXPECT_EQ(cols[4], "0") << "failed runs: " << line;
    EXPECT_TRUE(std::isfinite(std::stod(cols[5]))) << line;
    if (cols[7].empty()) {
      EXPECT_EQ(std::stod(cols[10]), std::stod(cols[9])) << "no responsiveness, yet turns were completed: " << line;
      ++unturned;
    } else {
      EXPECT_TRUE(std::isfinite(std::stod(cols[7]))) << line;
    }
    ++cells;
  }
  EXPECT_EQ(cells, 3 * 3 * 3);  // mann, lmm, mm x Original, Manual, TrajAug x walk, strafe, run
  EXPECT_EQ(r.output.find("some cells have no score") != std::string::npos, unturned > 0) << r.output;
  const std::string md = read_all(dir + "/out/table1.md");
  EXPECT_NE(md.find("| Original |"), std::string::npos);
  EXPECT_NE(md.find("| TrajAug |"), std::string::npos);
  // The figure script draws from the folder (where matplotlib is installed, as
  // scripts/setup.sh does; without it the test ends as skipped, below).
  const bool have_matplotlib = std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0;
  if (have_matplotlib) {
    const std::string cmd = "/usr/bin/python3 " + std::string(TRAJAUG_SOURCE_DIR) + "/scripts/plot_reproduce.py " + dir +
                            "/out > " + dir + "/figures.log 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << read_all(dir + "/figures.log");
    for (const char* f : {"coverage.png", "test_sets.png", "eval_walk.png", "eval_strafe.png", "loss_trajaug_seed1.png"}) {
      EXPECT_GT(std::filesystem::file_size(dir + "/out/figures/" + f), 10000u) << f;
    }
  }
  // scripts/turn_time.py (time until the direction of travel has turned)
  // reads the folder's paths and turns: a line per controller x dataset.
  if (std::filesystem::exists("/usr/bin/python3")) {
    const trajaug_test::CliRun t = trajaug_test::run_shell("/usr/bin/python3 " + std::string(TRAJAUG_SOURCE_DIR) +
                                                           "/scripts/turn_time.py " + dir + "/out walk strafe");
    EXPECT_EQ(t.code, 0) << t.output;
    EXPECT_NE(t.output.find("strafe: 14 turns, time until"), std::string::npos) << t.output;
    for (const char* row : {"  mann original ", "  lmm  trajaug ", "  mm   manual "}) {
      EXPECT_NE(t.output.find(row), std::string::npos) << row << "\n" << t.output;
    }
    EXPECT_EQ(t.output.find("nan"), std::string::npos) << t.output;
  }
  // Rerun: everything is current.
  const CliRun again = run("--config " + cfg + " reproduce --out " + dir + "/out --no-figures");
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("lmm_trajaug_seed1 is current"), std::string::npos) << again.output;
  EXPECT_EQ(again.output.find(" done in "), std::string::npos) << again.output;
  // A changed MANN section: MANN retrains, the data, phases and LMM are current.
  std::string text = read_all(cfg);
  const std::string from = "  epochs: 3\n  restart_epochs: 3\n";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "  epochs: 2\n  restart_epochs: 2\n");
  const std::string data = std::string(TRAJAUG_SOURCE_DIR) + "/data/";
  for (size_t p; (p = text.find("../data/")) != std::string::npos;) text.replace(p, 8, data);
  std::ofstream(dir + "/changed.yaml") << text;
  const CliRun changed = run("--config " + dir + "/changed.yaml reproduce --out " + dir + "/out --no-figures");
  ASSERT_EQ(changed.code, 0) << changed.output;
  EXPECT_NE(changed.output.find("mann_original_seed1 done in"), std::string::npos) << changed.output;
  EXPECT_NE(changed.output.find("phases_trajaug is current"), std::string::npos) << changed.output;
  EXPECT_NE(changed.output.find("lmm_original_seed1 is current"), std::string::npos) << changed.output;
  EXPECT_EQ(changed.output.find("trajaug done in"), std::string::npos) << changed.output;
  EXPECT_EQ(run("--config " + cfg + " reproduce --out " + dir + "/out --seeds 1,x").code, 1);
  if (!have_matplotlib) {
    GTEST_SKIP() << "the chain passed, but its figures were not checked: /usr/bin/python3 cannot import matplotlib "
                    "(scripts/setup.sh installs it)";
  }
#else
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("no LibTorch"), std::string::npos) << r.output;
#endif
}

// reproduce's cache keys (eval/reproduce.h): each external input of a key
// reruns the stages that depend on it, and nothing else. A small chain: the
// source from a BVH folder with a profile file, LMM only (a few iterations of
// narrow nets), one test set. In turn:
//  - the same BVH content in another folder (keys hash content, not paths):
//    every stage current;
//  - another thread count (2, then 1 before): the three LMM trainings rerun
//    (training bytes depend on LibTorch's thread count), the data stages
//    (import, Manual, TrajAug: thread-independent bytes) are current;
//  - the profile file's content: the source stage reruns, and with it every
//    stage downstream (their keys chain the source's);
//  - one source BVH's content: the same.
TEST(CliPipeline, ReproduceCacheKeysRerunTheStagesOfTheChangedInput) {
#ifndef TRAJAUG_HAVE_TORCH
  GTEST_SKIP() << "reproduce needs LibTorch";
#else
  const std::string dir = temp_dir("reproduce_keys");
  const std::string cfg = dir + "/keys.yaml";
  // Manual from a 4 s gamepad log (walk forward, then right).
  std::string pad = "frame,stick_x,stick_z,gait,facing_x,facing_z\n";
  for (int f = 0; f < 240; ++f) pad += std::to_string(f) + (f < 120 ? ",0,1,walk,0,1\n" : ",1,0,walk,1,0\n");
  std::ofstream(dir + "/pad.csv") << pad;
  std::ofstream(cfg) << "synth: {seed: 4, minutes: 0.4, standing_take_s: 4.0}\n"
                        "import: {fps: 60, mirror: false}\n"
                        "augment: {seed: 1, size_multiplier: 0.3, segment_frames: 1200}\n"
                        "lmm:\n  preset: holden\n  width: 32\n"
                        "  iterations: {decompressor: 10, stepper: 10, projector: 10}\n"
                        "  log_every: 5\n  checkpoint_every: 100\n"
                        "reproduce:\n  seeds: [1]\n  controllers: [lmm]\n  test_sets: [walk]\n  coverage_samples: 300\n"
                        "  gamepad_logs: [pad.csv]\n  manual_mirror: false\n";
  ASSERT_EQ(run("--config " + cfg + " synth-capture --out " + dir + "/src").code, 0);
  const std::string profile = dir + "/profile.yaml";
  std::ofstream(profile) << read_all(std::string(TRAJAUG_SOURCE_DIR) + "/configs/profiles/lafan1.yaml");
  auto reproduce = [&](const std::string& source, int threads) {
    return run("--threads " + std::to_string(threads) + " --config " + cfg + " reproduce --source-bvh " + source +
               " --profile " + profile + " --out " + dir + "/out --no-figures");
  };
  const std::vector<std::string> data = {"original", "manual", "trajaug"};
  const std::vector<std::string> training = {"lmm_original_seed1", "lmm_manual_seed1", "lmm_trajaug_seed1"};
  // Each stage of `stages` was redone (`redone`) or found current (not), per the log.
  auto expect_stages = [](const CliRun& r, const std::vector<std::string>& stages, bool redone, const char* change) {
    for (const std::string& s : stages) {
      const bool done = r.output.find("reproduce: " + s + " done in ") != std::string::npos;
      const bool current = r.output.find("reproduce: " + s + " is current") != std::string::npos;
      EXPECT_EQ(done, redone) << change << ": stage " << s << "\n" << r.output;
      EXPECT_EQ(current, !redone) << change << ": stage " << s << "\n" << r.output;
    }
  };
  const CliRun first = reproduce(dir + "/src", 1);
  ASSERT_EQ(first.code, 0) << first.output;
  expect_stages(first, data, true, "first run");
  expect_stages(first, training, true, "first run");

  std::filesystem::copy(dir + "/src", dir + "/moved");
  const CliRun moved = reproduce(dir + "/moved", 1);
  ASSERT_EQ(moved.code, 0) << moved.output;
  expect_stages(moved, data, false, "the same BVH content in another folder");
  expect_stages(moved, training, false, "the same BVH content in another folder");

  const CliRun threads = reproduce(dir + "/moved", 2);
  ASSERT_EQ(threads.code, 0) << threads.output;
  expect_stages(threads, data, false, "another thread count");
  expect_stages(threads, training, true, "another thread count");

  std::ofstream(profile, std::ios::app) << "# a changed profile file\n";
  const CliRun changed_profile = reproduce(dir + "/moved", 2);
  ASSERT_EQ(changed_profile.code, 0) << changed_profile.output;
  expect_stages(changed_profile, data, true, "the profile file's content");
  expect_stages(changed_profile, training, true, "the profile file's content");

  // One root position of the last frame of one take, moved by 1 cm.
  const std::string take = dir + "/moved/walk1_subject5.bvh";
  std::string text = read_all(take);
  const size_t last = text.rfind('\n', text.size() - 2) + 1;
  const size_t end = text.find(' ', last);
  text.replace(last, end - last, std::to_string(std::stod(text.substr(last, end - last)) + 1.0));
  std::ofstream(take, std::ios::binary | std::ios::trunc) << text;
  const CliRun changed_bvh = reproduce(dir + "/moved", 2);
  ASSERT_EQ(changed_bvh.code, 0) << changed_bvh.output;
  expect_stages(changed_bvh, data, true, "a source BVH's content");
  expect_stages(changed_bvh, training, true, "a source BVH's content");
  std::filesystem::remove_all(dir);
#endif
}

// `eval --test-set FILE.csv`: a set written by `controls --test-set` (turns from
// FILE.turns.csv) and a hand-written gamepad log (turns detected) score motion
// matching on a tiny database, named by the file stem; a bad line, a missing
// file and a rate mismatch are one-line errors naming the file.
TEST(CliPipeline, EvalOfAUserTestSet) {
  const std::string dir = temp_dir("user_set");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  ASSERT_EQ(run("--config " + cfg + " synth-capture --out " + dir + "/cap").code, 0);
  ASSERT_EQ(run("--config " + cfg + " import " + dir + "/cap --profile lafan1 --out " + dir + "/src.tadb").code, 0);
  ASSERT_EQ(run("controls --test-set run --out " + dir + "/myrun.csv").code, 0);
  const CliRun e = run("--config " + cfg + " eval --controller mm --model " + dir + "/src.tadb --test-set " + dir +
                       "/myrun.csv --json " + dir + "/myrun.json");
  ASSERT_EQ(e.code, 0) << e.output;
  EXPECT_NE(e.output.find("mm on 'myrun'"), std::string::npos) << e.output;
  const CliRun b = run("--config " + cfg + " eval --controller mm --model " + dir + "/src.tadb --test-set run");
  ASSERT_EQ(b.code, 0) << b.output;
  // The same five turns as the built-in set.
  EXPECT_NE(e.output.find("of 5 turns"), std::string::npos) << e.output;
  EXPECT_NE(b.output.find("of 5 turns"), std::string::npos) << b.output;
  // A gamepad log: idle, walk forward, a sharp turn to the right, walk on.
  std::string log = "frame,stick_x,stick_z,gait,facing_x,facing_z\n";
  for (int f = 0; f < 420; ++f) {
    const bool idle = f < 60;
    const bool turned = f >= 240;
    log += std::to_string(f) + (idle ? ",0,0,idle,0,1\n" : turned ? ",-1,0,walk,-1,0\n" : ",0,1,walk,0,1\n");
  }
  std::ofstream(dir + "/pad.csv") << log;
  const CliRun g = run("--config " + cfg + " eval --controller mm --model " + dir + "/src.tadb --test-set " + dir +
                       "/pad.csv");
  ASSERT_EQ(g.code, 0) << g.output;
  EXPECT_NE(g.output.find("mm on 'pad': 420 frames"), std::string::npos) << g.output;
  EXPECT_NE(g.output.find("of 1 turns"), std::string::npos) << g.output;  // detected from the stick
  std::ofstream(dir + "/bad.csv") << "frame,stick_x,stick_z,gait,facing_x,facing_z\n0,0,1,walk,0,1\n1,0,1,jog,0,1\n";
  const CliRun bad = run("eval --controller mm --model " + dir + "/src.tadb --test-set " + dir + "/bad.csv");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.output.find(dir + "/bad.csv:3: column gait"), std::string::npos) << bad.output;
  const CliRun gone = run("eval --controller mm --model " + dir + "/src.tadb --test-set " + dir + "/gone.csv");
  EXPECT_EQ(gone.code, 1);
  EXPECT_NE(gone.output.find(dir + "/gone.csv: no such test set file"), std::string::npos) << gone.output;
  const CliRun rate =
      run("eval --controller mm --model " + dir + "/src.tadb --test-set " + dir + "/pad.csv --test-set-fps 30");
  EXPECT_EQ(rate.code, 1);
  EXPECT_NE(rate.output.find("recorded at 30 Hz, but the database runs at 60 Hz"), std::string::npos) << rate.output;
}

// `info` prints the foot-skating thresholds it scores with: calibrated for the
// cmu profile (with the floor), the profile's own with --contact-thresholds profile.
TEST(CliPipeline, InfoPrintsTheContactThresholds) {
  TRAJAUG_SKIP_WITHOUT_SHARED(trajaug::test_fixture::kXiaCaptures);
  const std::string bvh = trajaug::test_fixture::xia_bvh("neutral_01_000.bvh");
  const CliRun c = run("info " + bvh + " --profile cmu");
  ASSERT_EQ(c.code, 0) << c.output;
  EXPECT_NE(c.output.find("contact thresholds calibrated from the source"), std::string::npos) << c.output;
  EXPECT_NE(c.output.find("floor "), std::string::npos) << c.output;
  const CliRun p = run("info " + bvh + " --profile cmu --contact-thresholds profile");
  ASSERT_EQ(p.code, 0) << p.output;
  EXPECT_NE(p.output.find("contact thresholds from profile 'cmu' (height_m)"), std::string::npos) << p.output;
  EXPECT_EQ(run("info " + bvh + " --contact-thresholds guess").code, 2);  // not one of profile, calibrate
}

}  // namespace

// ---------------------------------------------------------------- hardening (issue 12)

namespace {

struct SplitRun {
  int code = -1;
  std::string out, err;
};

// Runs the binary with stdout and stderr captured apart.
SplitRun run_split(const std::string& args, const std::string& dir) {
  const std::string out = dir + "/stdout.txt", err = dir + "/stderr.txt";
  const std::string cmd = binary() + " " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  SplitRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_all(out);
  r.err = read_all(err);
  return r;
}

TEST(CliStreams, ErrorsAndUsageGoToStderrResultsToStdout) {
  const std::string dir = temp_dir("streams");
  const std::string profile = std::string(TRAJAUG_SOURCE_DIR) + "/tests/data/two_joint_profile.yaml";
  std::ofstream(dir + "/good.bvh") << good_bvh();
  std::ofstream(dir + "/bad.bvh") << replace(good_bvh(), "Frames: 2", "Frames: two");
  const SplitRun bad = run_split("info " + dir + "/bad.bvh", dir);
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(bad.out, "") << "an error on stdout";
  EXPECT_NE(bad.err.find("bad.bvh:17"), std::string::npos) << bad.err;
  const SplitRun usage = run_split("import", dir);
  EXPECT_EQ(usage.code, 2);
  EXPECT_EQ(usage.out, "") << "usage text on stdout";
  EXPECT_NE(usage.err.find("--help"), std::string::npos) << usage.err;
  const SplitRun good = run_split("info " + dir + "/good.bvh --profile " + profile, dir);
  EXPECT_EQ(good.code, 0) << good.err;
  EXPECT_NE(good.out.find("2 frames"), std::string::npos) << good.out;
  // A log line (here the error of a too-short take) is not a result either.
  const SplitRun imp = run_split("--log-level info import " + dir + "/good.bvh --profile " + profile + " --out " + dir +
                                 "/x.tadb", dir);
  EXPECT_EQ(imp.out.find("[error]"), std::string::npos) << imp.out;
  EXPECT_NE(imp.err.find(dir + "/good.bvh"), std::string::npos) << imp.err;
}

TEST(CliErrors, ZeroLengthDatabaseIsABrokenDatabaseNotAnEmptyBvh) {
  const std::string dir = temp_dir("zero_tadb");
  std::ofstream(dir + "/empty.tadb").flush();
  const CliRun r = run("info " + dir + "/empty.tadb");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find(dir + "/empty.tadb"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(".tadb header"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("HIERARCHY"), std::string::npos) << r.output;
}

// Refusals that did not name the file: a profile role the file lacks, a clip
// too short for the database rate.
TEST(CliErrors, ImportRefusalsNameTheFile) {
  const std::string dir = temp_dir("refusals");
  const std::string two_joint = std::string(TRAJAUG_SOURCE_DIR) + "/tests/data/two_joint_profile.yaml";
  std::ofstream(dir + "/take.bvh") << good_bvh();
  const CliRun role = run("import " + dir + "/take.bvh --profile lafan1 --out " + dir + "/a.tadb");
  EXPECT_EQ(role.code, 1);
  EXPECT_NE(role.output.find(dir + "/take.bvh: profile 'lafan1'"), std::string::npos) << role.output;
  std::ofstream(dir + "/one.bvh") << replace(replace(good_bvh(), "Frames: 2", "Frames: 1"), "1 90 0 0 0 0 0 0 0\n", "");
  const CliRun one = run("import " + dir + "/one.bvh --profile " + two_joint + " --out " + dir + "/b.tadb");
  EXPECT_EQ(one.code, 1);
  EXPECT_NE(one.output.find(dir + "/one.bvh: 1 frame(s)"), std::string::npos) << one.output;
  EXPECT_NE(one.output.find("at least 8"), std::string::npos) << one.output;
  // A BVH in metres whose position passes the parser's file-unit bound but
  // not the database's metre bound.
  std::ofstream(dir + "/metres.yaml") << replace(read_all(two_joint), "units_to_m: 0.01", "units_to_m: 1");
  std::ofstream(dir + "/far.bvh") << replace(good_bvh(), "1 90 0 0", "5000000 90 0 0");
  const CliRun far = run("import " + dir + "/far.bvh --profile " + dir + "/metres.yaml --out " + dir + "/c.tadb");
  EXPECT_EQ(far.code, 1);
  EXPECT_NE(far.output.find(dir + "/far.bvh: frame 2 joint 'Hips'"), std::string::npos) << far.output;
  for (const char* out : {"a.tadb", "b.tadb", "c.tadb"}) EXPECT_FALSE(std::filesystem::exists(dir + "/" + out));
}

}  // namespace

namespace {

// `#!/usr/bin/env python3` finds whichever python3 is first on PATH, which need
// not be Debian's (the one scripts/setup.sh gives matplotlib).
TEST(Scripts, PlotScriptsRunDebiansPython) {
  int scripts = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(TRAJAUG_SOURCE_DIR) + "/scripts")) {
    if (e.path().extension() != ".py") continue;
    std::ifstream in(e.path());
    std::string first;
    std::getline(in, first);
    EXPECT_EQ(first, "#!/usr/bin/python3") << e.path();
    ++scripts;
  }
  EXPECT_GE(scripts, 5);
}

}  // namespace

namespace {

// Stages as units of work (issue 16; commands/reproduce.h): the tiny chain
// run stage by stage from `reproduce --plan`, against one `reproduce`. In
// turn:
//  - the plan parses and lists every stage with its after, outputs, budget and
//    command, in an order where every stage comes after what it reads, ending
//    with `table` after all others;
//  - --stage on a stage whose input is not current fails, naming the input;
//    so does --stage table; an unknown stage lists the stages;
//  - two `--stage original` at once: one runs it, the other skips it (before
//    or after waiting for its lock) — the stage is made once;
//  - every other plan command in plan order; a rerun of one is skipped;
//  - every file equals the single run's (table1.json apart from wall_s;
//    table1.md and report.html, which show the wall time, apart).
TEST(CliPipeline, ReproduceStageByStageEqualsTheSingleRun) {
#ifndef TRAJAUG_HAVE_TORCH
  GTEST_SKIP() << "reproduce needs LibTorch";
#else
  const std::string dir = temp_dir("stages");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  const CliRun plan_run = run("--threads 1 --log-level warn --config " + cfg + " reproduce --out " + dir +
                              "/st --no-figures --plan");
  ASSERT_EQ(plan_run.code, 0) << plan_run.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/st")) << "--plan wrote something";
  const YAML::Node plan = YAML::Load(plan_run.output);
  ASSERT_EQ(plan["format"].as<std::string>(), "trajaug-plan");
  const YAML::Node stages = plan["stages"];
  ASSERT_GE(stages.size(), 16u);  // 3 datasets, 3 phases, 3 MANN, 6 LMM (with the p50 stages), the table
  std::vector<std::string> ids, commands;
  for (const YAML::Node& st : stages) {
    const std::string id = st["id"].as<std::string>();
    for (const YAML::Node& a : st["after"]) {
      EXPECT_NE(std::find(ids.begin(), ids.end(), a.as<std::string>()), ids.end()) << id << " before its input " << a;
    }
    EXPECT_GE(st["outputs"].size(), 1u) << id;
    for (const YAML::Node& f : st["outputs"]) {
      EXPECT_EQ(f.as<std::string>().rfind(dir + "/st/", 0), 0u) << id << ": " << f;
    }
    EXPECT_EQ(st["threads"].as<int>(), 1) << id;
    const std::string command = st["command"].as<std::string>();
    EXPECT_NE(command.find(" --stage " + id), std::string::npos) << command;
    EXPECT_EQ(command.rfind("/", 0), 0u) << "starts with the absolute binary: " << command;  // every path is absolute here
    ids.push_back(id);
    commands.push_back(command + " > " + dir + "/" + id + ".log 2>&1");
  }
  for (const char* id : {"original", "manual", "trajaug", "phases_trajaug", "mann_manual_seed1", "lmm_original_seed1_p50",
                         "lmm_original_seed1"}) {
    EXPECT_NE(std::find(ids.begin(), ids.end(), id), ids.end()) << id;
  }
  ASSERT_EQ(ids.back(), "table");
  EXPECT_EQ(stages[stages.size() - 1]["after"].size(), ids.size() - 1);
  EXPECT_EQ(stages[1]["after"][0].as<std::string>(), "original");

  // Inputs not current: refused, naming them.
  const std::string base = "--threads 1 --config " + cfg + " reproduce --out " + dir + "/st --no-figures";
  const CliRun early = run(base + " --stage mann_original_seed1");
  EXPECT_EQ(early.code, 1) << early.output;
  EXPECT_NE(early.output.find("stage mann_original_seed1 reads the outputs of stage phases_original, which is not "
                              "current"), std::string::npos) << early.output;
  const CliRun early_table = run(base + " --stage table");
  EXPECT_EQ(early_table.code, 1) << early_table.output;
  EXPECT_NE(early_table.output.find("stage table reads the outputs of stage original, which is not current"),
            std::string::npos) << early_table.output;
  const CliRun unknown = run(base + " --stage mann_seed9");
  EXPECT_EQ(unknown.code, 1);
  EXPECT_NE(unknown.output.find("no such stage; the stages are: original, manual"), std::string::npos) << unknown.output;
  EXPECT_EQ(run(base + " --stage original --plan").code, 2);  // one of --plan, --stage, --slurm

  // The single run, beside the stage path (the two share the cores).
  CliRun one;
  std::thread single([&] {
    one = run("--threads 1 --log-level warn --config " + cfg + " reproduce --out " + dir + "/one --no-figures --jobs 1");
  });
  struct Joiner {  // an ASSERT that returns early still waits for it
    std::thread& t;
    ~Joiner() {
      if (t.joinable()) t.join();
    }
  } joiner{single};

  // Two writers of one stage at once: made once.
  ASSERT_EQ(ids[0], "original");
  auto shell_word = [](const std::string& text) {  // in single quotes, for bash -c
    std::string out = "'";
    for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
  };
  const std::string two = "(" + commands[0] + ") & (" + replace(commands[0], "original.log", "original2.log") + ") & wait";
  ASSERT_EQ(std::system(("bash -c " + shell_word(two)).c_str()), 0);
  const std::string log1 = read_all(dir + "/original.log"), log2 = read_all(dir + "/original2.log");
  const int made = int(log1.find("original done in") != std::string::npos) + int(log2.find("original done in") != std::string::npos);
  const int skipped = int(log1.find("original is current") != std::string::npos) +
                      int(log2.find("original is current") != std::string::npos);
  EXPECT_EQ(made, 1) << log1 << "\n---\n" << log2;
  EXPECT_EQ(skipped, 1) << log1 << "\n---\n" << log2;
  for (size_t i = 1; i < commands.size(); ++i) {
    ASSERT_EQ(std::system(commands[i].c_str()), 0) << ids[i] << ":\n" << read_all(dir + "/" + ids[i] + ".log");
  }
  const CliRun again = run(base + " --stage lmm_trajaug_seed1");
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("lmm_trajaug_seed1 is current"), std::string::npos) << again.output;
  EXPECT_EQ(again.output.find(" done in "), std::string::npos) << again.output;

  single.join();
  ASSERT_EQ(one.code, 0) << one.output;
  EXPECT_GT(expect_same_outputs(dir + "/one", dir + "/st", "from the single run"), 60);
  std::filesystem::remove_all(dir);
#endif
}

// reproduce --slurm writes the submit script of the plan (its content is
// tests/commands/test_stage_plan.cpp's; the real cluster run is
// tests/slurm/run_slurm_test.sh): one sbatch per stage, the table's after
// every other's; nothing runs.
TEST(CliPipeline, ReproduceSlurmWritesTheSubmitScript) {
#ifndef TRAJAUG_HAVE_TORCH
  GTEST_SKIP() << "reproduce needs LibTorch";
#else
  const std::string dir = temp_dir("slurm_script");
  const std::string cfg = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
  const CliRun r = run("--threads 2 --config " + cfg + " reproduce --out " + dir + "/out --slurm " + dir +
                       "/slurm --slurm-mem 300 --slurm-time 15 --slurm-sbatch --qos=short");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/out"));
  const std::string sub = read_all(dir + "/slurm/submit.sh");
  size_t sbatches = 0;
  for (size_t at = 0; (at = sub.find("=$(\"$SBATCH\" --parsable", at)) != std::string::npos; ++at) ++sbatches;
  EXPECT_EQ(sbatches, YAML::Load(read_all(dir + "/slurm/plan.json"))["stages"].size());
  EXPECT_NE(sub.find("--job-name=trajaug-original --cpus-per-task=2 --time=15 --mem=300M"), std::string::npos) << sub;
  EXPECT_NE(sub.find("--job-name=trajaug-mann_trajaug_seed1 --cpus-per-task=2 "), std::string::npos) << sub;
  EXPECT_NE(sub.find("--qos=short"), std::string::npos);
  EXPECT_NE(sub.find("--job-name=trajaug-table "), std::string::npos);
  EXPECT_NE(read_all(dir + "/slurm/stages/table.sh").find("--stage table"), std::string::npos);
  EXPECT_EQ(run("--config " + cfg + " reproduce --out " + dir + "/out --slurm-mem 300").code, 2);  // needs --slurm
#endif
}

}  // namespace
