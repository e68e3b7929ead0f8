#include "control/control_input.h"

#include <cmath>

#include "motion/error.h"

namespace trajaug {

const char* control_gait_name(ControlGait g) {
  switch (g) {
    case ControlGait::kIdle: return "idle";
    case ControlGait::kWalk: return "walk";
    case ControlGait::kRun: return "run";
  }
  return "?";
}

const char* control_style_name(ControlStyle s) { return s == ControlStyle::kStrafe ? "strafe" : "forward"; }

void ControlTrajectory::validate() const {
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("control trajectory '{}': rate {} is not positive", source, fps);
  if (!path.empty() && path.size() != inputs.size()) {
    fail("control trajectory '{}': {} path points for {} frames", source, path.size(), inputs.size());
  }
  for (size_t i = 0; i < inputs.size(); ++i) {
    const ControlInput& c = inputs[i];
    if (!c.stick.allFinite() || !c.facing.allFinite()) fail("control trajectory '{}': frame {} is not finite", source, i);
    if (c.stick.norm() > 1.0f + 1e-4f) fail("control trajectory '{}': frame {} stick magnitude {} exceeds 1", source, i, c.stick.norm());
    if (std::abs(c.stick.y()) > 1e-6f || std::abs(c.facing.y()) > 1e-6f) {
      fail("control trajectory '{}': frame {} leaves the ground plane (y must be 0)", source, i);
    }
    if (std::abs(c.facing.norm() - 1.0f) > 1e-3f) fail("control trajectory '{}': frame {} facing is not a unit vector", source, i);
    if (static_cast<int>(c.gait) > 2 || static_cast<int>(c.style) > 1) fail("control trajectory '{}': frame {} has an unknown gait", source, i);
    if (!path.empty() && !path[i].allFinite()) fail("control trajectory '{}': path point {} is not finite", source, i);
  }
  for (size_t w = 0; w < window_starts.size(); ++w) {
    const int s = window_starts[w];
    if ((w == 0 && s != 0) || (w > 0 && s <= window_starts[w - 1]) || s >= num_frames()) {
      fail("control trajectory '{}': window {} starts at frame {}, expected ascending starts from 0 inside the {} frames",
           source, w, s, num_frames());
    }
  }
}

}  // namespace trajaug
