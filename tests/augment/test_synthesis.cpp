#include <gtest/gtest.h>

#include <filesystem>

#include <unistd.h>

#include "augment/control_adherence.h"
#include "augment/synthesis.h"
#include "control/control_generator.h"
#include "control/features.h"
#include "eval/coverage.h"
#include "eval/foot_skating.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/synth/synth_capture.h"
#include "motion/tadb_io.h"
#include "motion/yaml_config.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

const MotionDatabase& small_source() {
  static const MotionDatabase db = test_fixture::procedural_database(1.5, 8.0, test_fixture::Mirror::kYes, 21, 2);
  return db;
}

// Bounds of SynthesizedRootFollowsItsControls. Measured on this 1.5-minute
// source (forward walking and running): speed error 0.35 walk / 0.16 run,
// direction 12.8 / 9.1 deg; against another seed's controls 0.57 / 0.51 and
// 27.8 / 45.9 deg (docs/AUGMENTATION.md).
constexpr double kMaxSpeedError = 0.45;
constexpr double kMaxDirectionErrorDeg = 20.0;

AugmentOptions small_options(int threads) {
  AugmentOptions o;
  o.seed = 4;
  o.size_multiplier = 1.0;
  o.segment_frames = 2400;
  o.threads = threads;
  return o;
}

TEST(Augment, SizesRangesAndLabels) {
  const MotionDatabase& src = small_source();
  const AugmentResult r = augment_database(src, small_options(2));
  EXPECT_NEAR(r.synthesized_frames, src.num_frames, 2);
  EXPECT_EQ(r.database.num_frames, r.synthesized_frames + src.num_frames);
  EXPECT_NO_THROW(r.database.validate());
  // One range per control window, then the original ranges.
  int windows = 0;
  for (const auto& c : r.controls) windows += static_cast<int>(c.window_starts.size());
  EXPECT_EQ(r.database.ranges.size(), windows + src.ranges.size());
  EXPECT_EQ(r.database.ranges.back().source, src.ranges.back().source);
  // Labels follow the control: idle and walk/run from the gait asked for;
  // forward-style frames are forward; strafe frames are read from the motion.
  // Of those whose stick points more than 60 deg off the facing, 39% move
  // sideways or backward on this 1.5-minute source, which has little
  // strafing (motion matching turns the character instead); at least 30%.
  int f0 = 0, strafe = 0, strafe_nonforward = 0;
  for (const ControlTrajectory& c : r.controls) {
    for (int k = 0; k < c.num_frames(); ++k) {
      const ControlInput& in = c.inputs[k];
      const int f = f0 + k;
      ASSERT_EQ(static_cast<int>(r.database.gait_speed[f]), static_cast<int>(in.gait)) << f;
      if (in.gait == ControlGait::kIdle || in.style == ControlStyle::kForward) {
        ASSERT_EQ(r.database.gait_direction[f], GaitDirection::kForward) << f;
      } else if (in.stick.norm() > 0.2f && in.stick.normalized().dot(in.facing) < 0.5f) {
        ++strafe;
        strafe_nonforward += r.database.gait_direction[f] != GaitDirection::kForward;
      }
    }
    f0 += c.num_frames();
  }
  EXPECT_EQ(f0, r.synthesized_frames);
  ASSERT_GT(strafe, 0);
  EXPECT_GT(static_cast<double>(strafe_nonforward) / strafe, 0.3);
}

