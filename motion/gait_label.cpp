#include "motion/gait_label.h"

#include <cmath>

namespace trajaug {

float facing_to_velocity_deg(const Vec3& facing, const Vec3& velocity) {
  return std::atan2(facing.cross(velocity).y(), facing.dot(velocity)) * kRadToDegF;
}

GaitDirection gait_direction_from_angle(float angle_deg, const GaitThresholds& t) {
  const float a = std::abs(angle_deg);
  return a <= t.forward_within_deg    ? GaitDirection::kForward
         : a >= t.backward_beyond_deg ? GaitDirection::kBackward
                                      : GaitDirection::kSideways;
}

void infer_gait(float speed_mps, float angle_deg, const GaitThresholds& t, GaitSpeed* speed, GaitDirection* direction) {
  if (speed_mps < t.idle_below_mps) {
    *speed = GaitSpeed::kIdle;
    *direction = GaitDirection::kForward;
    return;
  }
  *speed = speed_mps > t.run_above_mps ? GaitSpeed::kRun : GaitSpeed::kWalk;
  *direction = gait_direction_from_angle(angle_deg, t);
}

GaitLabel gait_from_velocity(const Vec3& velocity, const Vec3& facing, const GaitThresholds& t) {
  const float speed = Vec3(velocity.x(), 0.0f, velocity.z()).norm();
  // Below 1e-6 m/s the velocity has no direction worth naming.
  const float angle = speed > 1e-6f ? facing_to_velocity_deg(facing, velocity) : 0.0f;
  GaitLabel g;
  infer_gait(speed, angle, t, &g.speed, &g.direction);
  return g;
}

}  // namespace trajaug
