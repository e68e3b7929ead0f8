#include <gtest/gtest.h>

#include <cmath>

#include "eval/foot_skating.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/synth_capture.h"
#include "tests/eval/toe_fixture.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::toe_pose;
using test_fixture::toe_skeleton;

TEST(FootSkating, SlidingFootAtKnownSpeed) {
  const Skeleton s = toe_skeleton();
  const int frames = 120;
  const float fps = 60.0f, speed = 0.5f;
  std::vector<Vec3> wp(frames * 2);
  for (int f = 0; f < frames; ++f) {
    wp[2 * f] = Vec3(speed * f / fps, 0.92f, 0.0f);
    wp[2 * f + 1] = Vec3(speed * f / fps, 0.02f, 0.0f);  // on the ground, sliding at 0.5 m/s
  }
  const FootSkating fs = foot_skating(s, wp, frames, fps);
  EXPECT_NEAR(fs.metres_per_second, 0.5, 1e-5);
  EXPECT_NEAR(fs.metres_per_frame_30hz, 0.5 / 30.0, 1e-6);
  EXPECT_EQ(fs.frames, frames);
}

TEST(FootSkating, OnlyFramesBelowTheThresholdCount) {
  const Skeleton s = toe_skeleton();
  const int frames = 100;
  std::vector<Vec3> wp(frames * 2);
  for (int f = 0; f < frames; ++f) {
    // Half the frames the sliding foot is lifted above its 3 cm threshold.
    const float h = f < 50 ? 0.01f : 0.2f;
    wp[2 * f] = Vec3::Zero();
    wp[2 * f + 1] = Vec3(f * 0.01f, h, 0.0f);  // 0.01 m per frame at 100 Hz = 1 m/s
  }
  const FootSkating fs = foot_skating(s, wp, frames, 100.0f);
  // Frames 0..49 count. Frames 0..48 slide at 1 m/s; frame 49's central difference
  // spans the lift to frame 50: |(0.02, 0.19, 0)| / 0.02 s.
  const double lift = std::hypot(0.02, 0.19) / 0.02;
  EXPECT_NEAR(fs.metres_per_second, (49.0 * 1.0 + lift) / 100.0, 1e-4);
}

TEST(FootSkating, PlantedFeetGiveZero) {
  const Skeleton s = toe_skeleton();
  std::vector<Vec3> wp(20, Vec3(0.3f, 0.01f, -0.2f));
  EXPECT_DOUBLE_EQ(foot_skating(s, wp, 10, 30.0f).metres_per_second, 0.0);
}

TEST(FootSkating, RefusesMismatchedInput) {
  Skeleton s = toe_skeleton();
  EXPECT_THROW(foot_skating(s, std::vector<Vec3>(5), 3, 30.0f), Error);
  s.roles.contacts.clear();
  EXPECT_THROW(foot_skating(s, std::vector<Vec3>(6), 3, 30.0f), Error);
}

// The procedural capture plants its feet: low skating, far below a sliding foot.
TEST(FootSkating, ProceduralCaptureSkatesLittle) {
  const SynthCapture cap = test_fixture::procedural_capture(0.5, 6.0);
  const MotionDatabase db =
      build_clip_database(cap.skeleton, SkeletonProfile::load("lafan1"), cap.takes[0].clip, ImportOptions{}, {});
  const FootSkating fs = foot_skating(db);
  EXPECT_GT(fs.metres_per_second, 0.0);
  EXPECT_LT(fs.metres_per_frame_30hz, 0.01);  // the paper's controllers: 0.004-0.019
  RecordProperty("walk_fs_m_per_frame_30hz", std::to_string(fs.metres_per_frame_30hz));
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

// The Xia captures (real mocap, CMU skeleton, ../shared/reference/xia-bvh),
// imported mirrored at 60 Hz with the cmu profile, which calibrates its
// thresholds from the source (calibrate_contact_thresholds): foot skating
// falls from the hand-set 3.5 / 10 cm's 0.064 m/frame (most swing frames
// counted as contacts) to the level of real capture, and stays well above a
// planted-only score.
TEST(FootSkating, XiaCalibratedThresholdsSkateLikeRealCapture) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  std::vector<std::string> paths;
  for (const char* stem : {"angry_13_000", "neutral_01_000", "old_13_000"}) {
    paths.push_back(test_fixture::xia_bvh(std::string(stem) + ".bvh"));
  }
  ImportOptions o;
  o.fps = 60.0f;
  o.mirror = true;
  MotionDatabase db = import_bvh(paths, SkeletonProfile::load("cmu"), o);
  const double calibrated = foot_skating(db).metres_per_frame_30hz;
  MotionDatabase hand = db;
  for (ContactJoint& c : hand.skeleton.roles.contacts) c.height_threshold_m = c.detect ? 0.035f : 0.10f;
  const double hand_set = foot_skating(hand).metres_per_frame_30hz;
  RecordProperty("fs_hand_set", std::to_string(hand_set));
  RecordProperty("fs_calibrated", std::to_string(calibrated));
  EXPECT_NEAR(hand_set, 0.064, 0.003);  // the measurement
  EXPECT_LT(calibrated, hand_set / 3.0);
  EXPECT_LT(calibrated, 0.02);   // at most the paper's worst controller (0.019)
  EXPECT_GT(calibrated, 0.002);  // real capture still slides at heel strike and toe off
}

