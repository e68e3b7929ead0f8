#include "augment/synthesis.h"

#include <cmath>

#include <spdlog/spdlog.h>

#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/gait_label.h"
#include "motion/parallel.h"
#include "motion/progress.h"
#include "motion/random.h"
#include "motion/tadb_io.h"
#include "motion/yaml_config.h"

namespace trajaug {

AugmentOptions::AugmentOptions() {
  AugmentPart balanced;
  balanced.name = "balanced";
  balanced.fraction = 0.5;
  AugmentPart forward;
  forward.name = "forward";
  forward.fraction = 0.5;
  const double fw[kNumControlClasses] = {1, 0, 1, 0, 1, 0};  // no strafing: facing follows travel
  std::copy(fw, fw + kNumControlClasses, forward.class_weights);
  parts = {balanced, forward};
}

AugmentOptions AugmentOptions::from_yaml(const YamlMap& m, AugmentOptions d) {
  m.expect_keys({"seed", "sampling", "target", "explore_fraction", "size_multiplier", "include_original", "segment_frames", "warmup_frames",
                 "parts"});
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  if (m.has("sampling")) {
    const std::string mode = m.string("sampling", "coverage");
    if (mode == "coverage") {
      d.sampling = AugmentSampling::kCoverage;
    } else if (mode == "parts") {
      d.sampling = AugmentSampling::kParts;
    } else {
      fail("{}: expected 'coverage' or 'parts', found '{}'", m.where("sampling"), mode);
    }
  }
  if (m.has("target") && d.sampling != AugmentSampling::kCoverage) {
    fail("{}: target applies to sampling: coverage, not to sampling: parts", m.where("target"));
  }
  if (m.has("parts") && d.sampling != AugmentSampling::kParts) {
    fail("{}: parts apply to sampling: parts (the paper's fixed mix); this section samples by coverage (add "
         "'sampling: parts' to use them)",
         m.where("parts"));
  }
  d.target = CoverageTargetOptions::from_yaml(m.map("target"), d.target);
  d.explore_fraction = m.number("explore_fraction", d.explore_fraction, 0.0, 1.0);
  d.size_multiplier = m.number("size_multiplier", d.size_multiplier, 0.0, 1000.0);
  d.include_original = m.boolean("include_original", d.include_original);
  d.segment_frames = m.integer("segment_frames", d.segment_frames, 120, 10'000'000);
  d.warmup_frames = m.integer("warmup_frames", d.warmup_frames, 0, 100000);
  if (m.has("parts")) {
    d.parts.clear();
    for (const YamlMap& p : m.maps("parts")) {
      p.expect_keys({"name", "fraction", "class_weights"});
      AugmentPart part;
      part.name = p.required_string("name");
      part.fraction = p.required_number("fraction", 0.0, 1.0);
      const YamlMap w = p.map("class_weights");
      w.expect_keys({"idle_forward", "idle_strafe", "walk_forward", "walk_strafe", "run_forward", "run_strafe"});
      for (int c = 0; c < kNumControlClasses; ++c) part.class_weights[c] = w.number(control_class_name(c), 1.0, 0.0, 1e6);
      d.parts.push_back(part);
    }
  }
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void AugmentOptions::validate() const {
  target.validate();
  if (sampling == AugmentSampling::kParts && parts.empty() && size_multiplier > 0.0) {
    fail("augment: parts is empty but size_multiplier is {}", size_multiplier);
  }
  double sum = 0.0;
  for (const auto& p : parts) {
    sum += p.fraction;
    double w = 0.0;
    for (double x : p.class_weights) w += x;
    if (!(w > 0.0)) fail("augment: part '{}' has all class weights zero", p.name);
  }
  if (!parts.empty() && std::abs(sum - 1.0) > 1e-6) fail("augment: part fractions sum to {:.4f}, expected 1", sum);
  if (segment_frames < controls.window_max_frames) {
    fail("augment: segment_frames {} is shorter than a control window ({} frames)", segment_frames, controls.window_max_frames);
  }
}

AugmentOptions augment_options_from_config(const YamlMap& m) {
  AugmentOptions o = AugmentOptions::from_yaml(m.map("augment"), AugmentOptions{});
  o.controls = ControlOptions::from_yaml(m.map("controls"), o.controls);
  o.motion_matching = MotionMatchingOptions::from_yaml(m.map("motion_matching"), o.motion_matching);
  o.validate();
  return o;
}

MotionDatabase synthesize(const MotionMatchingData& data, const ControlTrajectory& controls, int start_frame, int warmup,
                          const std::string& name) {
  const MotionDatabase& src = data.db;
  if (std::abs(controls.fps - src.fps) > 1e-3f) {
    fail("synthesize: controls at {} Hz but the database runs at {} Hz", controls.fps, src.fps);
  }
  const int n = controls.num_frames();
  MotionDatabase out;
  out.skeleton = src.skeleton;
  out.profile = src.profile;
  out.fps = src.fps;
  out.num_bones = src.num_bones;
  out.num_frames = n;
  out.contact_bones = src.contact_bones;
  const size_t nb = static_cast<size_t>(src.num_bones);
  out.bone_positions.resize(n * nb);
  out.bone_rotations.resize(n * nb);
  out.bone_velocities.resize(n * nb);
  out.bone_angular_velocities.resize(n * nb);
  out.contacts.resize(static_cast<size_t>(n) * src.num_contacts());
  out.gait_speed.resize(n);
  out.gait_direction.resize(n);
  MotionMatchingController mm(data);
  mm.reset_to_frame(start_frame, Vec3::Zero(), Quat::Identity());
  for (int k = 0; k < warmup && n > 0; ++k) mm.step(controls.inputs[0]);
  const GaitThresholds labels;  // forward within 45 deg, backward beyond 135 deg
  for (int f = 0; f < n; ++f) {
    const ControlInput& in = controls.inputs[f];
    const Pose& p = mm.step(in);
    std::copy(p.positions.begin(), p.positions.end(), out.bone_positions.begin() + f * nb);
    std::copy(p.rotations.begin(), p.rotations.end(), out.bone_rotations.begin() + f * nb);
    std::copy(p.velocities.begin(), p.velocities.end(), out.bone_velocities.begin() + f * nb);
    std::copy(p.angular_velocities.begin(), p.angular_velocities.end(), out.bone_angular_velocities.begin() + f * nb);
    std::copy(p.contacts.begin(), p.contacts.end(), out.contacts.begin() + static_cast<size_t>(f) * src.num_contacts());
    // Labels: the gait is what the control asked for; a strafe's direction is
    // read from the motion (sideways or backward relative to the facing).
    out.gait_speed[f] = static_cast<GaitSpeed>(static_cast<int>(in.gait));
    GaitDirection dir = GaitDirection::kForward;
    if (in.gait != ControlGait::kIdle && in.style == ControlStyle::kStrafe) {
      dir = gait_direction_from_angle(facing_to_velocity_deg(p.rotations[0] * Vec3::UnitZ(), p.velocities[0]), labels);
    }
    out.gait_direction[f] = dir;
  }
  // The foot-lock IK changed leg rotations after the controller's own velocities
  // were known: derive every velocity from the recorded motion instead, as the
  // importer does (the segment is continuous across its control windows).
  if (n > 0) compute_velocities(out, 0, n);
  std::vector<int> starts = controls.window_starts.empty() ? std::vector<int>{0} : controls.window_starts;
  for (size_t w = 0; w < starts.size(); ++w) {
    const int a = starts[w], b = w + 1 < starts.size() ? starts[w + 1] : n;
    if (b > a) out.ranges.push_back({a, b, name + "_w" + std::to_string(w), false});
  }
  out.validate();
  return out;
}

AugmentSummary augment_streamed(const MotionDatabase& source, const AugmentOptions& o, const AugmentSink& sink) {
  o.validate();
  const MotionMatchingData data(source, o.motion_matching);
  AugmentSummary summary;
  summary.source_cells = measure_gait_directions(source, o.target);
  summary.synthesized_cells = empty_gait_directions(o.target);
  const int64_t total = static_cast<int64_t>(std::llround(o.size_multiplier * source.num_frames));
  if (total == 0 && !o.include_original) fail("augment: nothing to write (size_multiplier 0 and include_original false)");
  // A part: frames whose windows ask for one thing — a part's class weights, or
  // cells drawn by weights (coverage sampling's exploration and plan rounds).
  struct Part {
    std::string name;
    int64_t frames = 0;
    const double* class_weights = nullptr;
    std::vector<double> cell_weights;
  };
  struct Job {
    int part, segment, frames;
  };
  const int num_cells = summary.synthesized_cells.num_cells();
  // Per requested cell, the cells its windows' frames landed in (coverage sampling).
  std::vector<std::vector<double>> produced(static_cast<size_t>(num_cells), std::vector<double>(num_cells, 0.0));
  Progress progress("augment: synthesizing", total, "frames");
  const size_t batch = static_cast<size_t>(std::max(1, o.threads)) * 2;
  // Synthesizes part `p` (stream index p) segment by segment, in batches of a
  // few per thread that reach the sink in order, so memory holds one batch
  // whatever the output's size.
  auto run_part = [&](const Part& part, int p) {
    std::vector<Job> jobs;
    int64_t left = part.frames;
    for (int seg = 0; left > 0; ++seg) {
      const int frames = static_cast<int>(std::min<int64_t>(left, o.segment_frames));
      jobs.push_back({p, seg, frames});
      left -= frames;
    }
    std::vector<MotionDatabase> dbs;
    std::vector<GeneratedControls> controls;
    for (size_t first = 0; first < jobs.size(); first += batch) {
      const size_t n = std::min(batch, jobs.size() - first);
      dbs.assign(n, MotionDatabase{});
      controls.clear();
      controls.resize(n);
      parallel_for(n, o.threads, [&](size_t k) {
        try {
          const Job& j = jobs[first + k];
          const uint64_t stream = static_cast<uint64_t>(j.part) * 1'000'003ull + static_cast<uint64_t>(j.segment);
          ControlOptions co = o.controls;
          co.seed = mix_seed(o.seed, stream);
          co.fps = source.fps;
          co.total_frames = j.frames;
          if (part.class_weights) {
            std::copy(part.class_weights, part.class_weights + kNumControlClasses, co.class_weights);
          } else {
            co.cell_weights = part.cell_weights;
            co.direction_bins = o.target.direction_bins;
          }
          controls[k] = generate_controls_detailed(co);
          Random rng(mix_seed(o.seed ^ 0x5eedull, stream));
          const auto& cand = data.index->candidates();
          const int start = static_cast<int>(cand[rng.index(static_cast<int>(cand.size()))]);
          dbs[k] = synthesize(data, controls[k].trajectory, start, o.warmup_frames,
                              part.name + "_s" + std::to_string(j.segment));
          progress.add(j.frames);
        } catch (const std::exception& e) {
          throw Error(e.what());  // any failure (bad_alloc too) reaches main() as an Error
        }
      });
      for (size_t k = 0; k < n; ++k) {
        const std::vector<ControlWindow>& windows = controls[k].windows;
        for (size_t w = 0; w < dbs[k].ranges.size(); ++w) {
          GaitDirectionHistogram h = empty_gait_directions(o.target);
          add_gait_directions(dbs[k], dbs[k].ranges[w], o.target, h);
          for (int c = 0; c < num_cells; ++c) summary.synthesized_cells.counts[static_cast<size_t>(c)] += h.counts[static_cast<size_t>(c)];
          if (w < windows.size() && windows[w].cell >= 0) {
            for (int c = 0; c < num_cells; ++c) produced[static_cast<size_t>(windows[w].cell)][static_cast<size_t>(c)] += h.counts[static_cast<size_t>(c)];
          }
        }
        summary.synthesized_frames += dbs[k].num_frames;
        sink(dbs[k], &controls[k].trajectory);
      }
    }
  };

  if (o.sampling == AugmentSampling::kParts) {
    for (size_t p = 0; p < o.parts.size(); ++p) {
      Part part;
      part.name = o.parts[p].name;
      part.frames = std::llround(o.parts[p].fraction * total);
      part.class_weights = o.parts[p].class_weights;
      run_part(part, static_cast<int>(p));
    }
  } else if (total > 0) {
    // Coverage sampling in two rounds. Exploration: windows ask for every cell
    // by its target share, and what each request produced is measured. Plan:
    // the rest asks for cells chosen from those measurements so that the
    // output's cells come nearest the target (plan_requests), falling back on
    // the open-loop water filling when nothing was explored.
    summary.plan = plan_coverage(summary.source_cells, static_cast<double>(total), o.include_original, o.target);
    Part explore;
    explore.name = "explore";
    explore.frames = std::llround(o.explore_fraction * static_cast<double>(total));
    explore.cell_weights = summary.plan.target.counts;
    if (explore.frames > 0) run_part(explore, 0);
    Part plan;
    plan.name = "coverage";
    plan.frames = total - explore.frames;
    if (plan.frames > 0) {
      std::vector<double> have = summary.synthesized_cells.counts;
      if (o.include_original) {
        for (int c = 0; c < num_cells; ++c) have[static_cast<size_t>(c)] += summary.source_cells.counts[static_cast<size_t>(c)];
      }
      plan.cell_weights = plan_requests(have, produced, static_cast<double>(plan.frames), summary.plan.target.counts);
      if (plan.cell_weights.empty()) plan.cell_weights = summary.plan.window_weights;
      summary.requests = plan.cell_weights;
      run_part(plan, 1);
    }
  }
  progress.finish();
  summary.output_cells = summary.synthesized_cells;
  if (o.include_original) {
    for (size_t c = 0; c < summary.output_cells.counts.size(); ++c) {
      summary.output_cells.counts[c] += summary.source_cells.counts[c];
    }
    sink(source, nullptr);
  }
  return summary;
}

AugmentResult augment_database(const MotionDatabase& source, const AugmentOptions& o) {
  AugmentResult result;
  const int64_t expected =
      std::llround(o.size_multiplier * source.num_frames) + (o.include_original ? source.num_frames : 0);
  result.database.reserve_frames(static_cast<int>(std::min<int64_t>(expected, INT32_MAX)), source.num_bones,
                                 source.num_contacts());
  static_cast<AugmentSummary&>(result) =
      augment_streamed(source, o, [&](const MotionDatabase& part, const ControlTrajectory* controls) {
        result.database.append(part);
        if (controls) result.controls.push_back(*controls);
      });
  result.database.validate();
  return result;
}

AugmentSummary augment_to_file(const MotionDatabase& source, const AugmentOptions& o, const std::string& path) {
  TadbWriter db(path, source);
  AtomicFileWriter controls(path + ".controls.csv");
  AtomicFileWriter cells(path + ".cells.csv");
  FeatureStatistics stats(o.motion_matching.features);
  std::string text = controls_csv_header();
  int64_t frames = 0;
  const AugmentSummary summary = augment_streamed(source, o, [&](const MotionDatabase& part, const ControlTrajectory* c) {
    db.append(part);
    stats.add(part);
    if (c) {
      append_controls_csv_rows(text, *c, frames);
      controls.write(text.data(), text.size());
      text.clear();
    }
    frames += part.num_frames;
  });
  FeatureNormalisation features;
  try {
    features = stats.normalisation();
  } catch (const Error& e) {
    spdlog::warn("augment: no feature normalisation stored: {}", e.what());
  }
  std::vector<GaitDirectionHistogram> hs = {summary.source_cells, summary.synthesized_cells, summary.output_cells};
  std::vector<std::string> names = {"source", "synthesized", "output"};
  if (!summary.plan.target.counts.empty()) {
    hs.push_back(summary.plan.target);
    names.push_back("target");
  }
  const std::string table = gait_direction_csv(names, hs);
  cells.write(table.data(), table.size());
  db.commit(features, {&controls, &cells});
  return summary;
}

ControlTrajectory concatenated_controls(const std::vector<ControlTrajectory>& controls, float fps) {
  ControlTrajectory all;
  all.fps = fps;
  for (const ControlTrajectory& c : controls) {
    const int offset = all.num_frames();
    for (int w : c.window_starts) all.window_starts.push_back(offset + w);
    all.inputs.insert(all.inputs.end(), c.inputs.begin(), c.inputs.end());
    all.path.insert(all.path.end(), c.path.begin(), c.path.end());
  }
  return all;
}

void save_augmented(const std::string& path, const MotionDatabase& database,
                    const std::vector<ControlTrajectory>& controls) {
  const std::vector<uint8_t> db_bytes = serialize_tadb(database);
  const std::string csv = controls_csv(concatenated_controls(controls, database.fps));
  write_files_together({{path, db_bytes.data(), db_bytes.size()}, {path + ".controls.csv", csv.data(), csv.size()}});
}

}  // namespace trajaug
