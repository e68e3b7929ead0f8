// run_reproduce(): the chain of commands/reproduce.h. Data stages, training and
// evaluation call the functions the single subcommands call.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include <sys/wait.h>

#include <spdlog/spdlog.h>

#include "control/features.h"
#include "augment/motion_matching.h"
#include "control/recorded_control.h"
#include "augment/synthesis.h"
#include "eval/controller_run.h"
#include "eval/coverage.h"
#include "commands/blas_kernels.h"
#include "commands/config.h"
#include "commands/reproduce.h"
#include "commands/stage_graph.h"
#include "commands/stage_plan.h"
#include "commands/stages.h"
#include "commands/torch/training.h"
#include "eval/reproduce.h"
#include "eval/test_sets.h"
#include "models/lmm_capture.h"
#include "motion/database_builder.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/parallel.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/synth_capture.h"
#include "motion/tadb_io.h"
#include "motion/version.h"
#include "motion/yaml_config.h"
#include "report/reproduce_report.h"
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

// A stage key: the FNV-1a 64 hash of the version and the parts.
std::string stage_key(std::initializer_list<std::string> parts) {
  std::string text = std::string("trajaug ") + TRAJAUG_VERSION;
  for (const std::string& p : parts) text += "\n--\n" + p;
  return fnv1a_hex(text);
}

// A training stage's record (Table1Training without the dataset), one line
// per network: network budget iterations epochs first_loss final_loss, then
// `kernels <compute_kernels_summary()>`: where it trained. No timings, so the
// file is the same bytes for any --jobs on one machine.
void write_training_record(const std::string& path, const std::vector<Table1Training>& rows) {
  std::string text;
  for (const Table1Training& r : rows) {
    text += fmt::format("{} {} {} {:.17g} {:.17g} {:.17g}\n", r.network, r.budget, r.iterations, r.epochs, r.first_loss,
                        r.final_loss);
  }
  text += "kernels " + compute_kernels_summary() + "\n";
  write_file_atomic(path, text);
}

// Reads what write_training_record wrote; a record from before 0.3.4 has no
// kernels line.
std::vector<Table1Training> read_training_record(const std::string& path, const std::string& dataset, uint64_t seed) {
  std::istringstream in(read_text_file(path, 1 << 16));
  std::vector<Table1Training> out;
  std::string kernels;
  int line_number = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    if (line.rfind("kernels ", 0) == 0) {
      kernels = line.substr(8);
      continue;
    }
    std::istringstream row(line);
    Table1Training r;
    if (!(row >> r.network >> r.budget >> r.iterations >> r.epochs >> r.first_loss >> r.final_loss)) {
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      fail("reproduce: {}: line {} of the training record: expected 'network budget iterations epochs first_loss "
           "final_loss' or 'kernels ...', found '{}'", path, line_number, line.substr(0, 80));
    }
    r.dataset = dataset;
    r.seed = seed;
    out.push_back(r);
  }
  if (out.empty()) fail("reproduce: {}: no training record in the file", path);
  for (Table1Training& r : out) r.kernels = kernels;
  return out;
}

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

