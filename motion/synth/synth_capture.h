#pragma once
// The embedded procedural capture source: one actor on the LaFAN1 skeleton (22
// joints, published rest offsets), LaFAN1-style takes at 30 Hz in centimetres
// (ZYX Euler). A real piece of procedural animation: footsteps placed from the
// root path and the gait phase, analytic two-bone leg IK onto them, heel-strike
// and toe-off roll, pelvis bob/sway, spine and shoulder counter-rotation, arm
// swing, a stabilised head, a flight phase when running, and idle weight shifts.
// Stride and cadence follow speed as human gait does. The direction mix mimics a
// real session (by moving frames ~85% forward, 8% sideways, 7% backward), the
// strafes at angles through the diagonals.
// Deterministic from the seed, whatever the thread count.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/clip.h"
#include "motion/database.h"
#include "motion/database_builder.h"
#include "motion/skeleton.h"

namespace trajaug {

class YamlMap;

struct SynthOptions {
  uint64_t seed = 1;
  double minutes = 8.0;          // total over all takes
  double forward_fraction = 0.85;  // of moving time, walk and run takes
  double sideways_fraction = 0.08;
  double backward_fraction = 0.07;
  double idle_fraction = 0.06;   // pauses inside the walk and run takes
  double standing_take_s = 12.0; // the pushAndStumble-like standing take
  double run_share = 0.45;       // share of the remaining time in the run take
  int threads = 1;

  // The `synth:` config section; unknown keys and out-of-range values are errors.
  static SynthOptions from_yaml(const YamlMap& section, SynthOptions defaults);
  void validate() const;
};

struct SynthTake {
  Clip clip;  // local transforms of the LaFAN1 skeleton, metres, 30 Hz
  // Ground truth per frame: [frame * 2 + side], side 0 = left, 1 = right; 1 when
  // the toe is planted on the ground.
  std::vector<uint8_t> toe_contact;
  std::vector<GaitSpeed> gait_speed;          // the generator's intent per frame
  std::vector<GaitDirection> gait_direction;
  std::vector<float> step_hz;                 // steps per second, 0 while standing
};

struct SynthCapture {
  Skeleton skeleton;  // LaFAN1 joints and rest offsets (metres), lafan1 profile applied
  std::vector<SynthTake> takes;
};

// The LaFAN1 skeleton: names, parents and the published rest offsets in metres.
Skeleton lafan1_skeleton();

SynthCapture generate_capture(const SynthOptions& options);

// The capture imported with the `lafan1` profile straight from memory: the same
// database `synth-capture` + `import` give (BVH text rounding aside).
MotionDatabase capture_database(const SynthCapture& capture, const ImportOptions& options);

// Writes TAKE.bvh (centimetres, ZYX, 30 Hz) per take and TAKE.contacts.csv with
// the ground-truth toe contacts, into `dir` (created if missing).
void write_capture(const SynthCapture& capture, const std::string& dir);

}  // namespace trajaug
