#pragma once
// Trajectory coverage, paper §5.1 and Figure 5 (DESIGN.md "Metrics"): how evenly
// a dataset's future root positions spread over the directions around the
// character. Lower is more uniform.
//
// Definition used here:
//  1. Candidate frames: every frame f of a range with f + H inside the same
//     range, H = round(horizon_s * fps) (1 s: 60 frames at 60 Hz, 30 at 30 Hz).
//  2. Draw `samples` candidates independently and uniformly (with replacement)
//     from a 64-bit Mersenne Twister seeded with `seed`; the draw is defined by
//     this code alone (no std:: distributions), so a seed gives the same samples
//     on every platform.
//  3. For each sample, the root (bone 0, the simulation bone) positions at
//     f .. f + H in the root's local frame at f: x = the character's left, z =
//     forward (+Z), y dropped. Only the root's yaw is used (its facing,
//     rotation * +Z projected on the ground), so a tilted root does not tilt
//     the ground plane.
//  4. A sample whose displacement at f + H is shorter than min_displacement_m
//     (default 5 cm) is skipped: standing still has no direction. Skipped
//     samples are counted and keep their (tiny) paths, but not a bin.
//  5. direction = atan2(x, z) at f + H (0 = straight ahead, +90° = left);
//     `bins` bins of 360°/bins each, bin k centred on k * 360°/bins, so bin 0
//     is straight ahead, bins/4 left, bins/2 behind, 3*bins/4 right.
//  6. density_k = count_k * bins / used (mean 1); std = the population standard
//     deviation of the densities.
// Reference values (36 bins): every sample in one bin gives sqrt(35) ~ 5.92;
// perfectly uniform directions give only the sampling floor, E[std^2] ~
// (bins - 1) / used, ~0.059 at 10 000 samples.
//
// The paper does not state its normalisation; its numbers (0.045 balanced ..
// 0.314 forward-biased) lie below that floor for a mean-1 density, so
// std_max_normalised (the densities divided by their maximum) is also reported
// for comparison with them. DESIGN.md's mean-1 std is the metric.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/database.h"
#include "motion/math.h"

namespace trajaug {

struct CoverageOptions {
  int samples = 10000;
  uint64_t seed = 1;
  double horizon_s = 1.0;            // how far ahead (the paper: 30 frames at 30 Hz)
  int bins = 36;                     // 10° each
  double min_displacement_m = 0.05;  // samples that move less are skipped

  // Throws Error naming the option out of range.
  void validate() const;
};

struct CoverageResult {
  double std = 0.0;                 // population std of `density` (the metric)
  double std_max_normalised = 0.0;  // std of density / max(density), for the paper's scale
  std::vector<double> density;      // [bins], mean 1
  std::vector<int> counts;          // [bins], samples per bin
  int horizon_frames = 0;           // H
  int candidate_frames = 0;         // frames with H frames of future in their range
  int samples_used = 0;
  int samples_skipped = 0;          // displacement under min_displacement_m
  double bin_width_deg = 0.0;
  // Per drawn sample (samples_used + samples_skipped of them, in draw order):
  std::vector<int> sample_frames;   // database frame f
  std::vector<int> sample_bins;     // bin, -1 when skipped
  // [sample * (H + 1) + step], step 0..H, root-local (x, z) in metres; step 0 is (0, 0).
  std::vector<Eigen::Vector2f> paths;

  int num_samples() const { return static_cast<int>(sample_frames.size()); }
  const Eigen::Vector2f& path_point(int sample, int step) const {
    return paths[static_cast<size_t>(sample) * (horizon_frames + 1) + step];
  }
};

// Coverage of a root trajectory: world positions and rotations of the root per
// frame at `fps`, grouped into `ranges` (which must lie inside the frames;
// futures never cross a range boundary). `name` is used in messages. Throws
// Error when no range is longer than H frames, when every sample is skipped,
// or when the inputs disagree in size or are not finite.
CoverageResult trajectory_coverage(const std::vector<Vec3>& root_positions, const std::vector<Quat>& root_rotations,
                                   const std::vector<ClipRange>& ranges, float fps, const CoverageOptions& options,
                                   const std::string& name);

// Coverage of a database's root bone (bone 0) over its ranges.
CoverageResult database_coverage(const MotionDatabase& db, const CoverageOptions& options,
                                 const std::string& name = "database");

// CSV `sample,step,x,z` (one row per path point, every drawn sample), atomically.
void write_coverage_paths_csv(const std::string& path, const CoverageResult& result);
// CSV `bin,angle_deg,count,density` (angle_deg = the bin centre, 0 = ahead, + = left), atomically.
void write_coverage_density_csv(const std::string& path, const CoverageResult& result);

}  // namespace trajaug
