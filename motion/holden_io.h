#pragma once
// Interop with the Learned Motion Matching reference (orangeduck/Motion-Matching):
// its `database.bin` layout, all little-endian, no header or checksum:
//
//   uint32 F, uint32 B, float32[F*B*3]   bone positions (local; bone 0 = simulation bone, world)
//   uint32 F, uint32 B, float32[F*B*3]   bone velocities
//   uint32 F, uint32 B, float32[F*B*4]   bone rotations (w, x, y, z)
//   uint32 F, uint32 B, float32[F*B*3]   bone angular velocities
//   uint32 B, int32[B]                   bone parents
//   uint32 R, int32[R]                   range starts
//   uint32 R, int32[R]                   range stops (exclusive)
//   uint32 F, uint32 C, uint8[F*C]       contact states
//
// The format has no names, rate or labels: the reader takes a template skeleton
// (names and roles) and a rate, and re-infers gait labels with the profile.

#include <string>

#include "motion/database.h"
#include "motion/skeleton_profile.h"

namespace trajaug {

void save_holden_database(const std::string& path, const MotionDatabase& db);

// `names` gives the bone names in file order (bone 0 included); empty means
// "bone0", "bone1", ... Roles and the mirror map come from `profile` when given
// (nullptr: none). Refuses truncated files, inconsistent counts, non-finite values.
MotionDatabase load_holden_database(const std::string& path, const std::vector<std::string>& names,
                                    const SkeletonProfile* profile, float fps);

}  // namespace trajaug
