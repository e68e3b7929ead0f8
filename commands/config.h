#pragma once
// The validated config of one trajaug run: the YAML file parsed once, every
// section turned into its options struct at load (so a typo anywhere in the
// file is reported whichever subcommand runs), plus the run's thread budget.
// Commands and reproduce's stages take it by const reference; nothing reloads
// the file.

#include <optional>
#include <string>

#include "control/control_generator.h"
#include "augment/motion_matching.h"
#include "augment/synthesis.h"
#include "eval/reproduce.h"
#include "models/mann_controller.h"
#include "motion/database_builder.h"
#include "motion/synth/synth_capture.h"
#include "motion/yaml_config.h"
#include "train/lmm_trainer.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"

namespace trajaug {

struct Config {
  std::string path;  // empty: no --config, every section at its defaults
  YamlMap yaml = YamlMap::load_string("{}", "(no config)");

  ImportOptions import;
  SynthOptions synth;
  ControlOptions controls;
  MotionMatchingOptions motion_matching;
  AugmentOptions augment;
  LmmTrainOptions lmm;
  PhaseOptions phases;
  MannTrainOptions mann;
  MannControllerOptions mann_controller;
  std::optional<ReproduceSettings> reproduce;  // the `reproduce:` section, when the file has one

  // Worker threads for the data stages (import, synthesis, augmentation) and
  // LibTorch threads for training (1 unless asked: 2 are slower than 1 for
  // these sizes here; training bytes depend on it, DESIGN.md).
  int threads = 1;
  int train_threads = 1;

  // Reads and validates `path` (empty: defaults). Throws Error naming the key.
  static Config load(const std::string& path);
  // "NAME:\n" + the section's YAML text: what a cache key hashes.
  std::string section_text(const std::string& name) const;
};

}  // namespace trajaug
