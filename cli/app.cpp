#include "cli/app.h"

#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/config.h"
#include "motion/error.h"
#include "motion/progress.h"
#include "motion/version.h"

namespace trajaug {

namespace {

struct Globals {
  int threads = 0;
  std::string log_level = "info";
  std::string config;
};

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

}  // namespace

int run_cli(int argc, char** argv) {
  CLI::App app{"trajaug: trajectory augmentation for neural locomotion controllers"};
  app.set_version_flag("--version", std::string("trajaug ") + TRAJAUG_VERSION);
  app.require_subcommand(1);
  Globals g;
  app.add_option("--threads", g.threads, "worker threads (default: all cores)")->check(CLI::NonNegativeNumber);
  app.add_option("--log-level", g.log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));
  app.add_option("--config", g.config, "YAML config (validated strictly)")->check(CLI::ExistingFile);

  // synth-capture
  auto* synth = app.add_subcommand("synth-capture", "write the embedded procedural capture (or, with --from-lmm, the "
                                    "reference LMM nets' motion) as LaFAN1-style BVH takes");
  std::string synth_out, synth_lmm;
  uint64_t synth_seed = 0;
  double synth_minutes = 0.0, synth_bias = 0.0;
  int synth_takes = 0;
  synth->add_option("--out", synth_out, "output directory")->required();
  synth->add_option("--seed", synth_seed, "random seed");
  synth->add_option("--minutes", synth_minutes, "total duration in minutes")->check(CLI::Range(0.2, 600.0));
  auto* synth_from_lmm = synth->add_option("--from-lmm", synth_lmm, "drive these LMM nets (decompressor, stepper, "
                                           "projector, features_norm.txt; e.g. shared/reference/holden-lmm) with "
                                           "generated controls instead of the procedural actor")
                             ->check(CLI::ExistingDirectory);
  synth->add_option("--direction-bias", synth_bias, "with --from-lmm: share of moving control windows steered "
                    "forward (the rest strafe: sideways and backward), 0..1 (default 0.7)")
      ->check(CLI::Range(0.0, 1.0))->needs(synth_from_lmm);
  synth->add_option("--takes", synth_takes, "with --from-lmm: number of takes (default 4)")
      ->check(CLI::Range(1, 100))->needs(synth_from_lmm);
  bool synth_foot_lock = false;
  synth->add_flag("--foot-lock", synth_foot_lock, "with --from-lmm: lock the toes on the nets' contacts (less skating)")
      ->needs(synth_from_lmm);

  // import
  auto* imp = app.add_subcommand("import", "build a motion database (.tadb) from BVH files or folders");
  std::vector<std::string> imp_paths;
  std::string imp_profile, imp_out, imp_labels;
  bool imp_mirror = false;
  float imp_fps = 0.0f;
  imp->add_option("paths", imp_paths, "BVH files or directories of them")->required();
  imp->add_option("--profile", imp_profile, "skeleton profile: lafan1, cmu, or a YAML file")->required();
  imp->add_flag("--mirror", imp_mirror, "add a mirrored copy of every take");
  imp->add_option("--fps", imp_fps, "database rate (default 60)")->check(CLI::Range(10.0, 1000.0));
  imp->add_option("--labels", imp_labels, "gait label CSV (take,start_s,end_s,gait,direction)")->check(CLI::ExistingFile);
  imp->add_option("--out", imp_out, "output .tadb")->required();
  bool imp_holden = false;
  std::string imp_names;
  imp->add_flag("--holden", imp_holden, "PATHS is one Holden database.bin (Motion-Matching layout)");
  imp->add_option("--names-from", imp_names, "with --holden: a BVH whose joints name the bones after 'Simulation' "
                  "(default for --profile lafan1: the LaFAN1 joints)")->check(CLI::ExistingFile);

