#pragma once
// What a player (real or simulated) asks of a locomotion controller each frame
// (DESIGN.md "The types everything passes"): a stick on the ground plane, a gait,
// and, while strafing, the facing to hold. A ControlTrajectory is a sequence of
// them at one rate plus the path they were derived from.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/math.h"

namespace trajaug {

enum class ControlGait : uint8_t { kIdle = 0, kWalk = 1, kRun = 2 };
enum class ControlStyle : uint8_t { kForward = 0, kStrafe = 1 };
constexpr int kNumControlClasses = 6;  // {idle, walk, run} x {forward, strafe}

const char* control_gait_name(ControlGait g);
const char* control_style_name(ControlStyle s);

struct ControlInput {
  Vec3 stick = Vec3::Zero();     // world frame, y = 0; |stick| in [0, 1] is the magnitude
  ControlGait gait = ControlGait::kIdle;
  ControlStyle style = ControlStyle::kForward;
  Vec3 facing = Vec3::UnitZ();   // unit, y = 0: the direction to face while strafing

  // Index of the gait one-hot: gait * 2 + style.
  int gait_class() const { return static_cast<int>(gait) * 2 + static_cast<int>(style); }
};

struct ControlTrajectory {
  float fps = 60.0f;
  std::vector<ControlInput> inputs;  // one per frame
  std::vector<Vec3> path;            // the control path position per frame (may be empty for recorded control)
  std::vector<int> window_starts;    // first frame of each control window (ascending, first = 0)
  std::string source;                // "generated seed N", a file name, ...

  int num_frames() const { return static_cast<int>(inputs.size()); }
  // Throws Error naming the first fault: non-finite values, |stick| > 1 + 1e-4,
  // a stick or facing off the ground plane, a non-unit facing, path size, windows.
  void validate() const;
};

}  // namespace trajaug
