#pragma once
// Footstep planning for the procedural actor. A gait phase advances at the
// step frequency human gait has at the current speed; each foot's cycle splits
// into stance and swing. Each stance gets a foothold placed from the root path
// at mid-stance (lateral offset, toe-out). Where the next foothold is within a
// few centimetres of the current one (standing), the swing is skipped and the
// foot stays planted, so idle feet never shuffle in place.

#include <array>
#include <vector>

#include "motion/math.h"
#include "motion/synth/root_path.h"

namespace trajaug::synth {

// Human gait at a speed: steps per second and the stance share of a cycle.
// Walking ~1.9 steps/s at 1.4 m/s, running 2.7-3.0 steps/s at 3-5 m/s.
double step_frequency_hz(double speed_mps, double run_blend);
double stance_fraction(double speed_mps, double run_blend);

struct FootGeometry {
  float ankle_height_m = 0.072f;  // ankle above ground, foot flat (< the 8.7 cm heel threshold)
  float toe_height_m = 0.018f;    // toe joint above ground, foot flat (< the 2.2 cm toe threshold)
  float foot_length_m = 0.173f;   // ankle to toe joint
  float heel_back_m = 0.05f;      // heel contact point behind the ankle
};

// A period during which a foot is on the ground.
struct Support {
  double t_start = 0.0, t_end = 0.0;  // planted interval (seconds; beyond the take at its ends)
  double toe_down = 0.0;   // heel-strike roll ends, toe on the ground
  double heel_up = 0.0;    // heel leaves the ground, toe-off roll starts
  Vec3 ground = Vec3::Zero();  // ground point under the ankle
  double yaw = 0.0;            // foot heading
  double heel_strike_rad = 0.0;  // toes-up pitch at touchdown
  double toe_off_rad = 0.0;      // heel-up pitch at liftoff
};

struct Footsteps {
  std::array<std::vector<Support>, 2> supports;  // 0 = left, 1 = right; in time order
  std::vector<double> phase;        // per root sample, cycles (left touchdown at integers)
  std::vector<double> step_hz;      // per root sample
  std::vector<double> stance;       // per root sample
};

Footsteps plan_footsteps(const RootPath& root);

}  // namespace trajaug::synth