  // info
  auto* info = app.add_subcommand("info", "summarise a BVH file or a .tadb database");
  std::string info_path, info_profile;
  info->add_option("file", info_path, "BVH or .tadb")->required()->check(CLI::ExistingFile);
  info->add_option("--profile", info_profile, "skeleton profile for a BVH's gait labels (default: the first that fits)");
  std::string info_thresholds;
  info->add_option("--contact-thresholds", info_thresholds, "for a BVH: foot-skating thresholds from the profile's "
                   "height_m or calibrated from the file (default: the profile's contact_thresholds)")
      ->check(CLI::IsMember({"profile", "calibrate"}));

  // controls
  auto* ctl = app.add_subcommand("controls", "write a generated control trajectory (paper section 3.2) as CSV");
  std::string ctl_out, ctl_plots;
  ctl->add_option("--out", ctl_out, "output CSV (frame, path, stick, magnitude, gait one-hot, facing)")->required();
  ctl->add_option("--plot-data", ctl_plots, "also write PREFIX.csv, PREFIX.segments.csv, PREFIX.path.csv for scripts/plot_controls.py");
  std::string ctl_test_set, ctl_recorded;
  ctl->add_option("--test-set", ctl_test_set, "write this test set instead (walk, strafe, run, recorded-walk, recorded-run); "
                  "its marked turns go beside it (NAME.csv -> NAME.turns.csv)");
  ctl->add_option("--recorded", ctl_recorded, "with --test-set recorded-*: the simulation_*.bin it is cut from")
      ->check(CLI::ExistingFile);

  // eval
  auto* ev = app.add_subcommand("eval", "steer a controller with a test set; foot skating (Eq. 5) and responsiveness (Eq. 6)");
  std::string ev_controller, ev_model, ev_db, ev_set, ev_recorded, ev_bvh, ev_json, ev_path;
  ev->add_option("--controller", ev_controller, "mm, mann or lmm")->required()->check(CLI::IsMember({"mm", "mann", "lmm"}));
  ev->add_option("--model", ev_model, "mm: the .tadb to search; mann: a folder with mann.bin; lmm: a folder of LMM nets")
      ->required()->check(CLI::ExistingPath);
  ev->add_option("--db", ev_db, "the database giving the skeleton, contact thresholds and start pose "
                 "(default for mm: --model)")->check(CLI::ExistingFile);
  ev->add_option("--test-set", ev_set, "walk, strafe, run, recorded-walk, recorded-run, or FILE.csv: a gamepad log "
                 "or a `controls` CSV (turns from FILE.turns.csv beside it, else detected from the stick)")->required();
  float ev_set_fps = 0.0f;
  ev->add_option("--test-set-fps", ev_set_fps, "with --test-set FILE.csv: the rate it was recorded at; it must be the "
                 "database's (default: taken to be the database's)")->check(CLI::Range(1.0f, 1000.0f));
  ev->add_option("--recorded", ev_recorded, "with a recorded-* test set: the simulation_*.bin")->check(CLI::ExistingFile);
  ev->add_option("--bvh", ev_bvh, "also write the produced motion as BVH into DIR");
  ev->add_option("--json", ev_json, "also write the score as JSON");
  ev->add_option("--path-csv", ev_path, "also write the root path (frame,x,z) as CSV");