// Issue 14: no IK (the paper's setting). A transition's blend drags planted
// feet; pinning them moves the character root by what they slid beyond the
// clip's own foot motion, and cuts that skating; the foot-lock IK stays an
// option on top. Measured on the quick preset's source (the 8-minute capture,
// mirrored), synthesized frames only; docs/AUGMENTATION.md has the figures.
TEST(Augment, PinnedFeetCutTheBlendSkatingWithoutIk) {
  // The SynthOptions defaults: 8 minutes, standing take 12 s, seed 1, as configs/quick.yaml.
  const MotionDatabase src = test_fixture::procedural_database(8.0, 12.0, test_fixture::Mirror::kYes, 1, 2);
  AugmentOptions o;
  o.sampling = AugmentSampling::kParts;  // the paper's mix: mostly what the source has (coverage sampling asks
                                         // for what it lacks, and skates more: docs/AUGMENTATION.md)
  o.size_multiplier = 1.0;
  o.include_original = false;
  o.threads = 2;
  o.motion_matching.foot_lock.enabled = false;  // the paper's setting: no IK
  o.motion_matching.pin_planted_feet = true;
  const double fs_src = foot_skating(src).metres_per_frame_30hz;
  const double fs_pinned = foot_skating(augment_database(src, o).database).metres_per_frame_30hz;
  o.motion_matching.pin_planted_feet = false;
  const double fs_free = foot_skating(augment_database(src, o).database).metres_per_frame_30hz;
  o.motion_matching.pin_planted_feet = true;
  o.motion_matching.foot_lock.enabled = true;
  const double fs_locked = foot_skating(augment_database(src, o).database).metres_per_frame_30hz;
  RecordProperty("fs_source", std::to_string(fs_src));
  RecordProperty("fs_pinned", std::to_string(fs_pinned));
  RecordProperty("fs_neither", std::to_string(fs_free));
  RecordProperty("fs_pinned_and_locked", std::to_string(fs_locked));
  EXPECT_LT(fs_pinned, 0.75 * fs_free) << "source " << fs_src;
  EXPECT_LT(fs_locked, fs_pinned);
  EXPECT_LE(fs_locked, 2.0 * fs_src);
}

// The augmenter goes where its controls say (issue 14): per moving gait, the
// synthesized root's speed and direction against what the control asks for.
// An augmenter that ignored its controls (here: the same motion scored against
// another seed's controls) fails the same bounds.
TEST(Augment, SynthesizedRootFollowsItsControls) {
  const MotionDatabase& src = small_source();
  AugmentOptions o = small_options(2);
  o.include_original = false;
  // Forward walking and running, which this source has: following is the
  // augmenter's job; what motion matching makes of motion the source lacks is
  // a property of the source (measured in docs/AUGMENTATION.md).
  o.sampling = AugmentSampling::kParts;
  o.parts.resize(1);
  o.parts[0].fraction = 1.0;
  const double forward[kNumControlClasses] = {0, 0, 1, 0, 1, 0};
  std::copy(forward, forward + kNumControlClasses, o.parts[0].class_weights);
  const AugmentResult r = augment_database(src, o);
  AugmentOptions other = o;
  other.seed = 77;
  const AugmentResult wrong = augment_database(src, other);
  const ControlAdherence a = control_adherence(r.database, concatenated_controls(r.controls, src.fps),
                                               o.motion_matching.simulation);
  const ControlAdherence w = control_adherence(r.database, concatenated_controls(wrong.controls, src.fps),
                                               o.motion_matching.simulation);
  for (int g = 1; g < 3; ++g) {
    ASSERT_GT(a.gait[g].frames, 1000) << "gait " << g;
    ASSERT_GT(w.gait[g].frames, 500) << "gait " << g;
    const double se = a.gait[g].mean_speed_error, ae = a.gait[g].mean_direction_error_deg;
    const double wse = w.gait[g].mean_speed_error, wae = w.gait[g].mean_direction_error_deg;
    RecordProperty("speed_error_gait" + std::to_string(g), std::to_string(se));
    RecordProperty("direction_error_deg_gait" + std::to_string(g), std::to_string(ae));
    RecordProperty("other_controls_direction_error_deg_gait" + std::to_string(g), std::to_string(wae));
    RecordProperty("other_controls_speed_error_gait" + std::to_string(g), std::to_string(wse));
    EXPECT_LT(se, kMaxSpeedError) << "gait " << g << " (other controls: " << wse << ")";
    EXPECT_LT(ae, kMaxDirectionErrorDeg) << "gait " << g << " (other controls: " << wae << ")";
    EXPECT_GT(wae, kMaxDirectionErrorDeg) << "gait " << g << ": the bound does not tell wrong controls apart";
    EXPECT_GT(wse, kMaxSpeedError) << "gait " << g << ": the bound does not tell wrong controls apart";
  }
}

