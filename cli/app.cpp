#include "cli/app.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "augment/control_generator.h"
#include "augment/recorded_control.h"
#include "augment/synthesis.h"
#include "cli/info.h"
#include "eval/controller_run.h"
#include "eval/coverage.h"
#include "eval/reproduce.h"
#include "eval/test_sets.h"
#include "models/lmm_capture.h"
#include "cli/version.h"
#include "motion/bvh.h"
#include "motion/database_builder.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/holden_io.h"
#include "motion/progress.h"
#include "motion/synth/synth_capture.h"
#include "motion/tadb_io.h"
#include "motion/yaml_config.h"
#include "train/lmm_trainer.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"

namespace trajaug {

namespace {

struct Globals {
  int threads = 0;
  std::string log_level = "info";
  std::string config;
};

// The top-level sections a config may hold. Every section is validated at
// load, whichever subcommand runs, so a typo anywhere in the file is reported.
YamlMap load_config(const std::string& path) {
  if (path.empty()) return YamlMap::load_string("{}", "(no config)");
  YamlMap m = YamlMap::load_file(path);
  m.expect_keys({"import", "synth", "controls", "motion_matching", "augment", "lmm", "phases", "mann", "mann_controller",
                 "reproduce"});
  MannControllerOptions::from_yaml(m.map("mann_controller"), MannControllerOptions{});
  if (m.has("reproduce")) {
    ReproduceSettings::from_yaml(m.map("reproduce"), std::filesystem::path(path).parent_path().string());
  }
  MannTrainOptions::from_yaml(m.map("mann"), MannTrainOptions{});
  PhaseOptions::from_yaml(m.map("phases"), PhaseOptions{});
  ImportOptions::from_yaml(m.map("import"), ImportOptions{});
  LmmTrainOptions::from_yaml(m.map("lmm"), LmmTrainOptions{});
  SynthOptions::from_yaml(m.map("synth"), SynthOptions{});
  augment_options_from_config(m);
  return m;
}

int resolve_threads(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

void ensure_parent_dir(const std::string& path) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::exists(parent)) {
    fail("{}: the output directory '{}' does not exist", path, parent.string());
  }
}

std::vector<uint64_t> parse_seeds(const std::string& text) {
  std::vector<uint64_t> out;
  if (text.empty()) return out;
  if (text.back() == ',') fail("--seeds '{}': a trailing comma; expected e.g. 1,2,3", text);
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    uint64_t v = 0;
    const auto r = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || r.ec != std::errc() || r.ptr != item.data() + item.size()) {
      fail("--seeds '{}': expected comma-separated unsigned integers such as 1,2,3; found '{}'", text, item);
    }
    out.push_back(v);
  }
  return out;
}

SimulationOptions config_simulation(const YamlMap& config) {
  return MotionMatchingOptions::from_yaml(config.map("motion_matching"), {}).simulation;
}

// A test set at `fps` (the database's rate; the recordings are 60 Hz only). A
// name ending in .csv is a user set (user_test_set); `file_fps` is the rate it
// was recorded at (0: unknown, taken to be the database's).
TestSet make_test_set(const YamlMap& config, const std::string& name, const std::string& recorded, float fps,
                      float file_fps = 0.0f) {
  if (is_test_set_file(name)) return user_test_set(name, config_simulation(config), fps, file_fps);
  if (file_fps > 0.0f) fail("--test-set-fps applies to a test set FILE.csv, not to the built-in set '{}'", name);
  const auto& rec = recorded_test_set_names();
  if (std::find(rec.begin(), rec.end(), name) != rec.end()) {
    if (recorded.empty()) fail("test set '{}': give --recorded simulation_*.bin (the recording it is cut from)", name);
    if (std::abs(fps - 60.0f) > 1e-3f) fail("test set '{}': the recordings run at 60 Hz, the database at {:g} Hz", name, fps);
    return recorded_test_set(name, recorded, RecordedControlOptions::for_simulation(config_simulation(config)));
  }
  return scripted_test_set(name, config_simulation(config), fps);
}

