#pragma once
// Generated control trajectories (paper §3.2, Figure 2, Figure 3; DESIGN.md
// "Control trajectories"): random spline segments (control_segment.h) stitched
// into a control path x(s) (control_path.h), walked at a spring-blended speed
// through windows of one gait class each, giving a ControlTrajectory at the
// database rate. Deterministic from the seed: the same options give the same
// bytes with any standard library (Random draws, fixed-format CSV).
//
// Per window (N ~ U{window_min_frames .. window_max_frames} frames, the last
// one cut at total_frames), four draws in this order whatever the class:
//   N; the class c ~ class_weights over {idle, walk, run} x {forward, strafe};
//   a path speed (idle: 0; walk and run: U[speed_min_w, speed_max_w] * w, path
//   metres per second: the paper's "velocity", Eq. (3), (4)); a facing angle
//   for strafe windows (U[0, 2pi), used when strafe_facing is random).
// Per frame i (dt = 1 / fps):
//   the speed v and the stick magnitude m each follow a critically damped spring
//   (spring_damper_exact, half-life speed_halflife_s) toward the window's
//   targets, and snap to exactly 0 once the target is 0 and they are within
//   1e-4 of it; s_{i+1} = s_i + max(v, 0) dt;
//   d_i = x(s_{i+1}) - x(s_i) normalised, or zero when v dt < 1e-9 m;
//   stick_i = m d_i (world frame, path (x, y) -> world (x, z), y = 0).
// Magnitude targets (the paper leaves the magnitude open; documented choice):
//   idle 0; walk walk_magnitude_min + (walk_magnitude_max - walk_magnitude_min)
//   * (v_target - walk_min) / (walk_max - walk_min), i.e. 0.5..1 with the walking
//   speed by default; run run_magnitude (1 by default). The magnitude blends
//   with the speed's spring, so a stopping stick returns to the centre smoothly
//   while the label already says idle, like a released gamepad stick.
// Facing (unit, y = 0):
//   forward windows: the stick direction, or the last facing while the stick is
//   zero; strafe windows hold one facing for the whole window: a random
//   direction (strafe_facing: random, the default: strafing then covers
//   sideways and backward motion evenly) or the path tangent at the window's
//   first frame (strafe_facing: path_tangent). Frame 0 starts facing the path
//   tangent at s = 0.
// Cell mode (coverage-targeted augmentation, augment/coverage_target.h): when
// `cell_weights` is not empty, a window draws, in this order, N; its cell c ~
// cell_weights (0 = idle; 1 + (gait - 1) * direction_bins + sector for walk
// and run); the speed draw q; a direction of travel relative to the facing,
// phi ~ U[centre - width/2, centre + width/2) of the sector (drawn for idle
// cells too, unused). Sector 0 windows are forward windows (facing follows the
// stick); other sectors are strafe windows whose facing turns with the path so
// that the character travels at phi to its facing (0 = ahead, + = to its
// left) at every frame it moves: facing = the stick direction turned by -phi.
// class_weights and strafe_facing are not used in cell mode.
// The path starts with `segments` segments (stream 0 of the seed) and grows by
// `segments` more, from the same stream, whenever s would run past its end.
// Window draws use stream 1, so the path never depends on the window options.

#include <cstdint>
#include <string>
#include <vector>

#include "control/control_input.h"
#include "control/control_path.h"
#include "control/control_segment.h"

