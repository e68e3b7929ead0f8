#pragma once
// Recorded human control: the person steering Holden's Learned Motion Matching
// demo (`reference/holden-lmm/simulation_*.bin`) and gamepad logs in CSV. Both
// become a ControlTrajectory, the "Manual" source of controls (paper §5) and a
// held-out test set (DESIGN.md "Test control sets").
//
// simulation_*.bin (little endian, no header): five blocks, each a uint32 frame
// count N then N float32 vectors, 60 Hz, metres, Y up:
//   positions (3), velocities (3), accelerations (3), rotations (4: w, x, y, z),
//   angular velocities (3).
// The position block runs ~0.2 s ahead of the others: it is the simulated
// position + 0.2028 s * velocity + 0.0016 s^2 * acceleration (see the folder's
// README). The path of the character is therefore rebuilt from the velocities.
//
// Gamepad CSV (one header line, then one line per frame):
//   frame,stick_x,stick_z,gait,facing_x,facing_z
// frame: consecutive integers from 0; stick_x/stick_z: the stick on the ground
// plane in the world frame, |stick| <= 1; gait: one of
//   idle, walk, run, idle_strafe, walk_strafe, run_strafe
// (the six ControlInput classes, gait x style; forward gaits carry no suffix,
// unlike control_class_name's "walk_forward"); facing_x/facing_z: the unit
// ground-plane direction to face while strafing. Numbers are C-locale decimals
// (std::from_chars; a leading '+' is accepted). Cells may carry spaces or tabs;
// a UTF-8 BOM and LF, CRLF or CR line ends are accepted; blank lines are
// ignored. The rate is not in the file: the reader takes it (default 60 Hz).

#include <string>
#include <utility>
#include <vector>

#include "control/character_sim.h"
#include "control/control_input.h"
#include "motion/math.h"

namespace trajaug {

// Holden's recorded character simulation, one entry per frame at `fps`.
struct RecordedSimulation {
  float fps = 60.0f;
  std::vector<Vec3> positions;           // m, world; ~0.2 s ahead of the others (see above)
  std::vector<Vec3> velocities;          // m/s, world
  std::vector<Vec3> accelerations;       // m/s^2, world
  std::vector<Quat> rotations;           // unit, world (a yaw in the shipped files)
  std::vector<Vec3> angular_velocities;  // rad/s, world
  std::string source;                    // the file it came from, for messages

  int num_frames() const { return static_cast<int>(velocities.size()); }
  // Throws Error naming `source` and the first fault: blocks of different
  // lengths, no frames, a non-finite value (block and frame), a rotation whose
  // norm is off 1 by more than 1e-3.
  void validate() const;
};

// Caps for a hostile file: 64 MiB and 4 million frames (the shipped files are
// 0.6 MiB / 9147 frames).
constexpr int64_t kMaxRecordedFileBytes = int64_t{64} << 20;
constexpr uint32_t kMaxRecordedFrames = 4u << 20;

// Reads and validates a simulation_*.bin. Throws Error naming the file and the
// fault: truncated blocks, counts above the cap, counts that differ between
// blocks, trailing bytes after the fifth block, and every validate() fault.
RecordedSimulation read_recorded_simulation(const std::string& path);
// Writes the same format (atomically; validates first).
void write_recorded_simulation(const std::string& path, const RecordedSimulation& sim);

// How recorded motion becomes stick, gait and style. Speeds default to the
// character simulation's desired speeds (DESIGN.md "Character simulation"); fill
// them from the same config so the stick reproduces the recorded speed there.
//
// Per frame, with v the recorded velocity projected on the ground, f the
// facing (rotation * +Z, projected and normalised) and (v_side, v_fwd) the
// velocity in the facing frame:
//  * idle when |v| < idle_below_mps: stick = 0, style forward (no direction to
//    strafe in).
//  * Otherwise the gait speed model is Holden's ellipse: a full stick in a
//    direction d (character frame) asks for the velocity (side * d_x,
//    fwd * d_z), with fwd = forward speed when d_z >= 0 else backward speed.
//    Along v's direction the ellipse has radius r_walk (walk speeds) and r_run
//    (run speeds). The gait is run when |v| > r_walk + run_fraction *
//    (r_run - r_walk) (defaults: forward 2.875, sideways 2.25, backward 1.875
//    m/s), else walk. A fixed speed threshold cannot work here: backward
//    running (2.5 m/s) is slower than forward walking can be (the walk
//    recording reaches 2.0 m/s).
//  * stick direction = v / |v|; stick magnitude = |(v_side / side, v_fwd / fwd)|
//    with the speeds of the frame's gait, clamped to 1. This is the stick under
//    which the ellipse model asks for exactly |v|: speed / (max speed of the gait
//    in that direction). Walking faster than the walk ellipse clamps to 1 (the
//    walk recording walks forward at up to 2.0 m/s against 1.75: ~26% of its
//    frames; in the run recording ~31%, mostly 1.75-2.9 m/s forward frames
//    labelled walk). The demo blends walk and run speeds with a smoothed gait
//    value and scales them by the analog stick, so speed alone cannot separate
//    a partial run stick from a full walk; the midpoint rule decides.
//  * style strafe when the angle between f and v exceeds strafe_beyond_deg;
//    a run of consecutive strafe frames shorter than min_strafe_frames is set
//    back to forward (a forward turn swings the velocity ahead of the facing for
//    a few frames; the recordings' real strafing lasts much longer).
//  * facing = f on every frame (controllers read it only while strafing).
// The velocity lags the stick by the simulation's spring (~0.27 s half-life);
// the derived stick is that lagged intent, not the raw stick.
struct RecordedControlOptions {
  float idle_below_mps = 0.3f;
  float run_fraction = 0.5f;        // in (0, 1): where between the walk and run ellipses run starts
  float strafe_beyond_deg = 45.0f;  // facing-vs-velocity angle above which the style is strafe
  int min_strafe_frames = 12;       // 0.2 s at 60 Hz; 0 keeps every strafe frame
  float walk_forward_mps = 1.75f, walk_side_mps = 1.5f, walk_backward_mps = 1.25f;
  float run_forward_mps = 4.0f, run_side_mps = 3.0f, run_backward_mps = 2.5f;
  // The README's lead of the position block: p_block = p + lead_v * v + lead_a * a.
  float position_lead_velocity_s = 0.2028f;
  float position_lead_acceleration_s2 = 0.0016f;

