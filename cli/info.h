#pragma once
// `trajaug info FILE`: a summary of a BVH file or a .tadb database.

#include <string>

#include "motion/database.h"

namespace trajaug {

// Frames, duration, bones, fps, ranges, contact rate, and the gait and direction
// histograms (by frames; direction over moving frames only).
std::string describe_database(const MotionDatabase& db);
std::string describe_bvh_file(const std::string& path);
std::string describe_file(const std::string& path);

}  // namespace trajaug
