#pragma once
// PlayerClip: what the report's three.js player shows of one motion: world
// joint positions per frame, which joints are contacts and, per frame, the
// Eq. (5) term of each (its speed while it is below its height threshold),
// the stick's desired direction when a controller was steered, and the clip's
// scores (FS, R, the follow verdict).
//
// On disk it is a .js file the page loads with <script src> (a page opened
// from file:// may not fetch() local files): one comment line, then
//
//   (self.trajaugClips = self.trajaugClips || []).push("BASE64");
//
// where BASE64 is a framed "TAPC" file (motion/file_io.h framing: magic,
// version, body size, body, CRC-32). The body holds the header fields
// uncompressed and the per-frame arrays zlib-compressed; positions are
// millimetres, coded per joint and axis as the residual of a linear
// prediction from the two frames before (zigzag varints), which is small for
// smooth motion. Layout in docs/FORMATS.md ("Player clip"); the page's
// decoder is report/player.js, which checks the same magic, version, size and
// CRC and shows a visible error on a mismatch.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/math.h"

namespace trajaug {

constexpr uint32_t kPlayerClipVersion = 1;
// Positions are stored in whole millimetres; |component| must stay within
// motion/plausibility.h's kMaxAbsPositionM (100 km).
constexpr double kPlayerClipPositionUnitM = 0.001;
// The Eq. (5) term is stored in mm/s (uint16: 0 = above the threshold, else
// 1 + the term, saturating at 65.534 m/s).
constexpr double kPlayerClipSpeedUnitMps = 0.001;
// The page draws a contact red while its Eq. (5) term is at least this (m/s):
// Eq. (5) counts every speed below the threshold; the floor keeps the
// millimetre noise of a planted foot green.
constexpr float kDefaultSkateDisplayMps = 0.05f;

struct PlayerClip {
  std::string label;       // above the view, e.g. "TrajAug / LMM"
  std::string group;       // clips of one group play side by side (reproduce: the test set)
  std::string dataset;     // may be empty
  std::string controller;  // may be empty
  std::string source;      // where it came from (file, range, run), shown as a tooltip
  std::string follow;      // the follow verdict (eval/follow.h); empty: not judged
  float fps = 60.0f;
  int frames = 0;
  std::vector<std::string> joint_names;
  std::vector<int> parents;  // -1 for a root; parents[j] < j
  int root_joint = 0;        // its ground projection is the root path; its links are not drawn
  std::vector<int> contact_joints;
  std::vector<float> contact_thresholds_m;  // Eq. (5)'s height threshold per contact joint
  std::vector<Vec3> positions;    // [frame * joints + joint], world metres, Y up
  std::vector<uint8_t> below;     // [frame * contacts + c]: 1 when the joint is below its threshold
  std::vector<float> skate_mps;   // [frame * contacts + c]: Eq. (5)'s term, |v| when below, else 0
  std::vector<Vec3> stick;        // per frame (x, 0, z), |stick| <= 1; empty: no stick
  double fs_m_per_frame_30hz = 0.0;  // Eq. (5) over the clip, the paper's scale
  double responsiveness_s = 0.0;     // Eq. (6); NaN when there is none (no turns, or none completed)
  int turns = 0, turns_completed = 0;
  float skate_display_mps = kDefaultSkateDisplayMps;

  int num_joints() const { return static_cast<int>(joint_names.size()); }
  int num_contacts() const { return static_cast<int>(contact_joints.size()); }
  // Throws Error naming the clip (label) and the first fault: sizes, parents
  // out of order, a contact or root joint out of range, a non-finite or
  // out-of-range value (naming the frame and joint), a stick longer than 1.
  void validate() const;
};

// The clip as the .js text described above (validates first). The same clip
// always gives the same bytes.
std::string encode_player_clip(const PlayerClip& clip);
// The inverse; `source` names the text in errors. Refuses, naming `source`
// and the fault, text that is not a clip file, bad base64, a short or corrupt
// frame (magic, version, size, CRC), a body whose sizes disagree, or a
// payload that does not decompress to its stated size. Positions, speeds and
// the stick come back quantized (mm, mm/s, 1/32767).
PlayerClip decode_player_clip(const std::string& text, const std::string& source);

// Atomic file versions of the two.
void write_player_clip_file(const std::string& path, const PlayerClip& clip);
PlayerClip read_player_clip_file(const std::string& path);

}  // namespace trajaug
