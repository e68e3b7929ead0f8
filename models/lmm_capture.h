#pragma once
// The second embedded source (issue 11): LaFAN1-skeleton locomotion written by
// the Learned Motion Matching reference nets (shared/reference/holden-lmm,
// trained on real LaFAN1) driven by generated control trajectories (paper §3.2,
// augment/control_generator.h). Network motion: smooth, with some foot skating
// and the toes a little under the floor where the nets put them (measured in
// docs/SYNTH_CAPTURE.md). The takes are written in the form of the procedural
// capture and of LaFAN1 itself: the 22 LaFAN1 joints with the published rest
// offsets, 30 Hz, centimetres, ZYX Euler, so `trajaug import DIR --profile
// lafan1 --mirror` reads them like LaFAN1.
//
// Per take k (of `takes`, each minutes * 60 / takes seconds long):
//   1. controls: generate_controls() at 60 Hz with seed mix_seed(seed, k) and
//      class weights from the shares below (strafe windows hold a random facing,
//      so they cover sideways and backward travel evenly; the path's tight
//      segments and the strafe facings give sharp turns and turns on the spot);
//   2. the nets: an LmmController (models/lmm_controller.h, default options,
//      the character simulation's speeds from `simulation`) reset at the origin
//      facing the first control, stepped once per control frame; the output's
//      simulation bone and Hips compose into the world Hips transform, every
//      other joint keeps its local rotation (offsets stay the skeleton's);
//      with foot_lock, the toes are locked on the nets' contacts first (on the
//      skeleton's offsets, so the lock holds in the written file);
//   3. 60 -> 30 Hz: output frame j is 60 Hz frame 2j after a centred
//      [1/4, 1/2, 1/4] low-pass (positions componentwise, rotations as
//      hemisphere-aligned weighted quaternion sums, renormalised; edges clamp),
//      which removes what 30 Hz cannot hold without shifting anything in time.
// Takes are independent, so threads change nothing: the same options and nets
// give the same bytes.

#include <cstdint>
#include <string>
#include <vector>

#include "control/character_sim.h"
#include "control/control_generator.h"
#include "control/control_input.h"
#include "models/lmm_controller.h"
#include "motion/clip.h"
#include "motion/database.h"
#include "motion/database_builder.h"
#include "motion/skeleton.h"

namespace trajaug {

class YamlMap;

struct LmmCaptureOptions {
  uint64_t seed = 1;
  double minutes = 8.0;  // total over all takes, at the written rate
  int takes = 4;
  // Direction bias: the share of moving control windows steered forward (the
  // character faces its travel); the others strafe with a random held facing.
  // 1 = forward only; 0 = travel direction uniform relative to the facing.
  double direction_bias = 0.7;
  double idle_share = 0.1;  // of all windows (half idle_forward, half idle_strafe: turns on the spot)
  double run_share = 0.4;   // of the moving windows
  int window_min_frames = 120, window_max_frames = 600;  // control windows, at 60 Hz
  // Lock the toes while the nets say they are in contact (augment/foot_lock.h,
  // as motion matching does). Off by default: the source is the nets' motion.
  bool foot_lock = false;
  SimulationOptions simulation;  // the stick -> velocity speeds the nets are steered with
  int threads = 1;

  // A mapping with keys seed, minutes, takes, direction_bias, idle_share,
  // run_share, window_min_frames, window_max_frames, foot_lock (all optional); unknown
  // keys and out-of-range values throw Error naming the file and key.
  static LmmCaptureOptions from_yaml(const YamlMap& section, LmmCaptureOptions defaults);
  // Throws Error naming the first bad option ("lmm capture: direction_bias ...").
  void validate() const;
  // The control generator's options for take k (validated by the generator).
  ControlOptions control_options(int take) const;
  // Frames of each take at 30 Hz.
  int take_frames() const;
  // Every option that changes the output, as canonical text (cache keys).
  std::string key_text() const;
};

struct LmmTake {
  Clip clip;  // local transforms of the LaFAN1 skeleton, metres, 30 Hz
  // Per 30 Hz frame: [frame * 2 + side], side 0 = left, 1 = right; the nets'
  // own toe contact outputs.
  std::vector<uint8_t> toe_contact;
  std::vector<GaitSpeed> gait_speed;  // the control's intent per 30 Hz frame
  std::vector<GaitDirection> gait_direction;
  double travelled_m = 0.0;             // the nets' root path length
  double nominal_m = 0.0;               // the character simulation's path length for the same controls
  int transitions = 0, recoveries = 0;  // LmmController counters
};

struct LmmCapture {
  Skeleton skeleton;  // the LaFAN1 skeleton the takes are written on
  std::vector<LmmTake> takes;
};

// `lafan1` is the LaFAN1 skeleton (lafan1_skeleton() of motion/synth): its 22
// joints must be the nets' bones after the simulation bone, in order, with the
// same parents; otherwise Error. Throws Error on bad options.
LmmCapture generate_lmm_capture(const LmmNets& nets, const Skeleton& lafan1, const LmmCaptureOptions& options);

// The capture imported with the `lafan1` profile straight from memory: the
// database `synth-capture --from-lmm` + `import --profile lafan1` give (BVH
// text rounding aside).
MotionDatabase lmm_capture_database(const LmmCapture& capture, const ImportOptions& options);

// Writes TAKE.bvh (centimetres, ZYX, 30 Hz) and TAKE.contacts.csv (frame,
// left_toe_contact, right_toe_contact, gait, direction: the nets' contacts and
// the control's intent) per take into `dir` (created if missing); every file
// appears together or none does.
void write_lmm_capture(const LmmCapture& capture, const std::string& dir);

}  // namespace trajaug
