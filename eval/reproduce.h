#pragma once
// The `reproduce:` section of a config (the settings of `trajaug reproduce`,
// commands/reproduce.h, where the chain and its caching are described) and the
// content hashes its stage keys use. LibTorch-free.

#include <cstdint>
#include <string>
#include <vector>

#include "eval/table1.h"
#include "models/lmm_capture.h"

namespace trajaug {

class YamlMap;

// Section `reproduce:` of a config. Paths are relative to the config file.
struct ReproduceSettings {
  std::vector<uint64_t> seeds = {1};            // training seeds (overridden by --seeds)
  std::vector<std::string> controllers = {"mann", "lmm"};  // of mann, lmm, mm
  // Scripted or recorded names, or paths of user sets (FILE.csv, relative to the
  // config; user_test_set in eval/test_sets.h), named by their file stem.
  std::vector<std::string> test_sets = {"walk", "strafe", "run"};
  std::string recorded_walk, recorded_run;      // simulation_walk.bin / simulation_run.bin
  std::vector<std::string> gamepad_logs;        // extra Manual controls (CSV, 60 Hz)
  bool manual_mirror = true;                    // also steer with the mirrored recordings
  bool manual_include_original = true;          // append the source to Manual
  int warmup_frames = 60;                       // MM frames before recording each Manual control
  int coverage_samples = 10000;
  bool write_bvh = false;                       // every evaluated run as BVH under OUT/eval_bvh
  // The learning curve: each MANN and LMM is also evaluated after these
  // fractions of its budget (ascending, in (0, 1], the last 1: the table's).
  std::vector<double> budget_fractions = {0.25, 0.5, 1.0};
  // The embedded source when --source-bvh is not given: "procedural" (the
  // `synth:` capture) or "lmm-reference" (models/lmm_capture.h: the LMM nets in
  // `lmm_reference` steered by generated controls, options `lmm_capture:`).
  std::string source = "procedural";
  std::string lmm_reference;                    // folder of decompressor.bin, stepper.bin, projector.bin, features_norm.txt
  LmmCaptureOptions lmm_capture;

  // Keys: seeds, controllers, test_sets, recorded_walk, recorded_run,
  // gamepad_logs, manual_mirror, manual_include_original, warmup_frames,
  // coverage_samples, write_bvh, budget_fractions, source, lmm_reference, lmm_capture (a mapping,
  // LmmCaptureOptions::from_yaml). `base_dir` resolves relative paths.
  static ReproduceSettings from_yaml(const YamlMap& section, const std::string& base_dir);
  // Throws Error naming the first fault (unknown controller or test set, no
  // seed, a recorded test set or Manual without its recording, budget
  // fractions out of order or not ending at 1).
  void validate() const;
};

// 16 hex digits of FNV-1a 64 over `text` (the cache keys and the config hash).
std::string fnv1a_hex(const std::string& text);
// FNV-1a 64 of a file's bytes, as 16 hex digits. Throws Error when unreadable.
std::string file_hash_hex(const std::string& path);

}  // namespace trajaug
