#include <gtest/gtest.h>

#include <cmath>

#include "eval/foot_skating.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"

namespace trajaug {
namespace {

// A two-joint skeleton: a root and a "toe" contact joint with a 3 cm threshold.
Skeleton toe_skeleton() {
  Skeleton s;
  s.names = {"Root", "Toe"};
  s.parents = {-1, 0};
  s.offsets = {Vec3::Zero(), Vec3(0.0f, -0.9f, 0.0f)};
  s.roles.contacts = {{1, 0.03f, true}};
  return s;
}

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
