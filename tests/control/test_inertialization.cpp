#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "control/inertialization.h"
#include "motion/math.h"

namespace trajaug {
namespace {

// Two bones; bone 0 is the root, which the controllers move themselves
// (first_bone = 1), so the inertializer must leave it alone.
struct TwoBonePose {
  std::vector<Vec3> pos{Vec3::Zero(), Vec3::Zero()}, vel{Vec3::Zero(), Vec3::Zero()},
      angvel{Vec3::Zero(), Vec3::Zero()};
  std::vector<Quat> rot{Quat::Identity(), Quat::Identity()};
};

float angle_between(const Quat& a, const Quat& b) { return a.angularDistance(b); }

// The offsets decay as a critically damped spring whose "half-life" h sets
// the half damping y = 2 ln 2 / h (control/spring.h, Holden's convention).
// An offset x0 that starts at rest (no velocity offset) follows
// x(t) = x0 (1 + y t) e^(-y t); after one half-life that is
// (1 + 2 ln 2) / 4 = 0.5966 of x0: "about half" (the exact half is reached at
// 1.21 h). The tolerance 1e-4 covers the 1e-5 s the spring adds to h (a
// relative change of -1e-4 in y, +5e-5 in the fraction) and float rounding
// over the 6 exact steps (~1e-6); a wrong damping factor (e.g. 4 ln 2 / h:
// 0.236, or ln 2 / h: 0.847) is far outside it.
TEST(Inertialization, AnOffsetDecaysWithItsHalfLife) {
  const float halflife = 0.1f, dt = halflife / 6.0f;
  TwoBonePose src, dst;
  src.pos[1] = Vec3(0.4f, 0.0f, 0.0f);
  src.rot[1] = quat_yaw(0.6f);
  Inertializer in(2);
  in.transition(src.pos.data(), src.rot.data(), src.vel.data(), src.angvel.data(), dst.pos.data(), dst.rot.data(),
                dst.vel.data(), dst.angvel.data(), 1, 2);
  TwoBonePose out;
  for (int k = 0; k < 6; ++k) {
    in.update(dst.pos.data(), dst.rot.data(), dst.vel.data(), dst.angvel.data(), halflife, dt, 1, 2, out.pos.data(),
              out.rot.data(), out.vel.data(), out.angvel.data());
  }
  const double expected = (1.0 + 2.0 * std::log(2.0)) / 4.0;
  EXPECT_NEAR(out.pos[1].x() / 0.4, expected, 1e-4);
  EXPECT_NEAR(angle_between(out.rot[1], dst.rot[1]) / 0.6, expected, 1e-4);
  EXPECT_NEAR(out.pos[1].x() / 0.4, 0.5, 0.1);  // about half remains
  // Twice as long: (1 + 4 ln 2) e^(-4 ln 2) = 0.236; it keeps decaying.
  for (int k = 0; k < 6; ++k) {
    in.update(dst.pos.data(), dst.rot.data(), dst.vel.data(), dst.angvel.data(), halflife, dt, 1, 2, out.pos.data(),
              out.rot.data(), out.vel.data(), out.angvel.data());
  }
  EXPECT_NEAR(out.pos[1].x() / 0.4, (1.0 + 4.0 * std::log(2.0)) / 16.0, 1e-4);
  EXPECT_EQ(out.pos[0], Vec3::Zero());  // bones before first_bone are not touched
}

// A switch from one clip to another must not pop: at the instant of the
// switch the output is the pose that was shown (position, rotation,
// velocity, angular velocity), although the new source differs by 0.5 m,
// 1 rad, 2 m/s and 3 rad/s; one small step later it has moved on with the
// shown velocity, not jumped toward the new source.
TEST(Inertialization, PositionAndVelocityAreContinuousAcrossASwitch) {
  TwoBonePose shown, next;
  shown.pos[1] = Vec3(0.1f, 0.9f, 0.2f);
  shown.rot[1] = quat_yaw(0.2f);
  shown.vel[1] = Vec3(1.0f, 0.0f, 0.5f);
  shown.angvel[1] = Vec3(0.0f, 0.7f, 0.0f);
  next.pos[1] = shown.pos[1] + Vec3(0.5f, 0.0f, 0.0f);
  next.rot[1] = quat_yaw(1.2f);
  next.vel[1] = shown.vel[1] + Vec3(0.0f, 0.0f, 2.0f);
  next.angvel[1] = shown.angvel[1] + Vec3(0.0f, 3.0f, 0.0f);
  Inertializer in(2);
  in.transition(shown.pos.data(), shown.rot.data(), shown.vel.data(), shown.angvel.data(), next.pos.data(),
                next.rot.data(), next.vel.data(), next.angvel.data(), 1, 2);
  TwoBonePose out;
  in.update(next.pos.data(), next.rot.data(), next.vel.data(), next.angvel.data(), 0.1f, 0.0f, 1, 2, out.pos.data(),
            out.rot.data(), out.vel.data(), out.angvel.data());
  EXPECT_LT((out.pos[1] - shown.pos[1]).norm(), 1e-6f);
  EXPECT_LT(angle_between(out.rot[1], shown.rot[1]), 1e-5f);
  EXPECT_LT((out.vel[1] - shown.vel[1]).norm(), 1e-6f);
  EXPECT_LT((out.angvel[1] - shown.angvel[1]).norm(), 1e-6f);

  // One step of dt = 1 ms (the source held still, so only the offset moves):
  // the offset x keeps x' = the shown-minus-new velocity, and its
  // acceleration is bounded by y^2 |x0| + 2 y |v0| = 192 * 0.5 + 27.7 * 2 =
  // 152 m/s^2 (y = 13.9/s for h = 0.1 s), so the position moves by
  // -2 m/s * dt within 0.5 * 152 * dt^2 = 8e-5 m and the velocity changes by
  // at most 152 * dt = 0.15 m/s. Without the velocity offset it would be 2 m/s
  // off; without the position offset 0.5 m.
  const float dt = 1e-3f;
  TwoBonePose out2;
  in.update(next.pos.data(), next.rot.data(), next.vel.data(), next.angvel.data(), 0.1f, dt, 1, 2, out2.pos.data(),
            out2.rot.data(), out2.vel.data(), out2.angvel.data());
  const Vec3 predicted = out.pos[1] + (shown.vel[1] - next.vel[1]) * dt;
  EXPECT_LT((out2.pos[1] - predicted).norm(), 1e-4f);
  EXPECT_LT((out2.vel[1] - shown.vel[1]).norm(), 0.16f);
}

TEST(Inertialization, ClearRemovesTheOffsets) {
  TwoBonePose shown, next;
  shown.pos[1] = Vec3(1.0f, 0.0f, 0.0f);
  Inertializer in(2);
  in.transition(shown.pos.data(), shown.rot.data(), shown.vel.data(), shown.angvel.data(), next.pos.data(),
                next.rot.data(), next.vel.data(), next.angvel.data(), 1, 2);
  in.clear();
  TwoBonePose out;
  in.update(next.pos.data(), next.rot.data(), next.vel.data(), next.angvel.data(), 0.1f, 0.0f, 1, 2, out.pos.data(),
            out.rot.data(), out.vel.data(), out.angvel.data());
  EXPECT_EQ(out.pos[1], next.pos[1]);
}

}  // namespace
}  // namespace trajaug
