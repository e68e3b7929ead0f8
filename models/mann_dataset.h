#pragma once
// MANN training pairs from a database with phases: for every frame f whose
// next frame is in the same range, the input X and gating input G at f and
// the output Y at f + 1 (models/mann_layout.h); the window samples clamp at
// the ends of the range.

#include <vector>

#include "models/mann_layout.h"
#include "motion/database.h"

namespace trajaug {

struct MannDataset {
  MannLayout layout;
  std::vector<int> frames;     // the frame f of each pair
  std::vector<float> x, g, y;  // [pairs * size], raw (not normalised)
  int size() const { return static_cast<int>(frames.size()); }
};

// Throws Error if the database has no phases or no pair.
MannDataset build_mann_dataset(const MotionDatabase& db, int threads = 1);

// The database's mean phase amplitude per gait class (database_gait_class)
// and channel, [class * channels + c]; 0 for a class with no frame
// (MannNet::gait_amplitude). Throws Error if the database has no phases.
std::vector<float> mann_gait_amplitudes(const MotionDatabase& db);

// The pose of a world FK result in the root's frame (bones 1..).
void root_frame_pose(const std::vector<Vec3>& world_pos, const std::vector<Quat>& world_rot,
                     const std::vector<Vec3>& world_vel, MannPose& out);

float wrap_pi(float a);

}  // namespace trajaug
