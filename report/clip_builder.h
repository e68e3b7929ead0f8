#pragma once
// PlayerClips from the motions trajaug has: world positions of any skeleton,
// a range of a motion database (a .tadb, or a BVH imported on the fly), and a
// controller's evaluation run (eval/controller_run.h). The contact flags and
// speeds are Eq. (5)'s per-frame terms, computed exactly as eval/foot_skating
// does (the same central differences, the same thresholds), so the mean over
// frames of their sum is the clip's FS.

#include <string>
#include <vector>

#include "eval/controller_run.h"
#include "eval/test_sets.h"
#include "motion/database.h"
#include "motion/skeleton.h"
#include "report/player_clip.h"

namespace trajaug {

// Eq. (5)'s inner terms per frame and contact joint (skeleton.roles.contacts
// order): below[f * contacts + c] = world height < the joint's threshold;
// speed_mps = |v| (central difference, one-sided at the ends, at `fps`) when
// below, else 0. Throws Error for the faults foot_skating() refuses.
struct FootSkatingTerms {
  int frames = 0, contacts = 0;
  std::vector<uint8_t> below;
  std::vector<double> speed_mps;
  // Eq. (5): (1/T) sum over frames of sum over contacts of speed_mps.
  double mean_sum_mps() const;
};
FootSkatingTerms foot_skating_terms(const Skeleton& skeleton, const std::vector<Vec3>& world_positions, int frames,
                                    float fps);

// A clip of `frames` frames of world positions ([frame * bones + bone]) of
// `skeleton` (contacts and thresholds from its roles; bone 0 is the root whose
// ground projection is the path). FS from foot_skating(); no stick, no R.
PlayerClip player_clip_from_world(const Skeleton& skeleton, const std::vector<Vec3>& world_positions, int frames,
                                  float fps, const std::string& label);

// Frames [first, first + count) of `db`, which must lie inside one range (the
// differences of Eq. (5) never cross a range boundary). Throws Error naming
// the frames and the range otherwise.
PlayerClip player_clip_from_database(const MotionDatabase& db, int first, int count, const std::string& label);

// A controller's run of `set`: the recording's world positions, the set's
// stick per frame, FS, R and the follow verdict from `score`.
PlayerClip player_clip_from_run(const ControllerRecording& run, const Skeleton& skeleton, const TestSet& set,
                                const ControllerScore& score, const std::string& label);

}  // namespace trajaug
