#pragma once
// Foot skating, Eq. (5) of the paper: per frame, the sum over contact joints of
// the joint's speed where its height is under the joint's threshold; the mean
// over frames. Speeds are world-space, from finite differences of world
// positions at the motion's own rate, so the same function scores a database,
// a BVH and a controller's output.

#include <string>
#include <vector>

#include "motion/database.h"
#include "motion/math.h"
#include "motion/skeleton.h"

namespace trajaug {

struct FootSkating {
  double metres_per_second = 0.0;  // mean over frames of sum_j |v_j| * [h_j < threshold_j]
  double metres_per_frame_30hz = 0.0;  // the paper's scale: the same divided by 30
  int frames = 0;
};

// `world_positions` is [frame * bones + bone] at `fps`; contact joints and
// thresholds from `skeleton.roles.contacts`. Frame f's speed is the central
// difference (one-sided at the ends) of each joint's world position.
FootSkating foot_skating(const Skeleton& skeleton, const std::vector<Vec3>& world_positions, int frames, float fps);

// Over every range of a database (differences never cross a range boundary).
FootSkating foot_skating(const MotionDatabase& db);

// The thresholds a skeleton scores with, for reports: "LeftToe 2.2 cm,
// RightToe 2.2 cm, ..." (roles.contacts order). They are set at import, from
// the profile or calibrated from the source (calibrate_contact_thresholds in
// motion/database_builder.h), and travel with the database.
std::string contact_thresholds_text(const Skeleton& skeleton);

}  // namespace trajaug
