#pragma once
// `trajaug reproduce`: the paper's experiment in one command (DESIGN.md, paper
// §5). From one source capture it builds the three training datasets
//   Original  the source database;
//   Manual    motion matching steered by recorded human control (the first two
//             thirds of Holden's two recordings, optionally mirrored, plus any
//             gamepad CSV logs), with the source appended — the paper's
//             user-recorded dataset;
//   TrajAug   the augment preset (balanced + forward-biased parts + the source);
// labels their phases (DeepPhase), trains MANN and the LMM networks on each
// (once per seed), steers every controller with the test sets, and writes
// Table 1 (table1.md / .csv / .json), the coverage of each dataset and the
// figures.
//
// Caching: every data and training stage has a key, the FNV-1a 64 hash of the
// trajaug version, its config sections (as YAML text), its seed and the keys of
// its inputs (external inputs — BVH files, recordings, gamepad logs — by the
// hash of their bytes). A stage whose key file (OUT/cache/STAGE.key) matches
// and whose outputs exist is skipped; any other is redone from scratch, and so
// is everything downstream of it, because its key changes with its inputs'.
// Stages are deterministic (same key, same bytes), so a chained key stands for
// the content of its outputs. Evaluation (seconds) always reruns.
//
// The LibTorch-free part (settings) is in trajaug_eval; run_reproduce() exists
// only in builds with LibTorch (trajaug_reproduce).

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
  // The embedded source when --source-bvh is not given: "procedural" (the
  // `synth:` capture) or "lmm-reference" (models/lmm_capture.h: the LMM nets in
  // `lmm_reference` steered by generated controls, options `lmm_capture:`).
  std::string source = "procedural";
  std::string lmm_reference;                    // folder of decompressor.bin, stepper.bin, projector.bin, features_norm.txt
  LmmCaptureOptions lmm_capture;

  // Keys: seeds, controllers, test_sets, recorded_walk, recorded_run,
  // gamepad_logs, manual_mirror, manual_include_original, warmup_frames,
  // coverage_samples, write_bvh, source, lmm_reference, lmm_capture (a mapping,
  // LmmCaptureOptions::from_yaml). `base_dir` resolves relative paths.
  static ReproduceSettings from_yaml(const YamlMap& section, const std::string& base_dir);
  // Throws Error naming the first fault (unknown controller or test set, no
  // seed, a recorded test set or Manual without its recording).
  void validate() const;
};

struct ReproduceOptions {
  std::string config_path;  // the preset; required
  std::string out_dir;      // required
  std::string source_bvh;   // a BVH folder (e.g. LaFAN1); empty: the embedded source of `reproduce.source`
  std::string profile = "lafan1";
  std::vector<uint64_t> seeds;  // empty: the config's
  int threads = 1;              // data stages (import, augment, Manual)
  int train_threads = 1;        // LibTorch threads for training
  bool figures = true;
  std::string python = "python3";
  std::string figure_script;    // scripts/plot_reproduce.py; empty: no figures
};

// Runs (or resumes from the cache) the whole chain; writes the table and
// returns it. Throws Error when a stage fails (a controller that diverges on a
// test set is not a failure: its cell says so).
Table1 run_reproduce(const ReproduceOptions& options);

// 16 hex digits of FNV-1a 64 over `text` (the cache keys and the config hash).
std::string fnv1a_hex(const std::string& text);
// FNV-1a 64 of a file's bytes, as 16 hex digits. Throws Error when unreadable.
std::string file_hash_hex(const std::string& path);

}  // namespace trajaug
