#pragma once
// BVH read/write. The reader takes any hierarchy, per-joint CHANNELS in any order
// and count (3 or 6), End Sites, tabs, CRLF or CR-only line ends and a UTF-8 BOM.
// It is one pass with std::from_chars. Every malformed input throws Error with
// "FILE:LINE: what; expected ..., found ..." and nothing is half-built. Values
// beyond the plausibility bounds of motion/plausibility.h (lengths, angles, name
// bytes) are refused naming the line, frame, joint and channel; names in messages
// are cut (shorten()).
//
// BvhFile is the file as written (file units, degrees); bvh_to_clip and
// clip_to_bvh convert at the border to metres and quaternions.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "motion/clip.h"
#include "motion/math.h"
#include "motion/skeleton.h"

namespace trajaug {

enum class BvhChannel : uint8_t { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

struct BvhJoint {
  std::string name;
  int parent = -1;
  Vec3 offset = Vec3::Zero();        // file units
  std::vector<BvhChannel> channels;  // in file order
  bool has_end_site = false;
  Vec3 end_site = Vec3::Zero();
};

struct BvhFile {
  std::vector<BvhJoint> joints;
  int num_frames = 0;
  double frame_time_s = 0.0;
  int num_channels = 0;       // sum over joints
  std::vector<float> values;  // [frame * num_channels + channel], file units and degrees
};

// Hard caps against hostile files (DESIGN.md "Parsers are ... bounded").
constexpr int kBvhMaxJoints = 4096;
constexpr int kBvhMaxDepth = 256;
constexpr int64_t kBvhMaxFrames = 50'000'000;
constexpr int64_t kBvhMaxFileBytes = int64_t{4} << 30;
constexpr double kBvhMinFrameTime = 1e-4;  // 10 kHz
constexpr double kBvhMaxFrameTime = 1.0;   // 1 Hz

BvhFile parse_bvh(std::string_view text, const std::string& source);
BvhFile read_bvh(const std::string& path);

// Text of a BVH file; numbers with 6 decimals (positions) and 6 (angles).
std::string format_bvh(const BvhFile& bvh);
// Atomic: writes PATH.tmp.PID then renames.
void write_bvh(const std::string& path, const BvhFile& bvh);

// Skeleton (names, parents, offsets in metres) of a parsed file; roles and the
// mirror map are left for a SkeletonProfile to fill.
Skeleton bvh_skeleton(const BvhFile& bvh, float units_to_m);
// Local transforms per frame: a joint's position channels replace the matching
// offset components; rotation channels compose in their file order.
Clip bvh_to_clip(const BvhFile& bvh, float units_to_m, const std::string& name);
// The inverse: 6 channels (XYZ position, then rotations in `order`) on the root
// and 3 rotation channels elsewhere, lengths divided by units_to_m. Every leaf
// gets an End Site continuing its bone by its own offset (5 cm along local +Y
// for a zero-length leaf), never a zero-length one.
BvhFile clip_to_bvh(const Skeleton& skeleton, const Clip& clip, float units_to_m,
                    const EulerOrder& order);

}  // namespace trajaug
