// motion/gait_label.h, and the control-side class that must agree with it
// (control/features.h control_gait_class_as_labelled).
#include <gtest/gtest.h>

#include <cmath>

#include "control/control_input.h"
#include "control/features.h"
#include "motion/gait_label.h"
#include "motion/math.h"

namespace trajaug {
namespace {

Vec3 ground_dir(float angle_deg) {
  const float a = angle_deg * kDegToRadF;
  return Vec3(std::sin(a), 0.0f, std::cos(a));  // 0 = +Z, +90 = +X (a +Z facing's left)
}

TEST(GaitLabel, SpeedClassesFromTheThresholds) {
  const GaitThresholds t;  // idle < 0.3 m/s, run > 2.6 m/s
  const Vec3 f = Vec3::UnitZ();
  EXPECT_EQ(gait_from_velocity(Vec3(0.0f, 0.0f, 0.29f), f, t).speed, GaitSpeed::kIdle);
  EXPECT_EQ(gait_from_velocity(Vec3(0.0f, 0.0f, 0.31f), f, t).speed, GaitSpeed::kWalk);
  EXPECT_EQ(gait_from_velocity(Vec3(0.0f, 0.0f, 2.59f), f, t).speed, GaitSpeed::kWalk);
  EXPECT_EQ(gait_from_velocity(Vec3(0.0f, 0.0f, 2.61f), f, t).speed, GaitSpeed::kRun);
  // Only the ground-plane speed counts: falling fast is still standing.
  EXPECT_EQ(gait_from_velocity(Vec3(0.0f, -5.0f, 0.1f), f, t).speed, GaitSpeed::kIdle);
  // Idle is always labelled forward, whatever the direction.
  EXPECT_EQ(gait_from_velocity(Vec3(0.0f, 0.0f, -0.2f), f, t).direction, GaitDirection::kForward);
}

TEST(GaitLabel, DirectionFromTheFacingVersusVelocityAngle) {
  const GaitThresholds t;  // forward within 45 deg, backward beyond 135 deg
  EXPECT_EQ(gait_direction_from_angle(0.0f, t), GaitDirection::kForward);
  EXPECT_EQ(gait_direction_from_angle(45.0f, t), GaitDirection::kForward);  // inclusive
  EXPECT_EQ(gait_direction_from_angle(45.5f, t), GaitDirection::kSideways);
  EXPECT_EQ(gait_direction_from_angle(-90.0f, t), GaitDirection::kSideways);
  EXPECT_EQ(gait_direction_from_angle(134.5f, t), GaitDirection::kSideways);
  EXPECT_EQ(gait_direction_from_angle(135.0f, t), GaitDirection::kBackward);  // inclusive
  EXPECT_EQ(gait_direction_from_angle(-170.0f, t), GaitDirection::kBackward);
  const Vec3 f = ground_dir(30.0f);  // any facing: only the angle between them matters
  for (float a : {-179.0f, -120.0f, -60.0f, -20.0f, 0.0f, 20.0f, 60.0f, 120.0f, 179.0f}) {
    const GaitLabel g = gait_from_velocity(1.5f * ground_dir(30.0f + a), f, t);
    EXPECT_EQ(g.speed, GaitSpeed::kWalk) << a;
    EXPECT_EQ(g.direction, gait_direction_from_angle(a, t)) << a;
  }
}

TEST(GaitLabel, SignedAngleIsPositiveToTheLeft) {
  EXPECT_NEAR(facing_to_velocity_deg(Vec3::UnitZ(), Vec3::UnitX()), 90.0f, 1e-4f);
  EXPECT_NEAR(facing_to_velocity_deg(Vec3::UnitZ(), -Vec3::UnitX()), -90.0f, 1e-4f);
  EXPECT_NEAR(std::abs(facing_to_velocity_deg(Vec3::UnitZ(), -Vec3::UnitZ())), 180.0f, 1e-4f);
  EXPECT_EQ(facing_to_velocity_deg(Vec3::UnitZ(), Vec3::Zero()), 0.0f);
}

TEST(GaitLabel, NoMotionHasNoDirection) {
  GaitThresholds t;
  t.idle_below_mps = 0.0f;  // even a zero speed is "walking" now
  const GaitLabel g = gait_from_velocity(Vec3(0.0f, 0.0f, -1e-7f), Vec3::UnitZ(), t);
  EXPECT_EQ(g.speed, GaitSpeed::kWalk);
  EXPECT_EQ(g.direction, GaitDirection::kForward);  // not backward: below 1e-6 m/s the angle is 0
}

TEST(GaitLabel, InferGaitIsTheSameRule) {
  const GaitThresholds t;
  GaitSpeed s;
  GaitDirection d;
  infer_gait(3.0f, -100.0f, t, &s, &d);
  EXPECT_EQ(s, GaitSpeed::kRun);
  EXPECT_EQ(d, GaitDirection::kSideways);
  infer_gait(0.1f, 180.0f, t, &s, &d);
  EXPECT_EQ(s, GaitSpeed::kIdle);
  EXPECT_EQ(d, GaitDirection::kForward);
}

// A learned controller is fed the class its training labels would give: the
// strafe bit is set exactly when the importer's rule calls the stick's
// direction (relative to the held facing) sideways or backward.
TEST(GaitLabel, ControlClassAgreesWithTheDatabaseRule) {
  const GaitThresholds t;
  for (float a = -180.0f; a <= 180.0f; a += 7.5f) {
    ControlInput in;
    in.gait = ControlGait::kRun;
    in.style = ControlStyle::kStrafe;
    in.facing = ground_dir(10.0f);
    in.stick = 0.8f * ground_dir(10.0f + a);
    const bool strafe =
        gait_direction_from_angle(facing_to_velocity_deg(in.facing, in.stick), t) != GaitDirection::kForward;
    EXPECT_EQ(control_gait_class_as_labelled(in), 4 + (strafe ? 1 : 0)) << a;
    if (std::abs(std::abs(a) - 45.0f) > 0.1f) {  // off the boundary
      EXPECT_EQ(strafe, std::abs(a) > 45.0f) << a;
    }
  }
}

}  // namespace
}  // namespace trajaug
