#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <unistd.h>

#include "control/recorded_control.h"
#include "eval/coverage.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/synth_capture.h"
#include "tests/error_of.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::error_of;


std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("trajaug_coverage_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

// A one-bone database: one range per heading, each a straight line at
// `speed_mps` in direction `heading_deg` relative to a facing that is itself
// turned by `facing_deg` (so only the relative angle matters).
MotionDatabase lines(const std::vector<double>& headings_deg, int frames_per_range, float fps, float speed_mps,
                     double facing_deg = 30.0) {
  MotionDatabase db;
  db.fps = fps;
  db.num_bones = 1;
  const Quat facing = quat_yaw(static_cast<float>(facing_deg * kDegToRad));
  for (size_t r = 0; r < headings_deg.size(); ++r) {
    const Vec3 dir = facing * (quat_yaw(static_cast<float>(headings_deg[r] * kDegToRad)) * Vec3::UnitZ());
    const Vec3 origin(static_cast<float>(r) * 100.0f, 0.0f, 0.0f);
    ClipRange range;
    range.start = db.num_frames;
    for (int f = 0; f < frames_per_range; ++f) {
      db.bone_positions.push_back(origin + dir * (speed_mps * f / fps));
      db.bone_rotations.push_back(facing);
      ++db.num_frames;
    }
    range.stop = db.num_frames;
    range.source = "line" + std::to_string(r);
    db.ranges.push_back(range);
  }
  return db;
}

// 36 * 4 headings evenly spread, none on a bin edge.
std::vector<double> balanced_headings() {
  std::vector<double> h;
  for (int j = 0; j < 144; ++j) h.push_back((j + 0.5) * 2.5);
  return h;
}

double sampling_floor(int samples, int bins) { return std::sqrt(static_cast<double>(bins) / samples); }

// The procedural capture (forward-biased, ~85% of moving frames forward), written
// as BVH and imported as a user would.
const MotionDatabase& synth_database() {
  static const MotionDatabase db = [] {
    SynthOptions o;
    o.seed = 11;
    o.minutes = 2.0;
    o.threads = 2;
    const std::string dir = temp_dir("synth");
    write_capture(generate_capture(o), dir);
    ImportOptions io;
    io.threads = 2;
    MotionDatabase out = import_bvh({dir}, SkeletonProfile::load("lafan1"), io);
    std::filesystem::remove_all(dir);
    return out;
  }();
  return db;
}

// With TRAJAUG_COVERAGE_OUT set, the test writes NAME.paths.csv and
// NAME.density.csv there for scripts/plot_coverage.py.
void maybe_export(const CoverageResult& r, const std::string& name) {
  const char* out = std::getenv("TRAJAUG_COVERAGE_OUT");
  if (!out || !*out) return;
  std::filesystem::create_directories(out);
  write_coverage_paths_csv(std::string(out) + "/" + name + ".paths.csv", r);
  write_coverage_density_csv(std::string(out) + "/" + name + ".density.csv", r);
}

TEST(Coverage, UniformDirectionsGiveOnlyTheSamplingFloor) {
  const MotionDatabase db = lines(balanced_headings(), 120, 60.0f, 1.5f);
  const CoverageOptions o;  // 10 000 samples, 36 bins
  const CoverageResult r = database_coverage(db, o, "balanced");
  RecordProperty("balanced_std", std::to_string(r.std));
  EXPECT_EQ(r.samples_used, 10000);
  EXPECT_EQ(r.samples_skipped, 0);
  EXPECT_EQ(r.horizon_frames, 60);
  EXPECT_EQ(r.candidate_frames, 144 * 60);
  EXPECT_LT(r.std, 2.0 * sampling_floor(o.samples, o.bins));  // floor ~ sqrt(35 / 10000) = 0.059
  EXPECT_GT(r.std, 0.2 * sampling_floor(o.samples, o.bins));  // random, not a perfect split
  double mean = 0.0;
  for (double d : r.density) mean += d;
  EXPECT_NEAR(mean / o.bins, 1.0, 1e-12);
  maybe_export(r, "balanced");
}

TEST(Coverage, ForwardOnlyIsASingleBin) {
  const MotionDatabase db = lines({0.0, 2.0, -3.0, 4.5}, 100, 60.0f, 2.0f);
  const CoverageResult r = database_coverage(db, {}, "forward");
  EXPECT_EQ(r.counts[0], r.samples_used);
  EXPECT_NEAR(r.std, std::sqrt(35.0), 1e-9);
  EXPECT_NEAR(r.density[0], 36.0, 1e-12);
  EXPECT_NEAR(r.std_max_normalised, std::sqrt(35.0) / 36.0, 1e-9);
  // The path of a forward line: straight up the local +Z, 2 m in 1 s.
  for (int s = 0; s < 10; ++s) {
    EXPECT_EQ(r.path_point(s, 0), Eigen::Vector2f::Zero());
    EXPECT_NEAR(r.path_point(s, 60).norm(), 2.0f, 1e-3f);
    EXPECT_GT(r.path_point(s, 60).y(), 1.98f);
    EXPECT_NEAR(r.path_point(s, 30).norm(), 1.0f, 1e-3f);
  }
}

TEST(Coverage, BinsAreCentredAheadLeftBehindRight) {
  // +90° is the character's left (+X when facing +Z): bin 9; behind: bin 18; right: bin 27.
  const int expected[4] = {0, 9, 18, 27};
  const double heading[4] = {0.0, 90.0, 180.0, -90.0};
  for (int k = 0; k < 4; ++k) {
    const CoverageResult r = database_coverage(lines({heading[k]}, 80, 60.0f, 1.0f), {}, "one");
    EXPECT_EQ(r.counts[expected[k]], r.samples_used) << heading[k];
  }
  // +X is the left of a root facing +Z.
  const CoverageResult r = database_coverage(lines({90.0}, 80, 60.0f, 1.0f, 0.0), {}, "left");
  EXPECT_GT(r.path_point(0, 60).x(), 0.99f);
  // 5° is the first edge: 4° is ahead, 6° is the next bin.
  EXPECT_EQ(database_coverage(lines({4.0}, 80, 60.0f, 1.0f), {}, "a").counts[0], 10000);
  EXPECT_EQ(database_coverage(lines({6.0}, 80, 60.0f, 1.0f), {}, "b").counts[1], 10000);
  EXPECT_EQ(database_coverage(lines({-6.0}, 80, 60.0f, 1.0f), {}, "c").counts[35], 10000);
}

TEST(Coverage, TwoOppositeBinsHaveTheirKnownStd) {
  // Half ahead, half behind: densities 18, 18 and 34 zeros -> std sqrt(17).
  const CoverageResult r = database_coverage(lines({0.0, 180.0}, 100, 60.0f, 1.0f), {}, "two");
  EXPECT_EQ(r.counts[0] + r.counts[18], r.samples_used);
  const double d0 = r.density[0], d18 = r.density[18];
  const double expected = std::sqrt(((d0 - 1) * (d0 - 1) + (d18 - 1) * (d18 - 1) + 34.0) / 36.0);
  EXPECT_NEAR(r.std, expected, 1e-12);
  EXPECT_NEAR(r.std, std::sqrt(17.0), 0.1);
}

TEST(Coverage, ProceduralCaptureIsForwardBiased) {
  const MotionDatabase& synth = synth_database();
  const CoverageResult s = database_coverage(synth, {}, "synth");
  const CoverageResult b = database_coverage(lines(balanced_headings(), 120, 60.0f, 1.5f), {}, "balanced");
  RecordProperty("synth_std", std::to_string(s.std));
  RecordProperty("synth_skipped", std::to_string(s.samples_skipped));
  EXPECT_GT(s.std, 10.0 * b.std);
  // Ahead (bins 35, 0, 1) holds far more than behind (17, 18, 19).
  const int ahead = s.counts[35] + s.counts[0] + s.counts[1];
  const int behind = s.counts[17] + s.counts[18] + s.counts[19];
  EXPECT_GT(ahead, 4 * behind);
  // The standing take and pauses are skipped, not binned.
  EXPECT_GT(s.samples_skipped, 0);
  EXPECT_EQ(s.samples_used + s.samples_skipped, 10000);
  maybe_export(s, "synth");
}

TEST(Coverage, RecordedHumanControlCoversMoreThanTheCapture) {
  // The person steering Holden's demo (walk recording): its root path and
  // facing as one range. They strafed and walked backwards a third of the time.
  const std::string file = test_fixture::recording("simulation_walk.bin");
  const RecordedSimulation sim = read_recorded_simulation(file);
  const ControlTrajectory control = recorded_to_control(sim);
  ClipRange range;
  range.stop = sim.num_frames();
  const CoverageResult r = trajectory_coverage(control.path, sim.rotations, {range}, sim.fps, {}, "recorded walk");
  const CoverageResult s = database_coverage(synth_database(), {}, "synth");
  RecordProperty("recorded_walk_std", std::to_string(r.std));
  EXPECT_LT(r.std, s.std);
  EXPECT_GT(r.std, 5.0 * sampling_floor(10000, 36));
  maybe_export(r, "recorded_walk");
}

TEST(Coverage, SameSeedSameResultOtherSeedOtherSamples) {
  const MotionDatabase db = lines(balanced_headings(), 90, 60.0f, 1.5f);
  CoverageOptions o;
  o.seed = 5;
  const CoverageResult a = database_coverage(db, o, "a");
  const CoverageResult b = database_coverage(db, o, "b");
  EXPECT_EQ(a.sample_frames, b.sample_frames);
  EXPECT_EQ(a.counts, b.counts);
  EXPECT_EQ(a.std, b.std);
  EXPECT_EQ(a.paths, b.paths);
  o.seed = 6;
  const CoverageResult c = database_coverage(db, o, "c");
  EXPECT_NE(a.sample_frames, c.sample_frames);
}

TEST(Coverage, SamplesHaveTheirWholeFutureInsideTheirRange) {
  const MotionDatabase db = lines({0.0, 90.0, 180.0}, 75, 60.0f, 1.0f);
  const CoverageResult r = database_coverage(db, {}, "ranges");
  EXPECT_EQ(r.candidate_frames, 3 * 15);
  for (int f : r.sample_frames) {
    const int range = f / 75;
    ASSERT_LE(f + 60, db.ranges[range].stop - 1) << f;
  }
  // Every candidate is drawn at some point (10 000 draws over 45 frames).
  std::vector<int> seen(db.num_frames, 0);
  for (int f : r.sample_frames) seen[f] = 1;
  int distinct = 0;
  for (int v : seen) distinct += v;
  EXPECT_EQ(distinct, 45);
}

TEST(Coverage, HorizonFollowsTheRate) {
  const MotionDatabase db = lines({0.0}, 31, 30.0f, 1.0f);
  const CoverageResult r = database_coverage(db, {}, "30hz");
  EXPECT_EQ(r.horizon_frames, 30);
  EXPECT_EQ(r.candidate_frames, 1);
  EXPECT_NEAR(r.path_point(0, 30).y(), 1.0f, 1e-5f);
}

TEST(Coverage, TooShortDatabaseIsRefused) {
  const MotionDatabase db = lines({0.0, 90.0}, 60, 60.0f, 1.0f);  // 60 frames: 1 s needs 61
  const std::string e = error_of([&] { database_coverage(db, {}, "short"); });
  EXPECT_NE(e.find("coverage of 'short'"), std::string::npos) << e;
  EXPECT_NE(e.find("1 s of future (60 frames at 60 Hz)"), std::string::npos) << e;
  EXPECT_NE(e.find("at least 61"), std::string::npos) << e;
  MotionDatabase empty;
  empty.num_bones = 1;
  EXPECT_THROW(database_coverage(empty, {}, "empty"), Error);
}

TEST(Coverage, StandingStillIsSkipped) {
  // One range walks, one stands: about half the samples are skipped.
  MotionDatabase db = lines({0.0, 0.0}, 200, 60.0f, 1.0f);
  for (int f = 200; f < 400; ++f) db.bone_positions[f] = Vec3(100.0f, 0.0f, 0.0005f * (f - 200));  // 3 cm/s
  const CoverageResult r = database_coverage(db, {}, "half");
  EXPECT_NEAR(r.samples_skipped, 5000, 300);
  EXPECT_EQ(r.samples_used + r.samples_skipped, 10000);
  EXPECT_NEAR(r.std, std::sqrt(35.0), 1e-9);  // the used samples are all ahead
  for (int s = 0; s < r.num_samples(); ++s) {
    if (r.sample_frames[s] >= 200) {
      ASSERT_EQ(r.sample_bins[s], -1);
    }
  }
  // Nothing moves: refused.
  for (int f = 0; f < 200; ++f) db.bone_positions[f] = Vec3::Zero();
  const std::string e = error_of([&] { database_coverage(db, {}, "still"); });
  EXPECT_NE(e.find("moved less than 0.05 m"), std::string::npos) << e;
}

TEST(Coverage, OptionsAndInputsAreValidated) {
  const MotionDatabase db = lines({0.0}, 100, 60.0f, 1.0f);
  CoverageOptions o;
  o.samples = 0;
  EXPECT_NE(error_of([&] { database_coverage(db, o); }).find("samples"), std::string::npos);
  o = {};
  o.bins = 1;
  EXPECT_THROW(database_coverage(db, o), Error);
  o = {};
  o.horizon_s = -1.0;
  EXPECT_THROW(database_coverage(db, o), Error);
  MotionDatabase bad = db;
  bad.bone_positions[50].x() = std::nanf("");
  EXPECT_NE(error_of([&] { database_coverage(bad, {}); }).find("frame 50 is not finite"), std::string::npos);
  bad = db;
  bad.ranges[0].stop = 200;
  EXPECT_NE(error_of([&] { database_coverage(bad, {}); }).find("outside"), std::string::npos);
}

TEST(Coverage, CsvFilesHoldEveryPathPointAndBin) {
  const CoverageResult r = database_coverage(lines({0.0, 90.0}, 70, 30.0f, 1.0f), {}, "csv");
  const std::string dir = temp_dir("csv");
  write_coverage_paths_csv(dir + "/p.csv", r);
  write_coverage_density_csv(dir + "/d.csv", r);
  std::stringstream paths(read_text_file(dir + "/p.csv", 1 << 30));
  std::string line;
  std::getline(paths, line);
  EXPECT_EQ(line, "sample,step,x,z");
  int rows = 0;
  while (std::getline(paths, line)) ++rows;
  EXPECT_EQ(rows, 10000 * 31);
  std::stringstream dens(read_text_file(dir + "/d.csv", 1 << 30));
  std::getline(dens, line);
  EXPECT_EQ(line, "bin,angle_deg,count,density");
  std::getline(dens, line);
  EXPECT_EQ(line.rfind("0,0,", 0), 0u) << line;
  rows = 1;
  while (std::getline(dens, line)) ++rows;
  EXPECT_EQ(rows, 36);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace trajaug