  // Throws Error naming the first option out of range.
  void validate() const;
  // The defaults with the gait speeds of a character simulation, so the
  // derived stick asks that simulation for the recorded speeds.
  static RecordedControlOptions for_simulation(const SimulationOptions& sim);
};

// Recorded simulation -> control trajectory at the recording's rate.
// path[0] = positions[0] - lead_v * velocities[0] - lead_a * accelerations[0]
// (the simulated position at frame 0), then trapezoidal integration of the
// velocities (path[i+1] = path[i] + (v_i + v_{i+1}) / 2 * dt), which matches the
// recorded simulation to ~1e-4 m per frame; y is kept at 0. window_starts holds
// frame 0 and every frame where the gait class changes. source = sim.source.
ControlTrajectory recorded_to_control(const RecordedSimulation& sim, const RecordedControlOptions& options = {});

// read_recorded_simulation + recorded_to_control.
ControlTrajectory load_recorded_control(const std::string& path, const RecordedControlOptions& options = {});

// Splits a recorded trajectory in time: the first round(train_fraction * N)
// frames and the rest (the "Manual" training controls vs a held-out test set;
// kRecordedTrainFraction gives the first two thirds / last third). Inputs, path
// and window starts are split (the second part's windows restart at 0, with a
// window starting at its frame 0); sources get " [frames A-B)" appended.
// Throws Error unless 0 < train_fraction < 1 and both parts get a frame.
constexpr double kRecordedTrainFraction = 2.0 / 3.0;
std::pair<ControlTrajectory, ControlTrajectory> split_recorded(const ControlTrajectory& trajectory,
                                                               double train_fraction);

// Gamepad CSV (format above). Parses the gait cell ("walk_strafe" ->
// {kWalk, kStrafe}); throws Error naming `where` otherwise.
void parse_gamepad_gait(const std::string& cell, const std::string& where, ControlGait* gait, ControlStyle* style);
std::string gamepad_gait_name(const ControlInput& input);  // "walk_strafe", ...

// Reads a gamepad CSV at `fps`. Throws Error naming FILE:LINE, what was expected
// and what was found: a missing or different header, a wrong column count, a
// number that does not parse or is not finite, a frame that is not the previous
// + 1 (the first must be 0), an unknown gait, |stick| > 1 + 1e-4, a facing off
// unit length by more than 1e-3; and a file with no frames or over 256 MiB.
// The trajectory has no path; window_starts as in recorded_to_control.
ControlTrajectory read_control_csv(const std::string& path, float fps = 60.0f);
// Writes the same format atomically (validates first). Floats are written in the
// shortest form that reads back to the same value, so a round trip is exact.
void write_control_csv(const std::string& path, const ControlTrajectory& trajectory);

}  // namespace trajaug
