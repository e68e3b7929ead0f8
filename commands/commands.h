#pragma once
// The subcommands of `trajaug`, one plain function each: a parsed argument
// struct and the validated Config in, results on stdout, files written
// atomically, bad input thrown as Error. cli/ only parses the command line into
// these structs and dispatches; tests call the same functions.
//
// The commands that train (phases, train mann, train lmm, reproduce) need
// LibTorch: their definitions are in commands/torch/ and, in a build without
// it, commands/without_torch/refusals.cpp (each refuses with the same message).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace trajaug {

struct Config;

// `synth-capture`: the embedded procedural capture, or with `from_lmm` the
// reference LMM nets steered by generated controls, as BVH takes in `out`.
struct SynthCaptureArgs {
  std::string out;
  std::optional<uint64_t> seed;
  std::optional<double> minutes;
  std::string from_lmm;                   // folder of the LMM nets; empty: procedural
  std::optional<double> direction_bias;   // with from_lmm
  std::optional<int> takes;               // with from_lmm
  bool foot_lock = false;                 // with from_lmm
};
void run_synth_capture(const SynthCaptureArgs& args, const Config& config);

// `import`: BVH files or folders (or one Holden database.bin) to a .tadb.
struct ImportArgs {
  std::vector<std::string> paths;
  std::string profile;  // lafan1, cmu, or a YAML file
  std::string out;
  std::optional<bool> mirror;
  std::optional<float> fps;
  std::string labels;      // gait label CSV; empty: the config's
  bool holden = false;     // paths is one Holden database.bin
  std::string names_from;  // with holden: a BVH naming the bones after 'Simulation'
};
void run_import(const ImportArgs& args, const Config& config);

// `info`: a summary of a BVH file or a .tadb database (commands/info.h).
struct InfoArgs {
  std::string file;
  std::string profile;             // for a BVH; empty: the first that fits
  std::string contact_thresholds;  // "profile", "calibrate" or empty
};
void run_info(const InfoArgs& args, const Config& config);

// `controls`: a generated control trajectory, or a named test set, as CSV.
struct ControlsArgs {
  std::string out;
  std::string plot_data;  // PREFIX for scripts/plot_controls.py; generated only
  std::string test_set;   // empty: generate from the config's `controls:`
  std::string recorded;   // with a recorded-* test set
};
void run_controls(const ControlsArgs& args, const Config& config);

// `eval`: one controller steered by one test set; FS, R and the follow gate.
struct EvalArgs {
  std::string controller;  // mm, mann, lmm
  std::string model;
  std::string db;          // skeleton and start pose; for mm default: model
  std::string test_set;
  float test_set_fps = 0.0f;
  std::string recorded;
  std::string bvh_dir, json_path, path_csv;  // optional outputs
};
void run_eval(const EvalArgs& args, const Config& config);

// `augment`: the config's augmentation of a source .tadb; OUT and
// OUT.controls.csv are committed together.
struct AugmentArgs {
  std::string source, out;
  std::string bvh_dir;  // also every output range as BVH
};
void run_augment(const AugmentArgs& args, const Config& config);

// `coverage`: trajectory coverage (paper §5.1) of each database.
struct CoverageArgs {
  std::vector<std::string> databases;
  std::string out_dir;  // NAME.coverage_paths.csv / .coverage_density.csv
  int samples = 10000;
  uint64_t seed = 1;
};
void run_coverage(const CoverageArgs& args, const Config& config);

// `export`: a database as BVH takes or as Holden's database.bin.
struct ExportArgs {
  std::string db;
  std::string bvh_dir, holden;  // exactly one
};
void run_export(const ExportArgs& args, const Config& config);

// `phases`: DeepPhase phases for every frame (trains the periodic autoencoder).
struct PhasesArgs {
  std::string db, out;
  std::string work;  // checkpoints and loss log; empty: OUT.pae
  bool resume = false;
};
void run_phases(const PhasesArgs& args, const Config& config);

// `train mann` and `train lmm`.
struct TrainArgs {
  std::string db, out;
  bool resume = false;
  std::vector<std::string> only;  // lmm: decompressor, stepper, projector; empty: all
};
void run_train_mann(const TrainArgs& args, const Config& config);
void run_train_lmm(const TrainArgs& args, const Config& config);

// `launch`: runs `command` as `nproc` ranks of one data-parallel job on this
// machine (torchrun's environment: RANK, WORLD_SIZE, LOCAL_RANK,
// LOCAL_WORLD_SIZE, MASTER_ADDR=127.0.0.1, MASTER_PORT), forwarding each
// rank's stdout and stderr line by line prefixed "[rank N] ". When a rank
// exits non-zero or is killed, the others are stopped (SIGTERM, then SIGKILL
// after 5 s) and Error names the rank that failed first. Needs no LibTorch.
struct LaunchArgs {
  int nproc = 1;
  int master_port = 29500;
  std::vector<std::string> command;  // program (searched on PATH) and its arguments
};
void run_launch(const LaunchArgs& args, const Config& config);

// `reproduce`: the paper's Table 1 (commands/reproduce.h has the chain).
struct ReproduceArgs {
  std::string out;
  std::string source_bvh;
  std::string profile = "lafan1";
  std::vector<uint64_t> seeds;  // empty: the config's
  int jobs = 0;                 // stages at once; 0: one per core
  bool figures = true;
  std::string figure_script;    // empty: the source tree's scripts/plot_reproduce.py
  // Stages as units of work (commands/reproduce.h, docs/DISTRIBUTED.md).
  bool plan = false;             // print the stage graph as JSON; run nothing
  std::string stage;             // run this one stage ("table": the evaluation and the table)
  std::string slurm;             // write DIR/submit.sh (one sbatch per stage); run nothing
  int slurm_time_min = 0;        // every stage's --time; 0: per kind (data and table 120, training 1440)
  int slurm_mem_mb = 8192;       // every stage's --mem
  std::string slurm_sbatch;      // extra sbatch words for every stage
};
void run_reproduce_command(const ReproduceArgs& args, const Config& config);

// `view`: the report's three.js player (report/, docs/REPORT.md) for BVH
// files, .tadb ranges (FILE.tadb[:RANGE[:FIRST-END]]) and player clips
// (.clip.js, reproduce's eval/), side by side in OUT/index.html; or, with
// `report`, a reproduce folder's report.html written again.
struct ViewArgs {
  std::vector<std::string> files;
  std::string out;      // empty: trajaug-view
  std::string profile;  // for BVH files; empty: the first embedded profile that fits
  std::string report;   // a reproduce folder
};
void run_view(const ViewArgs& args, const Config& config);

// "1,2,3" -> {1, 2, 3}; throws Error naming the bad item.
std::vector<uint64_t> parse_seeds(const std::string& text);

}  // namespace trajaug