// Coverage sampling rebalances: the output's direction coverage is more
// uniform than the source's and than the paper's fixed mix on the same
// source, and its sideways and backward densities are the nearest to uniform.
// The quick preset's source: the 8-minute procedural capture, mirrored. On the
// 1.5-minute source above the backward cells hold a handful of segments (run
// at 120-180 deg none), so requests for them come out as sideways-forward
// motion and what the sampling can reach depends on which few segments the
// seed drew; eight minutes hold enough of every direction.
const MotionDatabase& quick_source() {
  static const MotionDatabase db = test_fixture::procedural_database(8.0, 12.0, test_fixture::Mirror::kYes, 1, 2);
  return db;
}

TEST(Augment, CoverageSamplingRebalancesTheSource) {
  const MotionDatabase& src = quick_source();
  AugmentOptions o = small_options(2);
  o.size_multiplier = 3.0;
  AugmentOptions mix = o;
  mix.sampling = AugmentSampling::kParts;
  CoverageOptions co;
  const CoverageResult before = database_coverage(src, co);
  const AugmentResult r = augment_database(src, o);
  const CoverageResult after = database_coverage(r.database, co);
  const CoverageResult fixed = database_coverage(augment_database(src, mix).database, co);
  RecordProperty("std_source", std::to_string(before.std));
  RecordProperty("std_coverage_sampling", std::to_string(after.std));
  RecordProperty("std_parts_sampling", std::to_string(fixed.std));
  RecordProperty("std_max_source", std::to_string(before.std_max_normalised));
  RecordProperty("std_max_coverage_sampling", std::to_string(after.std_max_normalised));
  EXPECT_LT(after.std, before.std);
  EXPECT_LT(after.std, fixed.std);
  // Issue 14's bar in the other normalisation too. The max-normalised std is
  // not monotone in uniformity (every sample in one bin gives sqrt(35) / 36 =
  // 0.16, below this source's 0.19), so it is below the source's only when
  // nearly every direction is filled; it is on this source (0.3.4, whose
  // capture steps through the diagonals).
  EXPECT_LT(after.std_max_normalised, before.std_max_normalised);
  // Sideways (90 deg either side) and behind: mean |density - 1| over those bins.
  auto off_uniform = [](const CoverageResult& c) {
    double e = 0.0;
    int n = 0;
    for (int b = 0; b < static_cast<int>(c.density.size()); ++b) {
      const double deg = b * c.bin_width_deg;
      if (deg < 60.0 || deg > 300.0) continue;  // ahead
      e += std::abs(c.density[b] - 1.0);
      ++n;
    }
    return e / n;
  };
  EXPECT_LT(off_uniform(after), off_uniform(before));
  EXPECT_LT(off_uniform(after), off_uniform(fixed));
  RecordProperty("off_uniform_source", std::to_string(off_uniform(before)));
  RecordProperty("off_uniform_coverage_sampling", std::to_string(off_uniform(after)));
  RecordProperty("off_uniform_parts_sampling", std::to_string(off_uniform(fixed)));
  // The plan's idle share holds: idle frames of the output near the target's 10%.
  EXPECT_NEAR(r.output_cells.gait_total(0) / r.output_cells.total(), 0.1, 0.05);
}

