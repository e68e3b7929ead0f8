#pragma once
// Plausibility bounds on values read in (docs/FORMATS.md "Plausibility bounds").
// A finite but absurd value (3e38 in a BVH channel or a .tadb position) passes
// a finiteness check and becomes inf in the first square or sum downstream
// (foot skating, feature statistics, the first training step). These caps lie
// far beyond any capture and far below float overflow; every reader refuses a
// value outside them, naming the file, the frame and the joint.

#include <cstddef>

namespace trajaug {

// Database and skeleton values, SI units (MotionDatabase::validate, Skeleton::validate).
constexpr float kMaxAbsPositionM = 1.0e5f;             // |component| of a position or offset: 100 km
constexpr float kMaxAbsVelocityMps = 1.0e10f;          // |component| of a linear velocity
constexpr float kMaxAbsAngularVelocityRadps = 1.0e6f;  // |component| of an angular velocity
constexpr float kMinDatabaseFps = 1.0f;                // database frame rate, Hz
constexpr float kMaxDatabaseFps = 10000.0f;

// BVH values in the file's own units (parse_bvh): OFFSET and position channels,
// and rotation channels in degrees (unwrapped angles of many turns are legal).
constexpr double kBvhMaxAbsLength = 1.0e7;    // 100 km in centimetres
constexpr double kBvhMaxAbsAngleDeg = 1.0e6;  // ~2800 turns
constexpr size_t kBvhMaxNameBytes = 4096;     // a joint name (the .tadb reader's cap)

}  // namespace trajaug
