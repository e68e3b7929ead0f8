#pragma once
// `trajaug info FILE`: a summary of a BVH file or a .tadb database.

#include <string>

#include "motion/database.h"

namespace trajaug {

// Frames, duration, bones, fps, ranges, contact rate, and the gait and direction
// histograms (by frames; direction over moving frames only).
std::string describe_database(const MotionDatabase& db);
// For a BVH, `profile` (or, when empty, the first embedded profile whose joints
// the file has) gives the labels for the gait and direction histograms and the
// foot-skating thresholds; `contact_thresholds` ("profile" or "calibrate";
// empty: the profile's own choice) overrides where the thresholds come from.
// The thresholds used (and the calibrated floor) are printed.
std::string describe_bvh_file(const std::string& path, const std::string& profile,
                              const std::string& contact_thresholds = "");
std::string describe_file(const std::string& path, const std::string& profile,
                          const std::string& contact_thresholds = "");

}  // namespace trajaug