  // reproduce
  auto* rep = app.add_subcommand("reproduce", "the paper's Table 1: three datasets, phases, MANN and LMM, evaluation, figures");
  std::string rep_out, rep_bvh, rep_profile = "lafan1", rep_seeds, rep_script;
  bool rep_no_figures = false;
  rep->add_option("--out", rep_out, "output folder (cached stages are reused)")->required();
  rep->add_option("--source-bvh", rep_bvh, "source BVH folder (e.g. LaFAN1) instead of the procedural capture")
      ->check(CLI::ExistingPath);
  rep->add_option("--profile", rep_profile, "skeleton profile of --source-bvh (default lafan1)");
  rep->add_option("--seeds", rep_seeds, "training seeds, e.g. 1,2,3 (default: the config's)");
  int rep_jobs = 0;
  rep->add_option("--jobs", rep_jobs, "stages run at once, each in its own process (default: one per core); the "
                                      "outputs are the same bytes for any value")
      ->check(CLI::Range(1, 256));
  rep->add_flag("--no-figures", rep_no_figures, "skip the figures (matplotlib)");
  rep->add_option("--figure-script", rep_script, "the figure script (default: the source tree's scripts/plot_reproduce.py)");
  // Stages as units of work (docs/DISTRIBUTED.md).
  ReproduceArgs rep_units;
  int rep_train_threads = 0;
  auto* rep_plan = rep->add_flag("--plan", rep_units.plan, "print the stage graph as JSON (each stage's inputs, outputs, "
                                 "thread budget and the command that runs it alone); run nothing");
  auto* rep_stage = rep->add_option("--stage", rep_units.stage, "run only this stage of the plan (its inputs must be "
                                    "current; 'table': the evaluation and the table, after every other stage)");
  auto* rep_slurm = rep->add_option("--slurm", rep_units.slurm, "write DIR/submit.sh: one sbatch job per stage, each "
                                    "after the jobs of the stages it reads; run nothing");
  rep_plan->excludes(rep_stage)->excludes(rep_slurm);
  rep_stage->excludes(rep_slurm);
  rep->add_option("--slurm-time", rep_units.slurm_time_min, "with --slurm: every job's time limit in minutes "
                  "(default: 120 for the data stages and the table, 1440 for training)")
      ->check(CLI::Range(1, 10000000))->needs(rep_slurm);
  rep->add_option("--slurm-mem", rep_units.slurm_mem_mb, "with --slurm: every job's memory in MB (default 8192)")
      ->check(CLI::Range(1, 100000000))->needs(rep_slurm);
  rep->add_option("--slurm-sbatch", rep_units.slurm_sbatch, "with --slurm: more sbatch options for every job, e.g. "
                  "'--partition=cpu --account=lab'")->needs(rep_slurm);
  rep->add_option("--train-threads", rep_train_threads, "LibTorch threads of the training stages (default: --threads "
                  "when given, else 1; part of the training stages' keys)")->check(CLI::Range(1, 1024));

  // augment
  auto* aug = app.add_subcommand("augment", "synthesize an augmented database by steering motion matching along random controls");
  std::string aug_source, aug_out, aug_bvh;
  aug->add_option("--source", aug_source, "source .tadb")->required()->check(CLI::ExistingFile);
  aug->add_option("--out", aug_out,
                  "output .tadb, streamed (beside it: the controls as OUT.controls.csv, the gait x direction "
                  "histograms as OUT.cells.csv)")
      ->required();
  aug->add_option("--bvh", aug_bvh, "also write every range of the output as BVH into DIR");

  // coverage
  auto* cov = app.add_subcommand("coverage", "trajectory coverage (paper section 5.1) of one or more databases");
  std::vector<std::string> cov_dbs;
  std::string cov_out;
  int cov_samples = 10000;
  uint64_t cov_seed = 1;
  cov->add_option("databases", cov_dbs, ".tadb files")->required()->check(CLI::ExistingFile);
  cov->add_option("--out-dir", cov_out, "write NAME.coverage_paths.csv and NAME.coverage_density.csv per database (for scripts/plot_coverage.py)");
  cov->add_option("--samples", cov_samples, "sampled frames (default 10000)")->check(CLI::Range(10, 10000000));
  cov->add_option("--seed", cov_seed, "sampling seed");

  // export
  auto* exp = app.add_subcommand("export", "write a database as BVH takes or as Holden's database.bin");
  std::string exp_db, exp_bvh, exp_holden;
  exp->add_option("db", exp_db, ".tadb database")->required()->check(CLI::ExistingFile);
  auto* o_bvh = exp->add_option("--bvh", exp_bvh, "output directory for one BVH per range");
  auto* o_holden = exp->add_option("--holden", exp_holden, "output database.bin (Motion-Matching layout)");
  o_bvh->excludes(o_holden);