// The streamed file (augment_to_file) is the in-memory path's bytes.
TEST(Augment, StreamedFileEqualsTheInMemoryBytes) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("trajaug_aug_stream_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  AugmentOptions o = small_options(2);
  o.segment_frames = 1300;  // several segments, and a last short one
  const std::string streamed = (dir / "s.tadb").string(), memory = (dir / "m.tadb").string();
  const AugmentSummary sum = augment_to_file(small_source(), o, streamed);
  AugmentResult r = augment_database(small_source(), o);
  store_feature_normalisation(r.database, o.motion_matching.features);
  save_augmented(memory, r.database, r.controls);
  EXPECT_EQ(read_binary_file(streamed, 1 << 30), read_binary_file(memory, 1 << 30));
  EXPECT_EQ(read_text_file(streamed + ".controls.csv", 1 << 30), read_text_file(memory + ".controls.csv", 1 << 30));
  EXPECT_EQ(sum.synthesized_frames, r.synthesized_frames);
  const std::string cells = read_text_file(streamed + ".cells.csv", 1 << 20);
  EXPECT_EQ(cells.substr(0, cells.find('\n')), "cell,gait,sector,angle_deg,source,synthesized,output,target");
  fs::remove_all(dir);
}

TEST(Augment, SameBytesForAnyThreadCount) {
  const MotionDatabase& src = small_source();
  const auto a = serialize_tadb(augment_database(src, small_options(1)).database);
  const auto b = serialize_tadb(augment_database(src, small_options(2)).database);
  EXPECT_EQ(a, b);
  // Golden bytes (across versions, not only across thread counts): the .tadb
  // of this augment by FNV-1a 64. A change to synthesis, motion matching, the
  // controls or the format changes it; when intended, run
  //   build/bin/test_augment --gtest_filter=Augment.SameBytesForAnyThreadCount
  // and copy the value the failure prints (the first) here.
  EXPECT_EQ(test_fixture::fnv1a64_hex(a), "2e8b0407f85e3aa0");
  AugmentOptions other = small_options(2);
  other.seed = 5;
  EXPECT_NE(a, serialize_tadb(augment_database(src, other).database));
}

TEST(Augment, OptionsAreValidated) {
  AugmentOptions o;
  o.sampling = AugmentSampling::kParts;
  o.parts[0].fraction = 0.9;
  EXPECT_THROW(o.validate(), Error);
  try {
    AugmentOptions::from_yaml(YamlMap::load_string("parts:\n  - {name: a, fraction: 1.0}\n", "aug.yaml"), AugmentOptions{});
    FAIL() << "parts accepted under coverage sampling";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("sampling: parts"), std::string::npos) << e.what();
  }
  try {
    AugmentOptions::from_yaml(YamlMap::load_string("sampling: uniform\n", "aug.yaml"), AugmentOptions{});
    FAIL() << "unknown sampling accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'coverage' or 'parts'"), std::string::npos) << e.what();
  }
  const YamlMap bad = YamlMap::load_string("size_multiplier: 2\nsampling: parts\nparts:\n  - {name: a, fraction: 1.0, class_weights: {walk_forwrd: 1}}\n", "aug.yaml");
  try {
    AugmentOptions::from_yaml(bad, AugmentOptions{});
    FAIL() << "typo accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("walk_forwrd"), std::string::npos) << e.what();
  }
}

// `trajaug augment` writes AUG.tadb and AUG.tadb.controls.csv: whoever finds
// the database finds its own controls. When the controls cannot be written,
// no database stands there (not the new one, not a previous run's).
TEST(Augment, OutputsAreCommittedTogether) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("trajaug_aug_commit_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string out = (dir / "aug.tadb").string();
  const AugmentResult r = augment_database(small_source(), small_options(2));
  save_augmented(out, r.database, r.controls);
  EXPECT_EQ(load_tadb(out).num_frames, r.database.num_frames);
  const ControlTrajectory all = concatenated_controls(r.controls, r.database.fps);
  EXPECT_EQ(read_text_file(out + ".controls.csv", 1 << 30), controls_csv(all));
  int frames = 0;
  for (const ControlTrajectory& c : r.controls) frames += c.num_frames();
  EXPECT_EQ(all.num_frames(), frames);

  fs::remove(out + ".controls.csv");
  fs::create_directories(out + ".controls.csv/blocker");  // the controls cannot be renamed into place
  EXPECT_THROW(save_augmented(out, r.database, r.controls), Error);
  EXPECT_FALSE(fs::exists(out)) << "a database without its controls";
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace trajaug
