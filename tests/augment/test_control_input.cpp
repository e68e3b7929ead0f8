#include <gtest/gtest.h>

#include "control/control_input.h"
#include "motion/error.h"

namespace trajaug {
namespace {

ControlTrajectory three_frames() {
  ControlTrajectory t;
  t.source = "test";
  t.inputs.resize(3);
  t.inputs[1].stick = Vec3(0.6f, 0.0f, 0.8f);
  t.inputs[1].gait = ControlGait::kRun;
  t.inputs[1].style = ControlStyle::kStrafe;
  t.window_starts = {0, 2};
  return t;
}

TEST(ControlInput, GaitClassIsTheOneHotIndex) {
  ControlInput c;
  EXPECT_EQ(c.gait_class(), 0);
  c.gait = ControlGait::kRun;
  c.style = ControlStyle::kStrafe;
  EXPECT_EQ(c.gait_class(), 5);
  EXPECT_STREQ(control_gait_name(c.gait), "run");
  EXPECT_STREQ(control_style_name(c.style), "strafe");
}

TEST(ControlInput, ValidateAcceptsGoodAndRefusesEachFault) {
  EXPECT_NO_THROW(three_frames().validate());
  ControlTrajectory t = three_frames();
  t.inputs[2].stick = Vec3(1.0f, 0.0f, 1.0f);  // magnitude sqrt(2)
  EXPECT_THROW(t.validate(), Error);
  t = three_frames();
  t.inputs[0].stick.y() = 0.1f;
  EXPECT_THROW(t.validate(), Error);
  t = three_frames();
  t.inputs[0].facing = Vec3(0.0f, 0.0f, 2.0f);
  EXPECT_THROW(t.validate(), Error);
  t = three_frames();
  t.inputs[0].stick.x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(t.validate(), Error);
  t = three_frames();
  t.window_starts = {0, 0};
  EXPECT_THROW(t.validate(), Error);
  t = three_frames();
  t.path.resize(2);
  EXPECT_THROW(t.validate(), Error);
}

}  // namespace
}  // namespace trajaug
