// run_reproduce(): the chain of commands/reproduce.h. Data stages, training and
// evaluation call the functions the single subcommands call.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include <sys/wait.h>

#include <spdlog/spdlog.h>

#include "control/features.h"
#include "augment/motion_matching.h"
#include "control/recorded_control.h"
#include "augment/synthesis.h"
#include "eval/controller_run.h"
#include "eval/coverage.h"
#include "commands/config.h"
#include "commands/reproduce.h"
#include "commands/stages.h"
#include "commands/torch/training.h"
#include "eval/reproduce.h"
#include "eval/test_sets.h"
#include "models/lmm_capture.h"
#include "motion/database_builder.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/synth_capture.h"
#include "motion/tadb_io.h"
#include "motion/version.h"
#include "motion/yaml_config.h"
#include "train/lmm_trainer.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"

namespace trajaug {

namespace fs = std::filesystem;

namespace {

struct Dataset {
  std::string title;  // Original, Manual, TrajAug (table rows)
  std::string id;     // original, manual, trajaug (file names)
  std::string key;    // the stage key of its .tadb
  std::string path;
  std::string phases_key, phases_path;
};

// OUT/cache/STAGE.key holds the key a stage's outputs were made with.
class StageCache {
 public:
  explicit StageCache(std::string dir) : dir_(std::move(dir)) { fs::create_directories(dir_); }
  bool fresh(const std::string& stage, const std::string& key, const std::vector<std::string>& outputs) const {
    const std::string file = dir_ + "/" + stage + ".key";
    if (!fs::exists(file)) return false;
    if (read_text_file(file, 4096) != key + "\n") return false;
    return std::all_of(outputs.begin(), outputs.end(), [](const std::string& p) { return fs::exists(p); });
  }
  void store(const std::string& stage, const std::string& key) const {
    const std::string text = key + "\n";
    write_file_atomic(dir_ + "/" + stage + ".key", text.data(), text.size());
  }
  void forget(const std::string& stage) const { fs::remove(dir_ + "/" + stage + ".key"); }

 private:
  std::string dir_;
};

class Chain {
 public:
  explicit Chain(const std::string& out_dir) : cache_(out_dir + "/cache") {}

