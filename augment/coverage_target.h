#pragma once
// Coverage-targeted augmentation (issue 14; docs/AUGMENTATION.md "What the source
// lacks"): measure how a source's frames spread over gait x direction of travel,
// and decide what share of the synthesized control windows asks for each cell,
// so that source + synthesized frames come as close as they can to a target:
// by default uniform over directions within each moving gait, with set gait
// shares. The paper's fixed mix of parts (AugmentOptions::parts) stays as the
// other sampling mode.
//
// A frame's cell (the geometry of trajectory coverage, eval/coverage.h):
//   * gait: the frame's gait label (idle, walk, run);
//   * direction: the root's ground displacement over the next `horizon_s`
//     (1 s) in the root's yaw frame at the frame, atan2(left, forward), in
//     `direction_bins` sectors, sector 0 centred straight ahead, counting
//     towards the left (sector bins/4 is left, bins/2 behind);
//   * idle: a frame labelled idle, or one that moves less than
//     `min_displacement_m` over the horizon (standing has no direction).
// Frames without `horizon_s` of future inside their range are not counted.
//
// The plan: with target shares T_c over the cells (idle: gait_shares[idle];
// a moving gait g: gait_shares[g] / bins per sector), source counts H_c (zero
// when the source is not part of the output) and S frames to synthesize, the
// synthesized frames per cell are x_c = max(0, lambda T_c - H_c) with lambda
// such that sum x_c = S: the cells the source lacks are filled up to a common
// level, none is taken from (water filling). Control windows draw their cell
// with probability x_c / S (their lengths do not depend on the cell).

#include <string>
#include <vector>

#include "motion/database.h"

namespace trajaug {

class YamlMap;

struct CoverageTargetOptions {
  int direction_bins = 12;  // 30 degrees each
  double gait_shares[kNumGaitSpeeds] = {0.1, 0.45, 0.45};  // idle, walk, run of the output
  double horizon_s = 1.0;
  double min_displacement_m = 0.05;

  // Section `augment.target:` with keys direction_bins, gait_shares ({idle,
  // walk, run}; need not sum to 1, they are normalised), horizon_s,
  // min_displacement_m. Throws Error naming the file and key.
  static CoverageTargetOptions from_yaml(const YamlMap& section, CoverageTargetOptions defaults);
  void validate() const;
};

// Cells: 0 = idle, then 1 + (gait - 1) * bins + sector for walk (gait 1) and run (gait 2).
struct GaitDirectionHistogram {
  int bins = 0;
  std::vector<double> counts;  // [1 + 2 * bins]

  int num_cells() const { return 1 + 2 * bins; }
  static int cell(int gait, int sector, int bins) { return gait == 0 ? 0 : 1 + (gait - 1) * bins + sector; }
  double total() const;
  double gait_total(int gait) const;
  // Centre of a sector in radians (0 = ahead, + = left).
  static double sector_centre_rad(int sector, int bins);
};

// Every frame with `horizon_s` of future in its range, counted into its cell.
// Throws Error when the database has no such frame.
GaitDirectionHistogram measure_gait_directions(const MotionDatabase& db, const CoverageTargetOptions& options);
// The same counted into `into` (which has the options' sectors); a database
// without such frames adds nothing.
void add_gait_directions(const MotionDatabase& db, const CoverageTargetOptions& options, GaitDirectionHistogram& into);
// One range of it.
void add_gait_directions(const MotionDatabase& db, const ClipRange& range, const CoverageTargetOptions& options,
                         GaitDirectionHistogram& into);
GaitDirectionHistogram empty_gait_directions(const CoverageTargetOptions& options);

struct CoveragePlan {
  GaitDirectionHistogram source;    // H (zeros when the source is not in the output)
  GaitDirectionHistogram target;    // T_c scaled to the output's frames
  std::vector<double> synthesized;  // x_c, frames
  std::vector<double> window_weights;  // x_c / S: a window's cell distribution
};

// The water-filling plan for `synthesized_frames` frames on top of `source`
// (pass include_source = false when the output will not contain the source).
// Throws Error for a non-positive frame count.
CoveragePlan plan_coverage(const GaitDirectionHistogram& source, double synthesized_frames, bool include_source,
                           const CoverageTargetOptions& options);

// The second, closed-loop step (motion matching cannot make what its source
// lacks: a window asking for a diagonal backward walk may well produce a
// sideways one). `produced[r]` is the histogram of the frames that windows
// asking for cell r produced (an exploration round); `have` what the output
// holds so far; `target` the output's target counts. Returns the window
// weights w (w >= 0, sum 1, zero for cells never asked for) minimising
//   sum_c (have_c + frames * sum_r w_r p_rc - target_c)^2,  p_r = produced[r] / |produced[r]|,
// by projected gradient descent on the simplex (deterministic). Empty when no
// cell was explored.
std::vector<double> plan_requests(const std::vector<double>& have, const std::vector<std::vector<double>>& produced,
                                  double frames, const std::vector<double>& target);

// A text table of one or more histograms side by side (shares in %, per gait
// and per sector), for the augment command's report.
std::string gait_direction_table(const std::vector<std::string>& names,
                                 const std::vector<GaitDirectionHistogram>& histograms);
// CSV `cell,gait,sector,angle_deg,NAME...` with one frame-count column per histogram.
std::string gait_direction_csv(const std::vector<std::string>& names, const std::vector<GaitDirectionHistogram>& histograms);
// The same written atomically.
void write_gait_direction_csv(const std::string& path, const std::vector<std::string>& names,
                              const std::vector<GaitDirectionHistogram>& histograms);

}  // namespace trajaug
