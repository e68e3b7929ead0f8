#pragma once
// Database -> clips of the capture skeleton (the simulation bone folded back into
// the capture root, world space), one per range, and BVH files of them.

#include <string>
#include <vector>

#include "motion/clip.h"
#include "motion/database.h"
#include "motion/skeleton.h"

namespace trajaug {

// The capture skeleton (bone 0 dropped, indices shifted down by one).
Skeleton capture_skeleton(const MotionDatabase& db);
// The frames of one range as a clip of capture_skeleton(db) at db.fps.
Clip range_clip(const MotionDatabase& db, int range);
// One BVH per range into `dir` (created if missing), named SOURCE[_mirror]_rN.bvh
// (characters outside [A-Za-z0-9_.-] become '_'), lengths in file units of
// `units_to_m` (default centimetres), ZYX Euler. Each file's joint offsets are
// that range's own frame-0 local translations: a mirrored range carries the
// other side's bone lengths, which the skeleton's offsets would bend. Returns the
// paths written.
std::vector<std::string> export_database_bvh(const MotionDatabase& db, const std::string& dir,
                                             float units_to_m = 0.01f);

}  // namespace trajaug
