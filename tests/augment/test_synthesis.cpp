#include <gtest/gtest.h>

#include <filesystem>

#include <unistd.h>

#include "augment/synthesis.h"
#include "control/control_generator.h"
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
  // forward-style frames are forward; strafe frames are read from the motion,
  // and with a random held facing most of them move sideways or backward.
  int f0 = 0, strafe = 0, strafe_nonforward = 0;
  for (const ControlTrajectory& c : r.controls) {
    for (int k = 0; k < c.num_frames(); ++k) {
      const ControlInput& in = c.inputs[k];
      const int f = f0 + k;
      ASSERT_EQ(static_cast<int>(r.database.gait_speed[f]), static_cast<int>(in.gait)) << f;
      if (in.gait == ControlGait::kIdle || in.style == ControlStyle::kForward) {
        ASSERT_EQ(r.database.gait_direction[f], GaitDirection::kForward) << f;
      } else {
        ++strafe;
        strafe_nonforward += r.database.gait_direction[f] != GaitDirection::kForward;
      }
    }
    f0 += c.num_frames();
  }
  EXPECT_EQ(f0, r.synthesized_frames);
  ASSERT_GT(strafe, 0);
  EXPECT_GT(static_cast<double>(strafe_nonforward) / strafe, 0.5);
}

// Issue #3's bar: the augmented data plays back with planted feet, its foot
// skating (Eq. 5) at most twice the source's. Without the foot lock the blends
// between clips slide the feet (measured ~4x on the quick preset).
// Measured on the quick preset's source (the 8-minute capture, mirrored); on a
// 1.5-minute source the matches are poorer and the ratio is ~3.3.
TEST(Augment, FootSkatingStaysWithinTwiceTheSource) {
  // The SynthOptions defaults: 8 minutes, standing take 12 s, seed 1, as configs/quick.yaml.
  const MotionDatabase src = test_fixture::procedural_database(8.0, 12.0, test_fixture::Mirror::kYes, 1, 2);
  AugmentOptions o;
  o.size_multiplier = 1.0;
  o.include_original = false;
  o.threads = 2;
  const double fs_src = foot_skating(src).metres_per_frame_30hz;
  const double fs_aug = foot_skating(augment_database(src, o).database).metres_per_frame_30hz;
  RecordProperty("fs_source", std::to_string(fs_src));
  RecordProperty("fs_augmented", std::to_string(fs_aug));
  EXPECT_LE(fs_aug, 2.0 * fs_src);
  o.motion_matching.foot_lock.enabled = false;
  const double fs_unlocked = foot_skating(augment_database(src, o).database).metres_per_frame_30hz;
  RecordProperty("fs_augmented_without_lock", std::to_string(fs_unlocked));
  EXPECT_LT(fs_aug, 0.8 * fs_unlocked);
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
  EXPECT_EQ(test_fixture::fnv1a64_hex(a), "1b3802e083d26cc1");
  AugmentOptions other = small_options(2);
  other.seed = 5;
  EXPECT_NE(a, serialize_tadb(augment_database(src, other).database));
}

TEST(Augment, OptionsAreValidated) {
  AugmentOptions o;
  o.parts[0].fraction = 0.9;
  EXPECT_THROW(o.validate(), Error);
  const YamlMap bad = YamlMap::load_string("size_multiplier: 2\nparts:\n  - {name: a, fraction: 1.0, class_weights: {walk_forwrd: 1}}\n", "aug.yaml");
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