  // phases
  auto* ph = app.add_subcommand("phases", "label every frame with DeepPhase phases (trains the periodic autoencoder)");
  std::string ph_db, ph_out, ph_work;
  bool ph_resume = false;
  ph->add_option("--db", ph_db, ".tadb database")->required()->check(CLI::ExistingFile);
  ph->add_option("--out", ph_out, "output .tadb with phases")->required();
  ph->add_option("--work", ph_work, "checkpoint and loss-log folder (default: OUT.pae)");
  ph->add_flag("--resume", ph_resume, "continue from the checkpoint in the work folder");

  // train lmm
  auto* train = app.add_subcommand("train", "train the neural controllers' networks");
  train->require_subcommand(1);
  auto* train_lmm_cmd = train->add_subcommand("lmm", "train the four Learned Motion Matching networks");
  std::string tl_db, tl_out;
  std::vector<std::string> tl_only;
  bool tl_resume = false;
  train_lmm_cmd->add_option("--db", tl_db, ".tadb database")->required()->check(CLI::ExistingFile);
  train_lmm_cmd->add_option("--out", tl_out, "output directory (nets, checkpoints, loss logs)")->required();
  train_lmm_cmd->add_option("--only", tl_only, "train only these: decompressor, stepper, projector")
      ->check(CLI::IsMember({"decompressor", "stepper", "projector"}));
  train_lmm_cmd->add_flag("--resume", tl_resume, "continue from the checkpoints in --out");

  auto* train_mann_cmd = train->add_subcommand("mann", "train the phase-based MANN on a database with phases");
  std::string tm_db, tm_out;
  bool tm_resume = false;
  train_mann_cmd->add_option("--db", tm_db, ".tadb database with phases (trajaug phases)")->required()->check(CLI::ExistingFile);
  train_mann_cmd->add_option("--out", tm_out, "output directory (mann.bin, checkpoint, loss log)")->required();
  train_mann_cmd->add_flag("--resume", tm_resume, "continue from the checkpoint in --out");

  // launch
  auto* launch = app.add_subcommand("launch", "run a command as N ranks of one data-parallel job on this machine "
                                    "(torchrun's environment; docs/DISTRIBUTED.md)");
  LaunchArgs la;
  launch->add_option("--nproc", la.nproc, "number of ranks (processes)")->required()->check(CLI::Range(1, 1024));
  launch->add_option("--master-port", la.master_port, "the rendezvous port on 127.0.0.1 (default 29500)")
      ->check(CLI::Range(1, 65535));
  launch->add_option("command", la.command, "the command after --, e.g. -- trajaug train lmm --db D --out O")
      ->required();