// Rough seconds of the training stages on one core of a 2-core AVX2 machine
// (round 8, docs/RESULTS.md), for the stage graph's start order only
// (StageSpec::cost). A dataset's frames come from its file size, in the
// source's bytes per frame (the three share a skeleton); one not made yet
// counts as expect()'s multiple of the source (without it, TrajAug's chain,
// the longest of the run, was costed as nothing until its dataset existed, so
// it started last and ended the run alone on one core).
class StageCosts {
 public:
  explicit StageCosts(std::string source) : source_(std::move(source)) {}
  void expect(const std::string& path, double source_multiple) { expected_[path] = source_multiple; }
  double frames(const std::string& path) const {
    if (bytes_per_frame_ <= 0.0) {
      source_frames_ = static_cast<double>(std::max(1, load_tadb(source_).num_frames));
      bytes_per_frame_ = static_cast<double>(fs::file_size(source_)) / source_frames_;
    }
    if (!fs::exists(path)) {
      const auto it = expected_.find(path);
      return source_frames_ * (it == expected_.end() ? 1.0 : it->second);
    }
    return static_cast<double>(fs::file_size(path)) / bytes_per_frame_;
  }
  double phases(const std::string& db, double epochs) const { return frames(db) * (1.45e-3 * epochs + 0.6e-3); }
  double mann(const std::string& db, double epochs) const { return frames(db) * 0.95e-3 * epochs; }
  // The LMM from budget fraction `from` to `to`: the decompressor's new
  // iterations, the stepper's and projector's all, and the feature building
  // and the projector's nearest-frame search, which grow with the frames.
  double lmm(const std::string& db, const LmmTrainOptions& o, double from, double to) const {
    const auto n = [&](LmmNetwork k) { return static_cast<double>(o.iterations[static_cast<int>(k)]); };
    return (to - from) * n(LmmNetwork::kDecompressor) * 13e-3 +
           to * (n(LmmNetwork::kStepper) * 22e-3 + n(LmmNetwork::kProjector) * 6e-3) +
           frames(db) * (0.1e-3 + 0.1e-3 * to);
  }

 private:
  std::string source_;
  std::map<std::string, double> expected_;
  mutable double bytes_per_frame_ = 0.0, source_frames_ = 0.0;
};

// The last stage of a plan: test sets, evaluation, the table and the figures
// (everything after StageGraph::run in the single run). It has no cache key:
// like the single run's evaluation it always reruns.
constexpr const char* kTableStage = "table";

bool is_training_stage(const std::string& id) {
  return id.rfind("phases_", 0) == 0 || id.rfind("mann_", 0) == 0 || id.rfind("lmm_", 0) == 0;
}

// The plan of `reproduce --plan` and `--slurm` (commands/stage_plan.h): every
// stage of the graph, then the table stage after all of them. Each command
// repeats this run's options with the paths as they were given, behind a `cd`
// to this directory when one of them is relative, so the stage's process
// computes the same keys and writes the same bytes (table1's `preset` is the
// config path as given). The thread budget is --threads for the data stages
// and the table, the LibTorch thread count for training; every command also
// gives --train-threads, which is in the training keys.
StagePlan make_plan(const StageGraph& graph, const ReproduceArgs& o, const Config& config,
                    const ReproduceSettings& s) {
  const std::string exe = fs::read_symlink("/proc/self/exe").string();
  auto relative = [](const std::string& p) { return !p.empty() && !fs::path(p).is_absolute(); };
  const bool needs_cwd = relative(o.out) || relative(config.path) || relative(o.source_bvh) ||
                         relative(o.figure_script) || (fs::is_regular_file(o.profile) && relative(o.profile));
  const std::string cwd = needs_cwd ? fs::current_path().string() : std::string();
  auto absolute = [](const std::string& p) { return fs::absolute(p).lexically_normal().string(); };
  auto argv_for = [&](const std::string& id, int threads) {
    std::vector<std::string> a = {exe, "--threads", std::to_string(threads)};
    if (!config.path.empty()) a.insert(a.end(), {"--config", config.path});
    a.insert(a.end(), {"reproduce", "--out", o.out});
    if (!o.source_bvh.empty()) a.insert(a.end(), {"--source-bvh", o.source_bvh, "--profile", o.profile});
    a.insert(a.end(), {"--seeds", fmt::format("{}", fmt::join(s.seeds, ",")), "--train-threads",
                       std::to_string(config.train_threads), "--stage", id});
    if (id == kTableStage && !o.figures) a.push_back("--no-figures");
    if (id == kTableStage && !o.figure_script.empty()) a.insert(a.end(), {"--figure-script", o.figure_script});
    return a;
  };
  auto time_of = [&](bool training) { return o.slurm_time_min > 0 ? o.slurm_time_min : training ? 1440 : 120; };
  StagePlan plan;
  plan.out = absolute(o.out);
  PlannedStage table;
  for (const StageSpec& st : graph.stages()) {
    PlannedStage p;
    p.id = st.name;
    p.key = st.key;
    p.after = st.after;
    for (const std::string& f : st.outputs) p.outputs.push_back(absolute(f));
    const bool training = is_training_stage(st.name);
    p.threads = training ? config.train_threads : config.threads;
    p.time_min = time_of(training);
    p.cwd = cwd;
    p.argv = argv_for(st.name, p.threads);
    plan.stages.push_back(std::move(p));
    table.after.push_back(st.name);
  }
  table.id = kTableStage;
  for (const char* f : {"table1.md", "table1.csv", "table1.json"}) table.outputs.push_back(plan.out + "/" + f);
  if (o.figures) table.outputs.push_back(plan.out + "/figures");
  table.threads = config.threads;
  table.time_min = time_of(false);
  table.cwd = cwd;
  table.argv = argv_for(kTableStage, table.threads);
  plan.stages.push_back(std::move(table));
  return plan;
}

}  // namespace