// Eq. (5) with the lafan1 profile's own per-joint thresholds
// (configs/profiles/lafan1.yaml: toes 2.2 cm, heels 8.7 cm), on the LaFAN1
// skeleton: each contact joint counts below its own threshold. The toes and
// heels sit at heights between the two thresholds and beyond them, each
// sliding at its own speed, so a score that used one threshold for every
// joint, or counted a joint at another's threshold, comes out different.
TEST(FootSkating, EachContactJointCountsBelowItsOwnProfileThreshold) {
  Skeleton s = lafan1_skeleton();
  SkeletonProfile::load(std::string(TRAJAUG_SOURCE_DIR) + "/configs/profiles/lafan1.yaml").apply(s);
  ASSERT_EQ(contact_thresholds_text(s), "LeftToe 2.2 cm, RightToe 2.2 cm, LeftFoot 8.7 cm, RightFoot 8.7 cm");
  const int lt = s.find("LeftToe"), rt = s.find("RightToe"), lf = s.find("LeftFoot"), rf = s.find("RightFoot");
  const int frames = 60, nb = s.num_bones();
  const float fps = 60.0f;
  // Height (m) and sliding speed (m/s) of each contact joint; every other joint high and still.
  struct Joint {
    int bone;
    float height_m, speed_mps;
  };
  const Joint joints[] = {
      {lt, 0.015f, 1.0f},   // under the toe threshold: counts
      {rt, 0.050f, 2.0f},   // over the toe threshold, under the heel one: does not count
      {lf, 0.050f, 0.25f},  // under the heel threshold (over the toe one): counts
      {rf, 0.120f, 4.0f},   // over the heel threshold: does not count
  };
  std::vector<Vec3> wp(static_cast<size_t>(frames) * nb, Vec3(0.0f, 1.0f, 0.0f));
  for (int f = 0; f < frames; ++f) {
    for (const Joint& j : joints) wp[static_cast<size_t>(f) * nb + j.bone] = Vec3(j.speed_mps * f / fps, j.height_m, 0.0f);
  }
  const FootSkating fs = foot_skating(s, wp, frames, fps);
  EXPECT_NEAR(fs.metres_per_second, 1.0 + 0.25, 1e-4);  // the left toe and the left heel
  EXPECT_NEAR(fs.metres_per_frame_30hz, 1.25 / 30.0, 1e-5);
}

// lafan1 keeps the paper's thresholds exactly, whatever the source.
TEST(FootSkating, Lafan1ImportKeepsThePapersThresholds) {
  const MotionDatabase db = test_fixture::procedural_database(0.25, 3.0);
  ASSERT_EQ(db.skeleton.roles.contacts.size(), 4u);
  for (const ContactJoint& c : db.skeleton.roles.contacts) {
    EXPECT_EQ(c.height_threshold_m, c.detect ? 0.022f : 0.087f) << db.skeleton.names[c.joint];
  }
  EXPECT_EQ(contact_thresholds_text(db.skeleton), "LeftToe 2.2 cm, RightToe 2.2 cm, LeftFoot 8.7 cm, RightFoot 8.7 cm");
}

}  // namespace
}  // namespace trajaug