  // view
  auto* view = app.add_subcommand("view", "write the three.js player (an offline HTML page) for BVH files, .tadb "
                                  "ranges and evaluation clips, or a reproduce folder's report.html");
  std::vector<std::string> view_files;
  std::string view_out, view_profile, view_report;
  view->add_option("files", view_files, "BVH files, FILE.tadb[:RANGE[:FIRST-END]] (range 0 by default; frames "
                   "within the range, END exclusive) and .clip.js files (reproduce's eval/)");
  view->add_option("--out", view_out, "output folder: OUT/index.html, OUT/player/, OUT/clips/ (default trajaug-view)");
  view->add_option("--profile", view_profile, "skeleton profile of the BVH files (default: the first that fits)");
  view->add_option("--report", view_report, "write DIR/report.html of this reproduce folder again (Table 1, figures, "
                   "player)")->check(CLI::ExistingDirectory);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints help, version or the usage error
    return code == 0 ? 0 : 2;
  }

  // Log lines (errors, warnings, progress notes) go to stderr; stdout carries
  // only results (summaries, tables), so `trajaug info X > summary.txt` works.
  spdlog::set_default_logger(
      std::make_shared<spdlog::logger>("trajaug", std::make_shared<spdlog::sinks::stderr_color_sink_mt>()));
  spdlog::set_pattern("%^[%l]%$ %v");
  spdlog::set_level(spdlog::level::from_str(g.log_level));
  Progress::set_enabled(spdlog::get_level() <= spdlog::level::info);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    Config config = Config::load(g.config);
    config.threads = resolve_threads(g.threads);
    config.train_threads = g.threads > 0 ? g.threads : 1;  // 2 LibTorch threads are slower than 1 here

    if (*synth) {
      SynthCaptureArgs a;
      a.out = synth_out;
      a.from_lmm = synth_lmm;
      if (synth->count("--seed")) a.seed = synth_seed;
      if (synth->count("--minutes")) a.minutes = synth_minutes;
      if (synth->count("--direction-bias")) a.direction_bias = synth_bias;
      if (synth->count("--takes")) a.takes = synth_takes;
      a.foot_lock = synth_foot_lock;
      run_synth_capture(a, config);
    } else if (*imp) {
      ImportArgs a;
      a.paths = imp_paths;
      a.profile = imp_profile;
      a.out = imp_out;
      if (imp->count("--mirror")) a.mirror = true;
      if (imp->count("--fps")) a.fps = imp_fps;
      a.labels = imp_labels;
      a.holden = imp_holden;
      a.names_from = imp_names;
      run_import(a, config);
    } else if (*info) {
      run_info(InfoArgs{info_path, info_profile, info_thresholds}, config);
    } else if (*ctl) {
      run_controls(ControlsArgs{ctl_out, ctl_plots, ctl_test_set, ctl_recorded}, config);
    } else if (*ev) {
      run_eval(EvalArgs{ev_controller, ev_model, ev_db, ev_set, ev_set_fps, ev_recorded, ev_bvh, ev_json, ev_path}, config);
    } else if (*rep) {
      ReproduceArgs a;
      a.out = rep_out;
      a.source_bvh = rep_bvh;
      a.profile = rep_profile;
      a.seeds = parse_seeds(rep_seeds);
      a.jobs = rep_jobs;
      a.figures = !rep_no_figures;
      a.figure_script = rep_script;
      a.plan = rep_units.plan;
      a.stage = rep_units.stage;
      a.slurm = rep_units.slurm;
      a.slurm_time_min = rep_units.slurm_time_min;
      a.slurm_mem_mb = rep_units.slurm_mem_mb;
      a.slurm_sbatch = rep_units.slurm_sbatch;
      if (rep_train_threads > 0) config.train_threads = rep_train_threads;
      run_reproduce_command(a, config);
    } else if (*aug) {
      run_augment(AugmentArgs{aug_source, aug_out, aug_bvh}, config);
    } else if (*cov) {
      run_coverage(CoverageArgs{cov_dbs, cov_out, cov_samples, cov_seed}, config);
    } else if (*exp) {
      run_export(ExportArgs{exp_db, exp_bvh, exp_holden}, config);
    } else if (*view) {
      run_view(ViewArgs{view_files, view_out, view_profile, view_report}, config);
    } else if (*ph) {
      run_phases(PhasesArgs{ph_db, ph_out, ph_work, ph_resume}, config);
    } else if (*train_mann_cmd) {
      run_train_mann(TrainArgs{tm_db, tm_out, tm_resume, {}}, config);
    } else if (*train_lmm_cmd) {
      run_train_lmm(TrainArgs{tl_db, tl_out, tl_resume, tl_only}, config);
    } else if (*launch) {
      run_launch(la, config);
    }
  } catch (const Error& e) {
    spdlog::error("{}", e.what());
    return 1;
  } catch (const std::exception& e) {
    spdlog::error("internal error: {}", e.what());
    return 3;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  spdlog::debug("done in {:.2f} s", secs);
  return 0;
}

}  // namespace trajaug
