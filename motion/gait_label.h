#pragma once
// Gait labels from motion (DESIGN.md "Conventions", labels): the speed class
// from the root's ground speed, the direction class from the angle between
// the facing and the velocity. One rule for the importer, the Holden
// database.bin reader, the augmentation's strafe labels and the class a
// learned controller is fed for a control (control/features.h).

#include "motion/database.h"
#include "motion/math.h"
#include "motion/skeleton_profile.h"

namespace trajaug {

// Signed angle in degrees, [-180, 180], from `facing` to `velocity` about +Y
// (positive: the velocity points to the facing's left, +X of a +Z facing):
// atan2 of the cross product's Y and the dot product of the two world
// vectors, the ground-plane angle for a yaw-only facing. A zero velocity
// gives 0.
float facing_to_velocity_deg(const Vec3& facing, const Vec3& velocity);

// The direction class of a facing-vs-velocity angle (its sign is ignored):
// forward when |angle| <= t.forward_within_deg, else backward when
// |angle| >= t.backward_beyond_deg, else sideways.
GaitDirection gait_direction_from_angle(float angle_deg, const GaitThresholds& t);

// Gait of one frame from the root's ground speed and the facing-vs-velocity
// angle: idle (and forward) below t.idle_below_mps, run above
// t.run_above_mps, walk between; the direction from gait_direction_from_angle.
void infer_gait(float speed_mps, float angle_deg, const GaitThresholds& t, GaitSpeed* speed, GaitDirection* direction);

struct GaitLabel {
  GaitSpeed speed = GaitSpeed::kIdle;
  GaitDirection direction = GaitDirection::kForward;
};

// The label of a root moving with `velocity` (world, m/s; its ground-plane
// norm is the speed) while facing `facing` (world): infer_gait of that speed
// and facing_to_velocity_deg, the angle taken as 0 below 1e-6 m/s.
GaitLabel gait_from_velocity(const Vec3& velocity, const Vec3& facing, const GaitThresholds& t);

}  // namespace trajaug
