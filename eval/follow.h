#pragma once
// The follow-the-stick gate of evaluation (DESIGN.md "Following"; issue 11):
// foot skating and responsiveness compare controllers only when each went
// where its stick said. A controller that turns on the spot skates little and
// one that flails skates a lot; neither number says anything about its data.
//
// The reference is the character simulation (augment/character_sim.h) on the
// test set's stick: what the stick asks for with the config's speeds. A run
// *follows* when
//   * it travels within +-20% of the simulation's path length from the start
//     (nominal: the simulation run free from the evaluation's start pose),
//   * its root stays within 1 m on average of where the simulation would
//     have taken it over the last moments: every `anchor_s` (2 s) the
//     simulation restarts from the character's own root (position, facing,
//     velocity, acceleration, turning rate) and runs on the stick; the deviation at each frame is the
//     ground distance between the character's root and that simulation's
//     root at the same frame (a free-running simulation would add up every
//     small speed difference over a minute-long set: motion matching on the
//     procedural capture walks 11% slower than the springs ask and drifts
//     6 m from them, while going exactly where the stick says),
//   * while the stick asks it to strafe, it keeps the facing asked for: over
//     the frames whose control is a strafe (ControlStyle::kStrafe), the mean
//     angle between the character's facing (the root's yaw) and that same
//     re-anchored simulation's is at most `max_mean_facing_deviation_deg`
//     (30 degrees). A controller that turns its body to walk forward along a
//     strafe's path lands in the right places but does not do what the stick
//     asks. Forward frames are not counted: there the facing follows the
//     stick's direction and its lag is what responsiveness measures. At full
//     budget the controllers measured keep 3-9 degrees on the scripted strafe
//     and 5-26 on recordings of a person steering (docs/EVALUATION.md), and
//   * it did not diverge: a frame is out of range when a joint (in the root's
//     ground frame) is more than `pose_margin_m` outside the box the training
//     data's poses span, or the root moved faster over the last 0.25 s than
//     `speed_factor` times the training data's fastest 0.25 s; the run
//     diverged when its out-of-range frames add up to `diverged_min_s`
//     (0.25 s: a limb overshooting for a few frames is not a divergence).
// A non-finite pose is an error of run_controller before any of this.

#include <string>
#include <vector>

#include "control/character_sim.h"
#include "control/controller.h"
#include "eval/test_sets.h"
#include "motion/database.h"
#include "motion/skeleton.h"

namespace trajaug {

struct ControllerRecording;

struct FollowOptions {
  double travel_tolerance = 0.2;       // |travelled / nominal - 1| allowed
  double max_mean_deviation_m = 1.0;   // mean root distance to the simulation
  double max_mean_facing_deviation_deg = 30.0;  // mean facing angle to the simulation's while strafing
  double pose_margin_m = 0.3;          // beyond the data's per-joint box: diverged
  double speed_factor = 1.5;           // x the data's top 0.25 s root speed: diverged
  double speed_window_s = 0.25;
  double diverged_min_s = 0.25;        // out-of-range frames, in all, that make a divergence
  double anchor_s = 2.0;               // the re-anchored simulation's horizon
};

// What "the training data's range" is: per joint, the axis-aligned box of its
// position in the root's frame (bone 0: position on the ground, yaw only) over
// every frame, and the fastest root speed over `window_s` within a range.
struct MotionEnvelope {
  std::vector<Vec3> lo, hi;  // per bone; bone 0 is the origin
  double max_root_speed_mps = 0.0;

  // Throws Error for a database without frames.
  static MotionEnvelope of(const MotionDatabase& db, double window_s = 0.25);
};

// The root of the character simulation at every frame of `set`, starting at
// `start`'s root (position on the ground, yaw) at rest: frame f is the state
// after the f-th input, as a controller's frame f is its pose after it.
std::vector<Vec3> simulation_root_path(const TestSet& set, const SimulationOptions& simulation, const Pose& start);

// What score_run needs besides the run and its set: the simulation's free path
// for the set (the nominal), its speeds, and the envelope of the data the
// controller was trained on (or searches).
struct FollowReference {
  std::vector<Vec3> simulation_path;
  SimulationOptions simulation;
  MotionEnvelope envelope;
  FollowOptions options;
};

struct FollowScore {
  double nominal_m = 0.0, travelled_m = 0.0;            // ground path lengths
  double mean_deviation_m = 0.0, p95_deviation_m = 0.0;  // root vs the re-anchored simulation's, same frame
  // Facing vs the same simulation's over the strafe frames; NaN when the set has none.
  int strafe_frames = 0;
  double mean_facing_deviation_deg = 0.0, p95_facing_deviation_deg = 0.0;
  bool diverged = false;
  int first_out_of_range_frame = -1;         // the first out-of-range frame (also when not diverged)
  std::string diverged_reason;     // its joint or speed, with the numbers
  int frames_out_of_range = 0;     // frames with a joint beyond the margin or the speed beyond the limit
  bool follows = false;
  std::string verdict;             // "follows", or every reason it does not, joined by "; "
};

// Throws Error when the run, the set, the reference path and the envelope
// disagree in frames or bones. `skeleton` names the joints in the divergence
// reason.
FollowScore follow_score(const ControllerRecording& run, const Skeleton& skeleton, const TestSet& set,
                         const FollowReference& reference);

}  // namespace trajaug