namespace trajaug {

class YamlMap;

enum class StrafeFacing : uint8_t { kRandom = 0, kPathTangent = 1 };

struct ControlOptions {
  uint64_t seed = 1;
  double w = 1.0;  // the paper's scale parameter, metres
  // Eq. (2), in units of w.
  double r1_min_w = 1.0, r1_max_w = 3.0;
  double r2_min_w = 0.2, r2_max_w = 5.0;
  int segments = 32;  // K, segments per path batch
  int window_min_frames = 120, window_max_frames = 1200;
  // Relative weights of the six classes, indexed like ControlInput::gait_class():
  // idle_forward, idle_strafe, walk_forward, walk_strafe, run_forward, run_strafe.
  double class_weights[kNumControlClasses] = {1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
  // Eq. (4): path speed ranges per gait, in w per second.
  double walk_speed_min_w = 1.5, walk_speed_max_w = 4.0;
  double run_speed_min_w = 1.5, run_speed_max_w = 4.0;
  double walk_magnitude_min = 0.5, walk_magnitude_max = 1.0;
  double run_magnitude = 1.0;
  double speed_halflife_s = 0.3;
  StrafeFacing strafe_facing = StrafeFacing::kRandom;
  double fps = 60.0;
  int total_frames = 36000;  // 10 minutes at 60 Hz
  double path_sample_step_w = 0.01;  // arc-length table step, in units of w
  // Cell mode (set by augmentation, not read from a config): window weights
  // over 1 + 2 * direction_bins cells; empty = class mode.
  std::vector<double> cell_weights;
  int direction_bins = 12;

  // A `controls:` config section. Keys (all optional, defaults from `defaults`):
  // seed, w, r1_min_w, r1_max_w, r2_min_w, r2_max_w, segments, window_min_frames,
  // window_max_frames, class_weights (a mapping with the six class names),
  // walk_speed_min_w, walk_speed_max_w, run_speed_min_w, run_speed_max_w,
  // walk_magnitude_min, walk_magnitude_max, run_magnitude, speed_halflife_s,
  // strafe_facing (random | path_tangent), fps, total_frames, path_sample_step_w.
  // Unknown keys, out-of-range values and inconsistent pairs (a min above its
  // max, all weights zero) throw Error naming the file and the key.
  static ControlOptions from_yaml(const YamlMap& section, ControlOptions defaults);
  // Throws Error naming the first bad option ("controls: key 'r1_min_w': ...").
  void validate() const;
};

const char* control_class_name(int gait_class);  // "idle_forward" .. "run_strafe"

// What one window asked for (kept for plots and tests).
struct ControlWindow {
  int start_frame = 0;
  int num_frames = 0;  // as drawn (the last window may be cut at total_frames)
  int gait_class = 0;
  double speed_mps = 0.0;   // target path speed
  double magnitude = 0.0;   // target stick magnitude
  double facing_rad = 0.0;  // the random strafe facing draw (angle in the path plane)
  int cell = -1;            // cell mode: the drawn cell; -1 in class mode
  double direction_rad = 0.0;  // cell mode: travel direction relative to the facing (strafe windows)
};

struct GeneratedControls {
  ControlTrajectory trajectory;
  SegmentRadii radii;  // Eq. (2) in metres, as used
  ControlPath path;
  std::vector<ControlSegment> segments;  // raw, in the order drawn (all batches)
  std::vector<ControlWindow> windows;
  std::vector<double> s_m;             // arc length per frame
  std::vector<double> speed_mps;       // the spring's path speed per frame
  std::vector<double> target_speed_mps;
};

// Validates the options (throws Error) and generates. The trajectory passes
// ControlTrajectory::validate().
GeneratedControls generate_controls_detailed(const ControlOptions& options);
ControlTrajectory generate_controls(const ControlOptions& options);

// CSV, one row per frame: frame, path_x, path_z, stick_x, stick_z, magnitude,
// the six one-hot columns (control_class_name order), facing_x, facing_z.
// Fixed 6-decimal format, '\n' line ends.
std::string controls_csv(const ControlTrajectory& trajectory);
// The same in pieces: the header line, then each trajectory's rows with frame
// numbers starting at `first_frame` (controls_csv = header + rows from 0).
std::string controls_csv_header();
void append_controls_csv_rows(std::string& out, const ControlTrajectory& trajectory, int64_t first_frame);
void write_controls_csv(const std::string& path, const ControlTrajectory& trajectory);

// Figure 2a data: the first `count` raw segments (all when count < 0), one row
// per curve sample (kind 0) and per control point (kind 1, 2, 3 = x1, x2, x3):
// segment, kind, x, z. A first comment line gives the radii bands in metres:
// "# r1_m MIN MAX r2_m MIN MAX".
std::string control_segments_csv(const GeneratedControls& generated, int count, double step_m = 0.02);
// Figure 2b data: the stitched path every `step_m` of arc length: s, x, z, segment.
std::string control_path_csv(const ControlPath& path, double step_m = 0.05);
// Writes PREFIX.csv (controls_csv), PREFIX.segments.csv (the first K segments)
// and PREFIX.path.csv, each atomically.
void write_control_plot_files(const std::string& prefix, const GeneratedControls& generated, int segment_count);

}  // namespace trajaug