std::optional<Table1> run_reproduce(const ReproduceArgs& o, const Config& config) {
  const auto t_start = std::chrono::steady_clock::now();
  if (config.path.empty()) fail("reproduce: give --config configs/PRESET.yaml (before the subcommand)");
  if (o.out.empty()) fail("reproduce: give --out DIR");
  if (int(o.plan) + int(!o.stage.empty()) + int(!o.slurm.empty()) > 1) {
    fail("reproduce: give at most one of --plan, --stage and --slurm");
  }
  const bool planning = o.plan || !o.slurm.empty();
  if (!planning) {
    if (const auto w = blas_kernel_warning()) spdlog::warn("{}", *w);
  }
  ReproduceSettings s = config.reproduce ? *config.reproduce
                                         : ReproduceSettings::from_yaml(config.yaml.map("reproduce"),
                                                                        fs::path(config.path).parent_path().string());
  if (!o.seeds.empty()) s.seeds = o.seeds;
  s.validate();
  const int jobs = o.jobs > 0 ? o.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (const char* dir : {"", "/datasets", "/phases", "/models", "/eval", "/coverage", "/test_sets", "/logs"}) {
    if (!planning) fs::create_directories(o.out + std::string(dir));
  }
  StageGraph graph;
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
    original.key = stage_key({"source bvh", join_hashes(files), profile_id, section("import"), section("motion_matching")});
    graph.add({"original", original.key, {original.path}, {}, [&, files] {
                 MotionDatabase db = import_bvh(files, SkeletonProfile::load(o.profile), import_opt);
                 save_with_normalisation(original.path, db, config, "reproduce: original");
               }, {}});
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
    original.key = stage_key({"source lmm-reference", join_hashes(nets_files), lo.key_text(), section("import"),
                              section("motion_matching")});
    graph.add({"original", original.key, {original.path}, {}, [&, lo] {
                 const LmmNets nets = load_lmm_nets(s.lmm_reference);
                 MotionDatabase db = lmm_capture_database(generate_lmm_capture(nets, lafan1_skeleton(), lo), import_opt);
                 save_with_normalisation(original.path, db, config, "reproduce: original");
               }, {}});
  } else {
    original.key = stage_key({"source synth", section("synth"), section("import"), section("motion_matching")});
    graph.add({"original", original.key, {original.path}, {}, [&] {
                 SynthOptions so = config.synth;
                 so.threads = config.threads;
                 MotionDatabase db = capture_database(generate_capture(so), import_opt);
                 save_with_normalisation(original.path, db, config, "reproduce: original");
               }, {}});
  }

  // The recordings are 60 Hz; so must the source be where they are used.
  const bool recorded_used = !s.recorded_walk.empty() || !s.recorded_run.empty();
  auto check_recorded_rate = [recorded_used](float fps) {
    if (recorded_used && std::abs(fps - 60.0f) > 1e-3f) {
      fail("reproduce: the recorded steering (recorded_walk, recorded_run) runs at 60 Hz, the source database at {:g} "
           "Hz; set import: fps: 60 or leave the recordings out",
           fps);
    }
  };

  // --- Manual: motion matching steered by recorded human control.
  const RecordedControlOptions rco = RecordedControlOptions::for_simulation(mm.simulation);
  std::vector<std::string> manual_inputs;
  if (!s.recorded_walk.empty()) manual_inputs.push_back(s.recorded_walk);
  if (!s.recorded_run.empty()) manual_inputs.push_back(s.recorded_run);
  Dataset manual{"Manual", "manual", "", data_dir + "/manual.tadb", "", ""};
  manual.key = stage_key({"manual", original.key, join_hashes(manual_inputs), join_hashes(s.gamepad_logs),
                          fmt::format("mirror {} original {} warmup {}", s.manual_mirror, s.manual_include_original,
                                      s.warmup_frames),
                          section("motion_matching")});
  graph.add({"manual", manual.key, {manual.path}, {"original"}, [&] {
               const MotionDatabase source = load_tadb(original.path);
               check_recorded_rate(source.fps);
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
             }, {}});

  // --- TrajAug: the augment preset.
  Dataset trajaug{"TrajAug", "trajaug", "", data_dir + "/trajaug.tadb", "", ""};
  trajaug.key = stage_key({"trajaug", original.key, section("augment"), section("controls"), section("motion_matching")});
  graph.add({"trajaug", trajaug.key, {trajaug.path}, {"original"}, [&] {
               const MotionDatabase source = load_tadb(original.path);
               const AugmentSummary a = augment_file_with_config(source, config, trajaug.path);
               std::vector<std::string> names = {"source", "synthesized", "output"};
               std::vector<GaitDirectionHistogram> hs = {a.source_cells, a.synthesized_cells, a.output_cells};
               if (!a.plan.target.counts.empty()) {
                 names.push_back("target");
                 hs.push_back(a.plan.target);
               }
               spdlog::info("trajaug: gait x direction of travel, before and after:\n{}", gait_direction_table(names, hs));
             }, {}});

  std::vector<Dataset> datasets = {original, manual, trajaug};
  const bool want_mann = std::count(s.controllers.begin(), s.controllers.end(), "mann") > 0;
  const bool want_lmm = std::count(s.controllers.begin(), s.controllers.end(), "lmm") > 0;
  const std::vector<double>& fractions = s.budget_fractions;  // ascending, ending at 1
  const std::string fractions_text = fmt::format("budget fractions {}", fmt::join(fractions, " "));

  const auto costs = std::make_shared<StageCosts>(original.path);
  costs->expect(trajaug.path, config.augment.size_multiplier + (config.augment.include_original ? 1.0 : 0.0));
  auto epochs_of = [](const TrainSchedule& t) { return t.iterations > 0 ? 1.0 : t.epochs; };

  // --- Phases (for MANN).
  for (Dataset& d : datasets) {
    if (!want_mann) break;
    d.phases_path = o.out + "/phases/" + d.id + ".tadb";
    // Training bytes depend on the LibTorch thread count (DESIGN.md), so it is part of the key.
    d.phases_key = stage_key({"phases", d.key, section("phases"), fmt::format("threads {}", config.train_threads)});
    const std::string record = o.out + "/phases/" + d.id + ".training.txt";
    graph.add({"phases_" + d.id, d.phases_key, {d.phases_path, record}, {d.id}, [&, d, record] {
                 const std::string work = o.out + "/phases/" + d.id + ".pae";
                 fs::remove_all(work);
                 const PhaseReport r = write_phases(PhasesArgs{d.path, d.phases_path, work, false}, config);
                 write_training_record(record, {{"", "phases", 0, 1.0, r.total_iterations, r.epochs, r.first_loss,
                                                 r.final_loss, ""}});
               },
               [costs, d, e = epochs_of(config.phases.schedule)] { return costs->phases(d.path, e); }});
  }

  // --- Training, per dataset and seed. The LMM at budget fraction f < 1 is
  // its own stage (OUT/models/D/seedS/lmm_pF): the decompressor continues the
  // previous fraction's checkpoint, and the stepper and projector train
  // afresh for f of their iterations on its latents (they learn the latent
  // space the compressor made). MANN writes its snapshots while it trains.
  auto model_dir = [&](const Dataset& d, uint64_t seed, const std::string& c, double f) {
    std::string dir = fmt::format("{}/models/{}/seed{}/{}", o.out, d.id, seed, c);
    if (f < 1.0) dir += c == "lmm" ? "_" + snapshot_dir(f) : "/" + snapshot_dir(f);
    return dir;
  };
  const std::string record_name = "training.txt";
  for (const Dataset& d : datasets) {
    for (uint64_t seed : s.seeds) {
      if (want_mann) {
        const std::string dir = model_dir(d, seed, "mann", 1.0);
        std::vector<std::string> outputs = {dir + "/mann.bin", dir + "/" + record_name};
        for (double f : fractions) {
          if (f < 1.0) outputs.push_back(model_dir(d, seed, "mann", f) + "/mann.bin");
        }
        graph.add({fmt::format("mann_{}_seed{}", d.id, seed),
                   stage_key({"mann", d.phases_key, section("mann"),
                              fmt::format("seed {} threads {}", seed, config.train_threads), fractions_text}),
                   outputs, {"phases_" + d.id}, [&, d, seed, dir] {
                     fs::remove_all(dir);
                     fs::create_directories(dir);
                     Config c = config;
                     c.mann.snapshot_fractions.assign(fractions.begin(), fractions.end() - 1);
                     const MannTrainReport r = train_mann_files(TrainArgs{d.phases_path, dir, false, {}}, c, seed);
                     // The snapshots' losses are in mann_loss.csv; the record has the full run's.
                     const std::vector<Table1Training> rows = {
                         {"", "mann", seed, 1.0, r.total_iterations, r.epochs, r.first_loss, r.final_loss, ""}};
                     write_training_record(dir + "/" + record_name, rows);
                   },
                   [costs, d, e = epochs_of(config.mann.schedule)] { return costs->mann(d.path, e); }});
      }
      if (want_lmm) {
        std::string previous_stage, previous_dir;
        double previous_fraction = 0.0;
        for (double f : fractions) {
          const std::string dir = model_dir(d, seed, "lmm", f);
          const std::string name = fmt::format("lmm_{}_seed{}", d.id, seed) + (f < 1.0 ? "_" + snapshot_dir(f) : "");
          std::vector<std::string> after = {d.id};
          if (!previous_stage.empty()) after.push_back(previous_stage);
          graph.add({name,
                     stage_key({"lmm", d.key, section("lmm"), fmt::format("seed {} threads {}", seed, config.train_threads),
                                fractions.size() > 1 ? fmt::format("budget {} after {}", f, previous_stage) : ""}),
                     {dir + "/decompressor.bin", dir + "/stepper.bin", dir + "/projector.bin", dir + "/" + record_name},
                     after, [&, d, seed, f, dir, previous_dir] {
                       fs::remove_all(dir);
                       fs::create_directories(dir);
                       if (!previous_dir.empty()) fs::copy_file(previous_dir + "/decompressor.ckpt", dir + "/decompressor.ckpt");
                       Config c = config;
                       for (int64_t& n : c.lmm.iterations) n = std::max<int64_t>(1, std::llround(f * static_cast<double>(n)));
                       const auto reports = train_lmm_files(TrainArgs{d.path, dir, previous_dir.empty() ? false : true, {}},
                                                            c, seed);
                       const double frames = static_cast<double>(load_tadb(d.path).num_frames);
                       std::vector<Table1Training> rows;
                       for (const LmmTrainReport& r : reports) {
                         const int64_t n = c.lmm.iterations[static_cast<int>(r.network)];
                         rows.push_back({"", lmm_network_name(r.network), seed, f, n, n * c.lmm.batch_size / frames,
                                         r.first_loss, r.final_loss, ""});
                       }
                       write_training_record(dir + "/" + record_name, rows);
                     },
                     [&, costs, d, f, from = previous_dir.empty() ? 0.0 : previous_fraction] {
                       return costs->lmm(d.path, config.lmm, from, f);
                     }});
          previous_stage = name;
          previous_fraction = f;
          previous_dir = dir;
        }
      }
    }
  }

  StageGraphOptions go;
  go.jobs = jobs;
  go.cache_dir = o.out + "/cache";
  go.log_dir = o.out + "/logs";
  // --plan, --slurm: the stages as units of work (commands/stage_plan.h).
  if (planning) {
    const StagePlan plan = make_plan(graph, o, config, s);
    if (o.plan) {
      std::cout << stage_plan_json(plan) << std::flush;
    } else {
      write_slurm_submit(plan, o.slurm, SlurmOptions{o.slurm_mem_mb, o.slurm_sbatch});
      spdlog::info("reproduce: wrote {}/submit.sh ({} jobs, one per stage); submit them with: bash {}/submit.sh",
                   o.slurm, plan.stages.size(), o.slurm);
    }
    return std::nullopt;
  }
  // --stage ID: that stage alone, against the cache (StageGraph::run_one).
  if (!o.stage.empty() && o.stage != kTableStage) {
    const bool known = std::any_of(graph.stages().begin(), graph.stages().end(),
                                   [&](const StageSpec& st) { return st.name == o.stage; });
    if (!known) {
      std::string names;
      for (const StageSpec& st : graph.stages()) names += st.name + ", ";
      fail("reproduce: --stage {}: no such stage; the stages are: {}{} (reproduce --plan lists them)",
           shorten(o.stage), names, kTableStage);
    }
    graph.run_one(o.stage, go);
    return std::nullopt;
  }
  if (o.stage == kTableStage) {
    // The table reads every stage's outputs: all must be current.
    std::vector<std::string> all;
    for (const StageSpec& st : graph.stages()) all.push_back(st.name);
    graph.require_current(all, go.cache_dir, "stage table");
  } else {
    spdlog::info("reproduce: {} stages, up to {} at a time (--jobs)", graph.stages().size(), jobs);
    graph.run(go);
  }
  // One writer of the test sets, the evaluation, the table and the figures at a time.
  const StageLock table_lock(go.cache_dir, kTableStage);

  // --- Test sets, at the source's rate.
  const MotionDatabase source = load_tadb(original.path);
  check_recorded_rate(source.fps);
  std::vector<TestSet> sets;
  for (const std::string& name : s.test_sets) {  // a user set FILE.csv is named by its file stem
    const std::string recording = name == "recorded-walk" ? s.recorded_walk : name == "recorded-run" ? s.recorded_run : "";
    sets.push_back(choose_test_set(config, name, recording, source.fps));
    write_controls_csv(o.out + "/test_sets/" + sets.back().name + ".csv", sets.back().controls);
    write_test_turns_csv(o.out + "/test_sets/" + sets.back().name + ".turns.csv", sets.back());
  }

  // --- Evaluation and the table: every (dataset, controller, seed, budget)
  // is one job of the pool; each writes its own files and table slots, so
  // the bytes do not depend on the thread count.
  Table1 t;
  t.preset = config.path;
  t.config_hash = fnv1a_hex(read_text_file(config.path, 1 << 24));
  t.version = TRAJAUG_VERSION;
  t.seeds = s.seeds;
  t.controllers = s.controllers;
  t.budget_fractions = fractions;
  t.test_sets.clear();
  for (const TestSet& set : sets) t.test_sets.push_back(set.name);  // a user set's file stem
  const Pose start = evaluation_start_pose(source);
  std::vector<std::vector<Vec3>> simulation_paths;  // the follow gate's reference, per set
  for (const TestSet& set : sets) simulation_paths.push_back(simulation_root_path(set, mm.simulation, start));
  const MannControllerOptions& mann_runtime = config.mann_controller;
  std::vector<MotionDatabase> dbs;
  std::vector<MotionEnvelope> envelopes;  // the follow gate's pose range: each dataset's
  for (const Dataset& d : datasets) {
    t.datasets.push_back(d.title);
    dbs.push_back(load_tadb(d.path));
    envelopes.push_back(MotionEnvelope::of(dbs.back()));
  }
  struct EvalJob {
    size_t dataset;
    std::string controller;
    uint64_t seed;
    double budget;
  };
  std::vector<EvalJob> eval_jobs;
  for (size_t di = 0; di < datasets.size(); ++di) {
    for (const std::string& c : s.controllers) {
      const std::vector<uint64_t> seeds = c == "mm" ? std::vector<uint64_t>{s.seeds.front()} : s.seeds;
      for (uint64_t seed : seeds) {
        for (double f : fractions) {
          if (c == "mm" && f < 1.0) continue;  // nothing trained
          eval_jobs.push_back({di, c, seed, f});
        }
      }
    }
  }
  const size_t nd = datasets.size();
  std::vector<CoverageResult> coverage(nd);
  std::vector<std::vector<Table1Run>> job_runs(eval_jobs.size());
  CoverageOptions co;
  co.samples = s.coverage_samples;
  parallel_for(nd + eval_jobs.size(), config.threads, [&](size_t i) {
    if (i < nd) {
      coverage[i] = database_coverage(dbs[i], co, datasets[i].id);
      return;
    }
    const EvalJob& job = eval_jobs[i - nd];
    const Dataset& d = datasets[job.dataset];
    const std::string c = job.controller;
    const std::string dir = c == "mm" ? std::string() : model_dir(d, job.seed, c, job.budget);
    // Every set at once, in lockstep: a MANN's weights are read once per
    // frame for all of them (run_controllers).
    EvalController ctl(c, dir, source, dbs[job.dataset], mm, mann_runtime, static_cast<int>(sets.size()));
    std::vector<Controller*> instances;
    std::vector<const TestSet*> set_ptrs;
    for (size_t si = 0; si < sets.size(); ++si) {
      instances.push_back(&ctl.get(static_cast<int>(si)));
      set_ptrs.push_back(&sets[si]);
    }
    std::vector<ControllerRunResult> results = run_controllers(instances, source.skeleton, start, set_ptrs);
    for (size_t si = 0; si < sets.size(); ++si) {
      const TestSet& set = sets[si];
      Table1Run run;
      run.dataset = d.title;
      run.controller = c;
      run.test_set = set.name;
      run.seed = job.seed;
      run.budget = job.budget;
      const std::string budget_part = job.budget < 1.0 ? "." + snapshot_dir(job.budget) : "";
      const std::string stem = fmt::format("{}/eval/{}.{}.seed{}{}.{}", o.out, d.id, c, job.seed, budget_part, set.name);
      fs::remove(stem + ".path.csv");  // no stale output of an earlier run survives a failed one
      fs::remove(stem + ".json");
      fs::remove(stem + ".clip.js");
      ControllerRecording rec = std::move(results[si].recording);
      try {
        if (!results[si].error.empty()) throw Error(results[si].error);
        run.score = score_run(rec, source.skeleton, set,
                              FollowReference{simulation_paths[si], mm.simulation, envelopes[job.dataset], {}});
        run.ok = true;
      } catch (const Error& e) {
        run.error = e.what();
        spdlog::warn("reproduce: eval {} {} seed {}{} {}: {}", d.title, c, job.seed, budget_part, set.name, e.what());
      }
      if (run.ok) {
        const std::string path_csv = root_path_csv(rec);
        write_file_atomic(stem + ".path.csv", path_csv);
        const std::string json = score_json(run.score) + "\n";
        write_file_atomic(stem + ".json", json);
        if (s.write_bvh && job.budget == 1.0) {
          const std::string bvh_dir = o.out + "/eval_bvh";
          fs::create_directories(bvh_dir);
          export_database_bvh(recording_database(rec, source, fs::path(stem).filename().string()), bvh_dir);
        }
        if (job.budget == 1.0 && job.seed == s.seeds.front()) save_player_clip(stem, rec, source.skeleton, set, run);
        spdlog::info("reproduce: eval {} {} seed {}{} {}: FS {:.4f} m/frame@30Hz, R {:.3f} s ({}/{} turns), {}", d.title,
                     c, job.seed, budget_part, set.name, run.score.foot_skating.metres_per_frame_30hz,
                     run.score.responsiveness.mean_delay_s, run.score.responsiveness.completed,
                     run.score.responsiveness.turns, run.score.follow.verdict);
      }
      job_runs[i - nd].push_back(std::move(run));
    }
  });
  for (size_t di = 0; di < nd; ++di) {
    const Dataset& d = datasets[di];
    const CoverageResult& cov = coverage[di];
    write_coverage_paths_csv(o.out + "/coverage/" + d.id + ".coverage_paths.csv", cov);
    write_coverage_density_csv(o.out + "/coverage/" + d.id + ".coverage_density.csv", cov);
    t.dataset_info.push_back({d.title, dbs[di].num_frames, cov.std, cov.std_max_normalised,
                              foot_skating(dbs[di]).metres_per_frame_30hz});
    spdlog::info("reproduce: {}: {} frames, coverage std {:.3f}", d.title, dbs[di].num_frames, cov.std);
  }
  for (std::vector<Table1Run>& runs : job_runs) {
    for (Table1Run& r : runs) t.runs.push_back(std::move(r));
  }
  // What each training stage did.
  for (const Dataset& d : datasets) {
    if (want_mann) {
      for (Table1Training r : read_training_record(o.out + "/phases/" + d.id + ".training.txt", d.title, config.phases.seed)) {
        t.training.push_back(r);
      }
    }
    for (uint64_t seed : s.seeds) {
      if (want_mann) {
        for (const Table1Training& r : read_training_record(model_dir(d, seed, "mann", 1.0) + "/" + record_name, d.title, seed)) {
          t.training.push_back(r);
        }
      }
      for (double f : want_lmm ? fractions : std::vector<double>{}) {
        for (const Table1Training& r : read_training_record(model_dir(d, seed, "lmm", f) + "/" + record_name, d.title, seed)) {
          t.training.push_back(r);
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
  write_reproduce_report(o.out, t);  // OUT/report.html: Table 1, the figures, the player (report/)
  return t;
}

void run_reproduce_command(const ReproduceArgs& args, const Config& config) {
  const std::optional<Table1> table = run_reproduce(args, config);
  if (!table) return;  // --plan, --slurm, or a --stage before the table
  const Table1& t = *table;
  std::cout << table1_markdown(t);
  if (!t.complete()) spdlog::warn("reproduce: some cells have no score (see table1.md)");
  for (const Table1Run& r : t.runs) {
    if (r.ok && !r.score.follow.follows) {
      spdlog::warn("reproduce: {} / {} / seed {}{} / {} does not follow the stick: {}", r.dataset, r.controller, r.seed,
                   r.budget < 1.0 ? fmt::format(" at {:g}% of its budget", 100.0 * r.budget) : std::string(), r.test_set,
                   r.score.follow.verdict);
    }
  }
}

}  // namespace trajaug