  // Runs `make` unless the stage's key and outputs are current. The key file
  // is removed first and written last, so an interrupted stage reruns.
  template <class Make>
  void stage(const std::string& name, const std::string& key, const std::vector<std::string>& outputs, Make make) {
    ++done_;
    if (cache_.fresh(name, key, outputs)) {
      spdlog::info("reproduce: {} is current (key {})", name, key);
      return;
    }
    spdlog::info("reproduce: {} (key {})", name, key);
    cache_.forget(name);
    const auto t0 = std::chrono::steady_clock::now();
    make();
    for (const std::string& p : outputs) {
      if (!fs::exists(p)) fail("reproduce: stage {} did not write {}", name, p);
    }
    cache_.store(name, key);
    spdlog::info("reproduce: {} done in {:.1f} s", name,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }

  std::string key(std::initializer_list<std::string> parts) const {
    std::string text = std::string("trajaug ") + TRAJAUG_VERSION;
    for (const std::string& p : parts) text += "\n--\n" + p;
    return fnv1a_hex(text);
  }

  StageCache cache_;
  int done_ = 0;
};

ControlTrajectory mirrored(const ControlTrajectory& c) {
  ControlTrajectory m = c;
  for (ControlInput& in : m.inputs) {
    in.stick.x() = -in.stick.x();
    in.facing.x() = -in.facing.x();
  }
  for (Vec3& p : m.path) p.x() = -p.x();
  m.source = c.source + " (mirrored)";
  return m;
}

std::string join_hashes(const std::vector<std::string>& files) {
  std::string out;
  for (const std::string& f : files) out += file_hash_hex(f) + "\n";  // content only: a moved file is the same input
  return out;
}

std::vector<std::string> bvh_files(const std::string& dir) {
  std::vector<std::string> out;
  if (fs::is_regular_file(dir)) return {dir};
  if (!fs::is_directory(dir)) fail("reproduce: --source-bvh {}: not a file or a folder", dir);
  for (const auto& e : fs::directory_iterator(dir)) {  // as `trajaug import DIR`: the folder's own files
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (e.is_regular_file() && ext == ".bvh") out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) fail("reproduce: --source-bvh {}: no .bvh files in the folder", dir);
  return out;
}

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

Table1 run_reproduce(const ReproduceArgs& o, const Config& config) {
  const auto t_start = std::chrono::steady_clock::now();
  if (config.path.empty()) fail("reproduce: give --config configs/PRESET.yaml (before the subcommand)");
  if (o.out.empty()) fail("reproduce: give --out DIR");
  ReproduceSettings s = config.reproduce ? *config.reproduce
                                         : ReproduceSettings::from_yaml(config.yaml.map("reproduce"),
                                                                        fs::path(config.path).parent_path().string());
  if (!o.seeds.empty()) s.seeds = o.seeds;
  s.validate();
  for (const char* dir : {"", "/datasets", "/phases", "/models", "/eval", "/coverage", "/test_sets"}) {
    fs::create_directories(o.out + std::string(dir));
  }
  Chain chain(o.out);
  auto section = [&](const std::string& name) { return config.section_text(name); };
  const MotionMatchingOptions& mm = config.motion_matching;
  ImportOptions import_opt = config.import;
  import_opt.threads = config.threads;
  const std::string data_dir = o.out + "/datasets";

  // --- Original: the source capture.
  Dataset original{"Original", "original", "", data_dir + "/original.tadb", "", ""};
  if (!o.source_bvh.empty()) {
    const std::vector<std::string> files = bvh_files(o.source_bvh);
    const std::string profile_id =
        fs::is_regular_file(o.profile)
            ? "profile file " + file_hash_hex(o.profile)
            : "profile " + o.profile + " " + fnv1a_hex(SkeletonProfile::embedded_text(o.profile));
    original.key = chain.key({"source bvh", join_hashes(files), profile_id, section("import"),
                              section("motion_matching")});
    chain.stage("original", original.key, {original.path}, [&] {
      MotionDatabase db = import_bvh(files, SkeletonProfile::load(o.profile), import_opt);
      save_with_normalisation(original.path, db, config, "reproduce: original");
    });
    if (s.source != "procedural") spdlog::warn("reproduce: --source-bvh is given, so reproduce.source '{}' is not used", s.source);
  } else if (s.source == "lmm-reference") {
    // The reference nets steered by generated controls (models/lmm_capture.h):
    // its own key, from the nets' bytes and every capture option.
    LmmCaptureOptions lo = s.lmm_capture;
    lo.simulation = mm.simulation;
    lo.threads = config.threads;
    std::vector<std::string> nets_files;
    for (const char* f : {"decompressor.bin", "stepper.bin", "projector.bin", "features_norm.txt"}) {
      nets_files.push_back(s.lmm_reference + "/" + f);
    }
    original.key = chain.key({"source lmm-reference", join_hashes(nets_files), lo.key_text(), section("import"),
                              section("motion_matching")});
    chain.stage("original", original.key, {original.path}, [&] {
      const LmmNets nets = load_lmm_nets(s.lmm_reference);
      MotionDatabase db = lmm_capture_database(generate_lmm_capture(nets, lafan1_skeleton(), lo), import_opt);
      save_with_normalisation(original.path, db, config, "reproduce: original");
    });
  } else {
    original.key = chain.key({"source synth", section("synth"), section("import"), section("motion_matching")});
    chain.stage("original", original.key, {original.path}, [&] {
      SynthOptions so = config.synth;
      so.threads = config.threads;
      MotionDatabase db = capture_database(generate_capture(so), import_opt);
      save_with_normalisation(original.path, db, config, "reproduce: original");
    });
  }

  // The recordings are 60 Hz; so must the source be where they are used.
  const float source_fps = load_tadb(original.path).fps;
  const bool recorded_used = !s.recorded_walk.empty() || !s.recorded_run.empty();
  if (recorded_used && std::abs(source_fps - 60.0f) > 1e-3f) {
    fail("reproduce: the recorded steering (recorded_walk, recorded_run) runs at 60 Hz, the source database at {:g} Hz; "
         "set import: fps: 60 or leave the recordings out",
         source_fps);
  }

  // --- Manual: motion matching steered by recorded human control.
  const RecordedControlOptions rco = RecordedControlOptions::for_simulation(mm.simulation);
  std::vector<std::string> manual_inputs;
  if (!s.recorded_walk.empty()) manual_inputs.push_back(s.recorded_walk);
  if (!s.recorded_run.empty()) manual_inputs.push_back(s.recorded_run);
  Dataset manual{"Manual", "manual", "", data_dir + "/manual.tadb", "", ""};
  manual.key = chain.key({"manual", original.key, join_hashes(manual_inputs), join_hashes(s.gamepad_logs),
                          fmt::format("mirror {} original {} warmup {}", s.manual_mirror, s.manual_include_original,
                                      s.warmup_frames),
                          section("motion_matching")});
  chain.stage("manual", manual.key, {manual.path}, [&] {
    const MotionDatabase source = load_tadb(original.path);
    std::vector<ControlTrajectory> controls;
    for (const std::string& f : manual_inputs) {
      controls.push_back(split_recorded(load_recorded_control(f, rco), kRecordedTrainFraction).first);
    }
    for (const std::string& f : s.gamepad_logs) controls.push_back(read_control_csv(f, source.fps));
    if (s.manual_mirror) {
      const size_t n = controls.size();
      for (size_t i = 0; i < n; ++i) controls.push_back(mirrored(controls[i]));
    }
    const MotionMatchingData data(source, mm);
    const auto& cand = data.index->candidates();
    // The first motion-matching candidate at or after the evaluation start frame.
    const int want = evaluation_start_frame(source);
    int start = static_cast<int>(cand.front());
    for (uint32_t c : cand) {
      if (static_cast<int>(c) >= want) {
        start = static_cast<int>(c);
        break;
      }
    }
    MotionDatabase db;
    for (size_t i = 0; i < controls.size(); ++i) {
      db.append(synthesize(data, controls[i], start, s.warmup_frames, fmt::format("manual_{}", i)));
    }
    if (s.manual_include_original) db.append(source);
    save_with_normalisation(manual.path, db, config, "reproduce: manual");
  });

  // --- TrajAug: the augment preset.
  Dataset trajaug{"TrajAug", "trajaug", "", data_dir + "/trajaug.tadb", "", ""};
  trajaug.key = chain.key({"trajaug", original.key, section("augment"), section("controls"),
                           section("motion_matching")});
  chain.stage("trajaug", trajaug.key, {trajaug.path}, [&] {
    const MotionDatabase source = load_tadb(original.path);
    save_tadb(trajaug.path, augment_with_config(source, config).database);
  });

  std::vector<Dataset> datasets = {original, manual, trajaug};
  const bool want_mann = std::count(s.controllers.begin(), s.controllers.end(), "mann") > 0;
  const bool want_lmm = std::count(s.controllers.begin(), s.controllers.end(), "lmm") > 0;

  // --- Phases (for MANN).
  for (Dataset& d : datasets) {
    if (!want_mann) break;
    d.phases_path = o.out + "/phases/" + d.id + ".tadb";
    // Training bytes depend on the LibTorch thread count (DESIGN.md), so it is part of the key.
    d.phases_key = chain.key({"phases", d.key, section("phases"), fmt::format("threads {}", config.train_threads)});
    chain.stage("phases_" + d.id, d.phases_key, {d.phases_path}, [&] {
      const std::string work = o.out + "/phases/" + d.id + ".pae";
      fs::remove_all(work);
      write_phases(PhasesArgs{d.path, d.phases_path, work, false}, config);
    });
  }

  // --- Training, per dataset and seed.
  auto model_dir = [&](const Dataset& d, uint64_t seed, const std::string& c) {
    return fmt::format("{}/models/{}/seed{}/{}", o.out, d.id, seed, c);
  };
  for (const Dataset& d : datasets) {
    for (uint64_t seed : s.seeds) {
      if (want_mann) {
        const std::string dir = model_dir(d, seed, "mann");
        chain.stage(fmt::format("mann_{}_seed{}", d.id, seed),
                    chain.key({"mann", d.phases_key, section("mann"),
                               fmt::format("seed {} threads {}", seed, config.train_threads)}),
                    {dir + "/mann.bin"}, [&] {
                      fs::remove_all(dir);
                      fs::create_directories(dir);
                      train_mann_files(TrainArgs{d.phases_path, dir, false, {}}, config, seed);
                    });
      }
      if (want_lmm) {
        const std::string dir = model_dir(d, seed, "lmm");
        chain.stage(fmt::format("lmm_{}_seed{}", d.id, seed),
                    chain.key({"lmm", d.key, section("lmm"),
                               fmt::format("seed {} threads {}", seed, config.train_threads)}),
                    {dir + "/decompressor.bin", dir + "/stepper.bin", dir + "/projector.bin"}, [&] {
                      fs::remove_all(dir);
                      fs::create_directories(dir);
                      train_lmm_files(TrainArgs{d.path, dir, false, {}}, config, seed);
                    });
      }
    }
  }

  // --- Test sets, at the source's rate (the recordings are 60 Hz: checked above).
  std::vector<TestSet> sets;
  for (const std::string& name : s.test_sets) {  // a user set FILE.csv is named by its file stem
    const std::string recording = name == "recorded-walk" ? s.recorded_walk : name == "recorded-run" ? s.recorded_run : "";
    sets.push_back(choose_test_set(config, name, recording, source_fps));
    write_controls_csv(o.out + "/test_sets/" + sets.back().name + ".csv", sets.back().controls);
    write_test_turns_csv(o.out + "/test_sets/" + sets.back().name + ".turns.csv", sets.back());
  }

  // --- Evaluation and the table.
  Table1 t;
  t.preset = config.path;
  t.config_hash = fnv1a_hex(read_text_file(config.path, 1 << 24));
  t.version = TRAJAUG_VERSION;
  t.seeds = s.seeds;
  t.controllers = s.controllers;
  t.test_sets.clear();
  for (const TestSet& set : sets) t.test_sets.push_back(set.name);  // a user set's file stem
  const MotionDatabase source = load_tadb(original.path);
  const Pose start = evaluation_start_pose(source);
  std::vector<std::vector<Vec3>> simulation_paths;  // the follow gate's reference, per set
  for (const TestSet& set : sets) simulation_paths.push_back(simulation_root_path(set, mm.simulation, start));
  const MannControllerOptions& mann_runtime = config.mann_controller;
  CoverageOptions co;
  co.samples = s.coverage_samples;
  for (const Dataset& d : datasets) {
    t.datasets.push_back(d.title);
    const MotionDatabase db = load_tadb(d.path);
    const CoverageResult cov = database_coverage(db, co, d.id);
    write_coverage_paths_csv(o.out + "/coverage/" + d.id + ".coverage_paths.csv", cov);
    write_coverage_density_csv(o.out + "/coverage/" + d.id + ".coverage_density.csv", cov);
    t.dataset_info.push_back({d.title, db.num_frames, cov.std, cov.std_max_normalised, foot_skating(db).metres_per_frame_30hz});
    spdlog::info("reproduce: {}: {} frames, coverage std {:.3f}", d.title, db.num_frames, cov.std);

    const MotionEnvelope envelope = MotionEnvelope::of(db);  // the follow gate's pose range: this dataset's
    for (const std::string& c : s.controllers) {
      const std::vector<uint64_t> seeds = c == "mm" ? std::vector<uint64_t>{s.seeds.front()} : s.seeds;
      for (uint64_t seed : seeds) {
        const std::string dir = c == "mm" ? std::string() : model_dir(d, seed, c);
        EvalController ctl(c, dir, source, db, mm, mann_runtime);
        for (size_t si = 0; si < sets.size(); ++si) {
          const TestSet& set = sets[si];
          Table1Run run;
          run.dataset = d.title;
          run.controller = c;
          run.test_set = set.name;
          run.seed = seed;
          const std::string stem = fmt::format("{}/eval/{}.{}.seed{}.{}", o.out, d.id, c, seed, set.name);
          fs::remove(stem + ".path.csv");  // no stale output of an earlier run survives a failed one
          fs::remove(stem + ".json");
          ControllerRecording rec;
          try {
            rec = run_controller(ctl.get(), source.skeleton, start, set);
            run.score = score_run(rec, source.skeleton, set, FollowReference{simulation_paths[si], mm.simulation, envelope, {}});
            run.ok = true;
          } catch (const Error& e) {
            run.error = e.what();
            spdlog::warn("reproduce: eval {} {} seed {} {}: {}", d.title, c, seed, set.name, e.what());
          }
          if (run.ok) {
            const std::string path_csv = root_path_csv(rec);
            write_file_atomic(stem + ".path.csv", path_csv.data(), path_csv.size());
            const std::string json = score_json(run.score) + "\n";
            write_file_atomic(stem + ".json", json.data(), json.size());
            if (s.write_bvh) {
              const std::string bvh_dir = o.out + "/eval_bvh";
              fs::create_directories(bvh_dir);
              export_database_bvh(recording_database(rec, source, fs::path(stem).filename().string()), bvh_dir);
            }
            spdlog::info("reproduce: eval {} {} seed {} {}: FS {:.4f} m/frame@30Hz, R {:.3f} s ({}/{} turns), {}", d.title,
                         c, seed, set.name, run.score.foot_skating.metres_per_frame_30hz,
                         run.score.responsiveness.mean_delay_s, run.score.responsiveness.completed,
                         run.score.responsiveness.turns, run.score.follow.verdict);
          }
          t.runs.push_back(std::move(run));
        }
      }
    }
  }
  if (std::count(s.controllers.begin(), s.controllers.end(), "mm")) {
    t.notes.push_back("Motion matching has no training: its row is the controller that synthesized Manual and TrajAug, "
                      "searching each dataset; one run, the first seed's.");
  }
  t.notes.push_back(fmt::format(
      "Manual = motion matching on the source steered by the first two thirds of {} recording(s){}{}{}.",
      manual_inputs.size(), s.gamepad_logs.empty() ? "" : fmt::format(" and {} gamepad log(s)", s.gamepad_logs.size()),
      s.manual_mirror ? ", each also mirrored" : "", s.manual_include_original ? ", plus the source" : ""));
  t.notes.push_back("All controllers start from the source's first standing frame at the origin facing +Z; no IK or "
                    "foot locking in MANN or LMM (the paper's setting). Motion matching's foot lock is on, as in "
                    "augmentation.");
  t.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  write_table1(o.out, t);
  spdlog::info("reproduce: wrote {}/table1.md, table1.csv, table1.json ({:.0f} s)", o.out, t.wall_s);

  if (o.figures) {
    // Debian's interpreter, which setup.sh gave matplotlib (python3 on PATH may be another).
    const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
    const std::string script =
        o.figure_script.empty() ? std::string(TRAJAUG_SCRIPTS_DIR) + "/plot_reproduce.py" : o.figure_script;
    const std::string cmd = quoted(python) + " " + quoted(script) + " " + quoted(o.out);
    spdlog::info("reproduce: figures: {}", cmd);
    const int rc = std::system(cmd.c_str());
    if (rc != 0) {
      const std::string why = rc == -1               ? "could not start a shell"
                              : WIFSIGNALED(rc)      ? fmt::format("killed by signal {}", WTERMSIG(rc))
                              : WEXITSTATUS(rc) == 127 ? std::string("exit status 127: the interpreter was not found")
                                                     : fmt::format("exit status {}", WEXITSTATUS(rc));
      fail("reproduce: the figure script failed ({}): {}; the table is written; rerun with --no-figures to skip the "
           "figures",
           why, cmd);
    }
  }
  return t;
}

void run_reproduce_command(const ReproduceArgs& args, const Config& config) {
  const Table1 t = run_reproduce(args, config);
  std::cout << table1_markdown(t);
  if (!t.complete()) spdlog::warn("reproduce: some cells have no score (see table1.md)");
  for (const Table1Run& r : t.runs) {
    if (r.ok && !r.score.follow.follows) {
      spdlog::warn("reproduce: {} / {} / seed {} / {} does not follow the stick: {}", r.dataset, r.controller, r.seed,
                   r.test_set, r.score.follow.verdict);
    }
  }
}

}  // namespace trajaug
