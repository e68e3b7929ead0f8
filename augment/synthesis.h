#pragma once
// Trajectory augmentation (paper §3): generate control trajectories, drive the
// motion-matching controller with them, and record the synthesized frames with
// their gait labels — one range per control window. What the windows ask for
// is chosen one of two ways (`sampling`):
//   * coverage (default): from what the source lacks — its frames are measured
//     over gait x direction of travel and the windows' cells drawn so that
//     source + synthesized frames approach the target (augment/coverage_target.h),
//     in two rounds: `explore_fraction` of the frames ask for every cell by
//     its target share, which measures what motion matching on this source
//     makes of each request; the rest asks for the mix that brings the output
//     nearest the target given those measurements;
//   * parts: the paper's fixed mix of parts, each with its own gait-class
//     weights (a fully balanced part and a forward-biased part, §5.1).
// The source is appended after the synthesized frames unless include_original
// is false. Work is split into independent control segments with their own
// random streams, run in parallel and concatenated in order, so the output bytes
// do not depend on the thread count.

#include <functional>
#include <string>
#include <vector>

#include "augment/coverage_target.h"
#include "augment/motion_matching.h"
#include "control/control_generator.h"
#include "motion/database.h"

namespace trajaug {

class YamlMap;

struct AugmentPart {
  std::string name;
  double fraction = 0.5;  // of the synthesized frames
  double class_weights[kNumControlClasses] = {1, 1, 1, 1, 1, 1};
};

enum class AugmentSampling { kCoverage, kParts };

struct AugmentOptions {
  uint64_t seed = 1;
  AugmentSampling sampling = AugmentSampling::kCoverage;
  CoverageTargetOptions target;  // sampling: coverage
  double explore_fraction = 0.2;  // sampling: coverage: the share of the synthesized frames that explores
  double size_multiplier = 5.0;  // synthesized frames = multiplier x source frames
  bool include_original = true;  // append the source database after the synthesized parts
  std::vector<AugmentPart> parts;  // sampling: parts; default: balanced 0.5 + forward-biased 0.5
  int segment_frames = 3600;     // frames per independent control segment (a parallel job)
  int warmup_frames = 60;        // MM frames run before recording each segment
  ControlOptions controls;       // the config's `controls:` section: the base of every segment's controls
                                 // (seed, class weights and length are set per segment)
  MotionMatchingOptions motion_matching;  // the config's `motion_matching:` section
  int threads = 1;

  AugmentOptions();
  // Section `augment:`: seed, sampling (coverage | parts), target and
  // explore_fraction (sampling: coverage; CoverageTargetOptions::from_yaml), size_multiplier,
  // include_original, segment_frames, warmup_frames, parts (sampling: parts;
  // a list of {name, fraction, class_weights}; fractions must sum to 1). `controls` and `motion_matching` are not read here: they are
  // top-level sections shared with other commands.
  static AugmentOptions from_yaml(const YamlMap& section, AugmentOptions defaults);
  void validate() const;
};

// The augment options of a whole config: section `augment:` plus the shared
// top-level `controls:` and `motion_matching:` sections; validated.
AugmentOptions augment_options_from_config(const YamlMap& config);

// MM driven by one control trajectory from database frame `start_frame` (root
// at the origin); after `warmup` frames on the first input, every frame is
// recorded. Ranges: one per control window, named NAME_wK.
MotionDatabase synthesize(const MotionMatchingData& data, const ControlTrajectory& controls, int start_frame,
                          int warmup, const std::string& name);

struct AugmentSummary {
  int64_t synthesized_frames = 0;
  // Gait x direction (the target's sectors) of the source, the synthesized
  // frames and the output; and, in coverage sampling, the plan.
  GaitDirectionHistogram source_cells, synthesized_cells, output_cells;
  CoveragePlan plan;  // empty in parts sampling
  std::vector<double> requests;  // coverage sampling: the plan round's window weights per cell
};

// Receives the output in order: each synthesized segment with its controls,
// then the source (controls null) when include_original.
using AugmentSink = std::function<void(const MotionDatabase& part, const ControlTrajectory* controls)>;

// The augmentation, handed to `sink` a segment at a time: memory holds a few
// segments per thread whatever size_multiplier is.
AugmentSummary augment_streamed(const MotionDatabase& source, const AugmentOptions& options, const AugmentSink& sink);

struct AugmentResult : AugmentSummary {
  MotionDatabase database;
  std::vector<ControlTrajectory> controls;  // per segment, in output order
};

// The same, collected in memory (tests, small outputs).
AugmentResult augment_database(const MotionDatabase& source, const AugmentOptions& options);

// The controls of every segment, one after another (window starts shifted), at `fps`.
ControlTrajectory concatenated_controls(const std::vector<ControlTrajectory>& controls, float fps);

// `trajaug augment` and reproduce's TrajAug stage: the augmentation streamed
// to PATH (.tadb, written in chunks as segments finish, with the feature
// normalisation of options.motion_matching.features over every frame; a
// warning and none when a block has no variance), PATH.controls.csv (the
// controls, as concatenated_controls) and PATH.cells.csv (gait x direction
// of source / synthesized / output / target: write_gait_direction_csv's
// columns), committed together with PATH last. Peak memory: the source, its
// search index and one batch of segments, whatever size_multiplier is. The
// bytes equal the in-memory path's (augment_database, store_feature_normalisation,
// save_augmented).
AugmentSummary augment_to_file(const MotionDatabase& source, const AugmentOptions& options, const std::string& path);

// `trajaug augment`'s outputs: the database at PATH and concatenated_controls as
// PATH.controls.csv, committed together (motion/file_io.h write_files_together):
// both are written and synced to temporaries first, the controls are renamed
// into place, and PATH last, so whoever finds PATH finds its own controls
// beside it; an error or a kill part-way leaves no PATH.
void save_augmented(const std::string& path, const MotionDatabase& database,
                    const std::vector<ControlTrajectory>& controls);

}  // namespace trajaug