// `trajaug eval`: one controller, one test set.
void run_eval_command(const YamlMap& config, const std::string& controller, const std::string& model,
                      const std::string& db_path, const std::string& set_name, const std::string& recorded,
                      const std::string& bvh_dir, const std::string& json_path, const std::string& path_csv,
                      float set_file_fps = 0.0f) {
  const std::string skel_path = db_path.empty() && controller == "mm" ? model : db_path;
  if (skel_path.empty()) fail("eval --controller {}: give --db DB.tadb (the skeleton and start pose)", controller);
  const MotionDatabase db = load_tadb(skel_path);
  const MotionMatchingOptions mm = MotionMatchingOptions::from_yaml(config.map("motion_matching"), {});
  const TestSet set = make_test_set(config, set_name, recorded, db.fps, set_file_fps);
  const MotionDatabase search_db = controller == "mm" && model != skel_path ? load_tadb(model) : MotionDatabase{};
  const MotionDatabase& data_db = controller == "mm" && model != skel_path ? search_db : db;
  EvalController ctl(controller, model, db, data_db, mm,
                     MannControllerOptions::from_yaml(config.map("mann_controller"), MannControllerOptions{}));
  const Pose start = evaluation_start_pose(db);
  const ControllerRecording rec = run_controller(ctl.get(), db.skeleton, start, set);
  const ControllerScore score = score_run(rec, db.skeleton, set, follow_reference(set, mm.simulation, start, data_db));
  const FollowScore& fo = score.follow;
  std::cout << fmt::format("{} on '{}': {} frames, travelled {:.1f} m of {:.1f} m nominal\n", controller, set.name,
                           score.frames, score.travelled_m, fo.nominal_m);
  std::cout << fmt::format("  follows the stick: {} (root to the simulation: mean {:.2f} m, p95 {:.2f} m{})\n",
                           fo.follows ? "yes" : "NO", fo.mean_deviation_m, fo.p95_deviation_m,
                           fo.follows ? "" : "; " + fo.verdict);
  if (!fo.follows) std::cout << "  its FS and R below are not comparable with a controller that follows\n";
  std::cout << fmt::format("  foot skating (Eq. 5): {:.5f} m/frame at 30 Hz ({:.4f} m/s)\n",
                           score.foot_skating.metres_per_frame_30hz, score.foot_skating.metres_per_second);
  std::cout << fmt::format("  responsiveness (Eq. 6): {:.3f} s over {} of {} turns ({} not completed)\n",
                           score.responsiveness.mean_delay_s, score.responsiveness.completed, score.responsiveness.turns,
                           score.responsiveness.not_completed);
  if (!json_path.empty()) {
    ensure_parent_dir(json_path);
    const std::string j = score_json(score) + "\n";
    write_file_atomic(json_path, j.data(), j.size());
  }
  if (!path_csv.empty()) {
    ensure_parent_dir(path_csv);
    const std::string text = root_path_csv(rec);
    write_file_atomic(path_csv, text.data(), text.size());
  }
  if (!bvh_dir.empty()) {
    const auto paths = export_database_bvh(recording_database(rec, db, controller + "_" + set.name), bvh_dir);
    spdlog::info("eval: wrote {}", paths.front());
  }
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
  rep->add_flag("--no-figures", rep_no_figures, "skip the figures (matplotlib)");
  rep->add_option("--figure-script", rep_script, "the figure script (default: the source tree's scripts/plot_reproduce.py)");

  // augment
  auto* aug = app.add_subcommand("augment", "synthesize an augmented database by steering motion matching along random controls");
  std::string aug_source, aug_out, aug_bvh;
  aug->add_option("--source", aug_source, "source .tadb")->required()->check(CLI::ExistingFile);
  aug->add_option("--out", aug_out, "output .tadb (the controls go beside it as OUT.controls.csv)")->required();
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
    const YamlMap config = load_config(g.config);
    const int threads = resolve_threads(g.threads);

    if (*synth && !synth_lmm.empty()) {
      // Defaults from the config's reproduce.lmm_capture, so this writes what reproduce uses.
      LmmCaptureOptions opt;
      if (config.has("reproduce") && config.map("reproduce").has("lmm_capture")) {
        opt = LmmCaptureOptions::from_yaml(config.map("reproduce").map("lmm_capture"), opt);
      }
      if (synth->count("--seed")) opt.seed = synth_seed;
      if (synth->count("--minutes")) opt.minutes = synth_minutes;
      if (synth->count("--direction-bias")) opt.direction_bias = synth_bias;
      if (synth->count("--takes")) opt.takes = synth_takes;
      if (synth->count("--foot-lock")) opt.foot_lock = true;
      opt.simulation = config_simulation(config);
      opt.threads = threads;
      opt.validate();
      spdlog::info("synth-capture --from-lmm {}: {:.1f} minutes in {} takes, seed {}, direction bias {:.2f}", synth_lmm,
                   opt.minutes, opt.takes, opt.seed, opt.direction_bias);
      const LmmNets nets = load_lmm_nets(synth_lmm);
      const LmmCapture cap = generate_lmm_capture(nets, lafan1_skeleton(), opt);
      write_lmm_capture(cap, synth_out);
      for (const auto& take : cap.takes) {
        spdlog::info("  {}/{}.bvh: {} frames at {:g} Hz, travelled {:.1f} m (the controls ask {:.1f} m)", synth_out,
                     take.clip.name, take.clip.num_frames, take.clip.fps, take.travelled_m, take.nominal_m);
      }
    } else if (*synth) {
      SynthOptions opt = SynthOptions::from_yaml(config.map("synth"), SynthOptions{});
      if (synth->count("--seed")) opt.seed = synth_seed;
      if (synth->count("--minutes")) opt.minutes = synth_minutes;
      opt.threads = threads;
      spdlog::info("synth-capture: {:.1f} minutes, seed {}", opt.minutes, opt.seed);
      const SynthCapture cap = generate_capture(opt);
      write_capture(cap, synth_out);
      for (const auto& take : cap.takes) {
        spdlog::info("  {}/{}.bvh: {} frames at {:g} Hz", synth_out, take.clip.name, take.clip.num_frames, take.clip.fps);
      }
    } else if (*imp) {
      ImportOptions opt = ImportOptions::from_yaml(config.map("import"), ImportOptions{});
      if (imp->count("--mirror")) opt.mirror = true;
      if (imp->count("--fps")) opt.fps = imp_fps;
      if (imp->count("--labels")) opt.label_file = imp_labels;
      opt.threads = threads;
      ensure_parent_dir(imp_out);
      const SkeletonProfile profile = SkeletonProfile::load(imp_profile);
      MotionDatabase db;
      if (imp_holden) {
        if (imp_paths.size() != 1) fail("import --holden: expected one database.bin, found {} paths", imp_paths.size());
        std::vector<std::string> names = {"Simulation"};
        if (!imp_names.empty()) {
          for (const BvhJoint& j : read_bvh(imp_names).joints) names.push_back(j.name);
        } else if (profile.name == "lafan1") {
          for (const std::string& n : lafan1_skeleton().names) names.push_back(n);
        } else {
          fail("import --holden: give --names-from FILE.bvh to name the bones of profile '{}'", profile.name);
        }
        db = load_holden_database(imp_paths[0], names, &profile, opt.fps);
      } else {
        db = import_bvh(imp_paths, profile, opt);
      }
      // The motion-matching normalisation travels with the database. A capture
      // without the variety to normalise (e.g. one still pose) still imports.
      try {
        store_feature_normalisation(db, MotionMatchingOptions::from_yaml(config.map("motion_matching"), {}).features);
      } catch (const Error& e) {
        spdlog::warn("import: no feature normalisation stored: {}", e.what());
      }
      save_tadb(imp_out, db);
      spdlog::info("import: wrote {} ({} frames, {} ranges)", imp_out, db.num_frames, db.ranges.size());
    } else if (*ctl && !ctl_test_set.empty()) {
      ensure_parent_dir(ctl_out);
      const TestSet set = make_test_set(config, ctl_test_set, ctl_recorded, 60.0f);
      write_controls_csv(ctl_out, set.controls);
      const std::string stem = ctl_out.size() > 4 && ctl_out.compare(ctl_out.size() - 4, 4, ".csv") == 0
                                   ? ctl_out.substr(0, ctl_out.size() - 4)
                                   : ctl_out;
      write_test_turns_csv(stem + ".turns.csv", set);
      spdlog::info("controls: wrote test set '{}' to {} ({} frames, {} marked turns in {}.turns.csv)", set.name, ctl_out,
                   set.controls.num_frames(), set.turns.size(), stem);
    } else if (*ev) {
      run_eval_command(config, ev_controller, ev_model, ev_db, ev_set, ev_recorded, ev_bvh, ev_json, ev_path, ev_set_fps);
    } else if (*rep) {
      const std::vector<uint64_t> seeds = parse_seeds(rep_seeds);
#ifdef TRAJAUG_HAVE_TORCH
      if (g.config.empty()) fail("reproduce: give --config configs/PRESET.yaml (before the subcommand)");
      ReproduceOptions ro;
      ro.config_path = g.config;
      ro.out_dir = rep_out;
      ro.source_bvh = rep_bvh;
      ro.profile = rep_profile;
      ro.seeds = seeds;
      ro.threads = threads;
      ro.train_threads = g.threads > 0 ? g.threads : 1;
      ro.figures = !rep_no_figures;
      ro.figure_script = rep_script.empty() ? std::string(TRAJAUG_SCRIPTS_DIR) + "/plot_reproduce.py" : rep_script;
      ro.python = std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
      const Table1 t = run_reproduce(ro);
      std::cout << table1_markdown(t);
      if (!t.complete()) spdlog::warn("reproduce: some cells have no score (see table1.md)");
      for (const Table1Run& r : t.runs) {
        if (r.ok && !r.score.follow.follows) {
          spdlog::warn("reproduce: {} / {} / seed {} / {} does not follow the stick: {}", r.dataset, r.controller, r.seed,
                       r.test_set, r.score.follow.verdict);
        }
      }
#else
      (void)seeds;
      fail("reproduce: this build has no LibTorch (configure with -DTRAJAUG_WITH_TORCH=ON)");
#endif
    } else if (*ctl) {
      ControlOptions co = ControlOptions::from_yaml(config.map("controls"), ControlOptions{});
      ensure_parent_dir(ctl_out);
      const GeneratedControls gen = generate_controls_detailed(co);
      write_controls_csv(ctl_out, gen.trajectory);
      if (!ctl_plots.empty()) write_control_plot_files(ctl_plots, gen, co.segments);
      spdlog::info("controls: wrote {} ({} frames, {} windows)", ctl_out, gen.trajectory.num_frames(),
                   gen.trajectory.window_starts.size());
    } else if (*aug) {
      AugmentOptions ao = augment_options_from_config(config);
      ao.threads = threads;
      ensure_parent_dir(aug_out);
      const MotionDatabase source = load_tadb(aug_source);
      AugmentResult result = augment_database(source, ao);
      store_feature_normalisation(result.database, ao.motion_matching.features);
      save_augmented(aug_out, result.database, result.controls);  // both files or neither
      std::cout << "source:\n" << describe_database(source) << "augmented:\n" << describe_database(result.database);
      spdlog::info("augment: wrote {} ({} synthesized + {} original frames, {:.1f}x the source)", aug_out,
                   result.synthesized_frames, ao.include_original ? source.num_frames : 0,
                   static_cast<double>(result.database.num_frames) / source.num_frames);
      if (!aug_bvh.empty()) {
        const auto paths = export_database_bvh(result.database, aug_bvh);
        spdlog::info("augment: wrote {} BVH files to {}", paths.size(), aug_bvh);
      }
    } else if (*cov) {
      CoverageOptions co;
      co.samples = cov_samples;
      co.seed = cov_seed;
      if (!cov_out.empty()) std::filesystem::create_directories(cov_out);
      std::cout << fmt::format("{:<40} {:>10} {:>8} {:>8} {:>10}\n", "database", "std", "samples", "skipped", "std/max");
      for (const std::string& path : cov_dbs) {
        const std::string name = std::filesystem::path(path).stem().string();
        const CoverageResult r = database_coverage(load_tadb(path), co, name);
        std::cout << fmt::format("{:<40} {:>10.4f} {:>8} {:>8} {:>10.4f}\n", name, r.std, r.samples_used,
                                 r.samples_skipped, r.std_max_normalised);
        if (!cov_out.empty()) {
          write_coverage_paths_csv(cov_out + "/" + name + ".coverage_paths.csv", r);
          write_coverage_density_csv(cov_out + "/" + name + ".coverage_density.csv", r);
        }
      }
    } else if (*ph) {
#ifdef TRAJAUG_HAVE_TORCH
      PhaseOptions po = PhaseOptions::from_yaml(config.map("phases"), PhaseOptions{});
      po.threads = g.threads > 0 ? g.threads : 1;
      ensure_parent_dir(ph_out);
      MotionDatabase db = load_tadb(ph_db);
      const PhaseReport r = label_phases(db, po, ph_work.empty() ? ph_out + ".pae" : ph_work, ph_resume);
      save_tadb(ph_out, db);
      std::cout << describe_database(db);
      spdlog::info("phases: wrote {} ({} frames, {} channels; loss {:.4g} -> {:.4g})", ph_out, db.num_frames,
                   db.phases.channels, r.first_loss, r.final_loss);
#else
      fail("phases: this build has no LibTorch (configure with -DTRAJAUG_WITH_TORCH=ON)");
#endif
    } else if (*train_mann_cmd) {
#ifdef TRAJAUG_HAVE_TORCH
      MannTrainOptions mo = MannTrainOptions::from_yaml(config.map("mann"), MannTrainOptions{});
      mo.threads = g.threads > 0 ? g.threads : 1;
      const MotionDatabase db = load_tadb(tm_db);
      const MannTrainReport r = train_mann(db, mo, tm_out, tm_resume);
      std::cout << fmt::format("mann: {} pairs, {} iterations, {:.2f} ms/it, loss {:.4g} -> {:.4g}\n", r.pairs,
                               r.iterations, r.ms_per_iteration, r.first_loss, r.final_loss);
#else
      fail("train mann: this build has no LibTorch (configure with -DTRAJAUG_WITH_TORCH=ON)");
#endif
    } else if (*train_lmm_cmd) {
#ifdef TRAJAUG_HAVE_TORCH
      LmmTrainOptions lo = LmmTrainOptions::from_yaml(config.map("lmm"), LmmTrainOptions{});
      // One thread unless asked: 2 threads are slower than 1 for these sizes here.
      lo.threads = g.threads > 0 ? g.threads : 1;
      std::vector<LmmNetwork> only;
      for (const std::string& n : tl_only) only.push_back(parse_lmm_network(n, "--only"));
      const MotionDatabase db = load_tadb(tl_db);
      const auto reports = train_lmm(db, lo, tl_out, only, tl_resume);
      std::cout << fmt::format("{:<14} {:>10} {:>10} {:>12} {:>12}\n", "network", "iterations", "ms/it", "first loss",
                               "final loss");
      for (const LmmTrainReport& r : reports) {
        std::cout << fmt::format("{:<14} {:>10} {:>10.2f} {:>12.4g} {:>12.4g}\n", lmm_network_name(r.network),
                                 r.iterations, r.ms_per_iteration, r.first_loss, r.final_loss);
      }
#else
      fail("train lmm: this build has no LibTorch (configure with -DTRAJAUG_WITH_TORCH=ON)");
#endif
    } else if (*info) {
      std::cout << describe_file(info_path, info_profile, info_thresholds);
    } else if (*exp) {
      if (exp_bvh.empty() && exp_holden.empty()) fail("export: give --bvh DIR or --holden FILE");
      const MotionDatabase db = load_tadb(exp_db);
      if (!exp_holden.empty()) {
        ensure_parent_dir(exp_holden);
        save_holden_database(exp_holden, db);
        spdlog::info("export: wrote {}", exp_holden);
      } else {
        // Lengths go out in the unit of the profile the database was imported with.
        float units_to_m = 0.01f;
        try {
          units_to_m = SkeletonProfile::load(db.profile).units_to_m;
        } catch (const Error&) {
          spdlog::warn("export: profile '{}' is not available; writing centimetres", db.profile);
        }
        const auto paths = export_database_bvh(db, exp_bvh, units_to_m);
        spdlog::info("export: wrote {} BVH files to {}", paths.size(), exp_bvh);
      }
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
