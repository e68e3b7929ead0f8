#include <gtest/gtest.h>

#include <cmath>

#include "eval/foot_skating.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"
#include "tests/eval/toe_fixture.h"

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
  SynthOptions o;
  o.minutes = 0.5;
  o.standing_take_s = 6.0;
  const SynthCapture cap = generate_capture(o);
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
  std::vector<std::string> paths;
  for (const char* stem : {"angry_13_000", "neutral_01_000", "old_13_000"}) {
    paths.push_back(std::string(TRAJAUG_SHARED_DIR) + "/reference/xia-bvh/" + stem + ".bvh");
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

// lafan1 keeps the paper's thresholds exactly, whatever the source.
TEST(FootSkating, Lafan1ImportKeepsThePapersThresholds) {
  SynthOptions so;
  so.minutes = 0.25;
  so.standing_take_s = 3.0;
  const MotionDatabase db = capture_database(generate_capture(so), ImportOptions{});
  ASSERT_EQ(db.skeleton.roles.contacts.size(), 4u);
  for (const ContactJoint& c : db.skeleton.roles.contacts) {
    EXPECT_EQ(c.height_threshold_m, c.detect ? 0.022f : 0.087f) << db.skeleton.names[c.joint];
  }
  EXPECT_EQ(contact_thresholds_text(db.skeleton), "LeftToe 2.2 cm, RightToe 2.2 cm, LeftFoot 8.7 cm, RightFoot 8.7 cm");
}

}  // namespace
}  // namespace trajaug
