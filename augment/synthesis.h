#pragma once
// Trajectory augmentation (paper §3): generate control trajectories, drive the
// motion-matching controller with them, and record the synthesized frames with
// their gait labels — one range per control window. The augmented dataset is a
// configurable mix of parts (each with its own gait-class weights: the paper's
// fully balanced part and forward-biased part, §5.1) plus, optionally, the
// original data. Work is split into independent control segments with their own
// random streams, run in parallel and concatenated in order, so the output bytes
// do not depend on the thread count.

#include <string>
#include <vector>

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

struct AugmentOptions {
  uint64_t seed = 1;
  double size_multiplier = 5.0;  // synthesized frames = multiplier x source frames
  bool include_original = true;  // append the source database after the synthesized parts
  std::vector<AugmentPart> parts;  // default: balanced 0.5 + forward-biased 0.5
  int segment_frames = 3600;     // frames per independent control segment (a parallel job)
  int warmup_frames = 60;        // MM frames run before recording each segment
  ControlOptions controls;       // the config's `controls:` section: the base of every segment's controls
                                 // (seed, class weights and length are set per segment)
  MotionMatchingOptions motion_matching;  // the config's `motion_matching:` section
  int threads = 1;

  AugmentOptions();
  // Section `augment:`: seed, size_multiplier, include_original, segment_frames,
  // warmup_frames, parts (list of {name, fraction, class_weights}); fractions
  // must sum to 1. `controls` and `motion_matching` are not read here: they are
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

struct AugmentResult {
  MotionDatabase database;
  std::vector<ControlTrajectory> controls;  // per segment, in output order
  int synthesized_frames = 0;
};

AugmentResult augment_database(const MotionDatabase& source, const AugmentOptions& options);

// The controls of every segment, one after another (window starts shifted), at `fps`.
ControlTrajectory concatenated_controls(const std::vector<ControlTrajectory>& controls, float fps);

// `trajaug augment`'s outputs: the database at PATH and concatenated_controls as
// PATH.controls.csv, committed together (motion/file_io.h write_files_together):
// both are written and synced to temporaries first, the controls are renamed
// into place, and PATH last, so whoever finds PATH finds its own controls
// beside it; an error or a kill part-way leaves no PATH.
void save_augmented(const std::string& path, const MotionDatabase& database,
                    const std::vector<ControlTrajectory>& controls);

}  // namespace trajaug
