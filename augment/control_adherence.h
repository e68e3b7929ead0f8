#pragma once
// Does synthesized motion go where its controls said? (issue 14: an augmenter
// that ignores its controls must fail a test.) The reference is the character
// simulation (control/character_sim.h) on the controls — what the springs make
// of the stick, as every controller is asked to follow it — restarted from the
// root's own state (position, yaw, velocity) every `anchor_s`, so a small
// speed difference does not add up. Per moving gait, over the frames whose
// simulation moves at least `min_speed_mps`:
//   * speed error: | |v| - |w| | / |w|, v the root's ground velocity (central
//     difference over +-`window_s` inside its range), w the simulation's;
//   * direction error: the angle between v and w, in degrees.
// Frames of a range's first and last window_s are not counted.

#include <vector>

#include "control/character_sim.h"
#include "control/control_input.h"
#include "motion/database.h"

namespace trajaug {

struct ControlAdherenceOptions {
  double window_s = 0.1;
  double anchor_s = 0.5;
  double min_speed_mps = 0.3;
};

struct GaitAdherence {
  int frames = 0;
  double mean_speed_error = 0.0;         // relative
  double mean_direction_error_deg = 0.0;
};

struct ControlAdherence {
  GaitAdherence gait[3];  // GaitSpeed order; idle stays empty
};

// `db` holds the frames `controls` drove, frame for frame (a synthesized segment:
// synthesize()'s output). Throws Error when their frame counts differ.
ControlAdherence control_adherence(const MotionDatabase& db, const ControlTrajectory& controls,
                                   const SimulationOptions& simulation, const ControlAdherenceOptions& options = {});

}  // namespace trajaug
