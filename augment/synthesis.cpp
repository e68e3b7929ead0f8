#include "augment/synthesis.h"

#include <cmath>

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
  m.expect_keys({"seed", "size_multiplier", "include_original", "segment_frames", "warmup_frames", "parts"});
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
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
  if (parts.empty() && size_multiplier > 0.0) fail("augment: parts is empty but size_multiplier is {}", size_multiplier);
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

AugmentResult augment_database(const MotionDatabase& source, const AugmentOptions& o) {
  o.validate();
  const MotionMatchingData data(source, o.motion_matching);
  struct Job {
    int part, segment, frames;
  };
  std::vector<Job> jobs;
  const int64_t total = static_cast<int64_t>(std::llround(o.size_multiplier * source.num_frames));
  for (size_t p = 0; p < o.parts.size(); ++p) {
    int64_t left = static_cast<int64_t>(std::llround(o.parts[p].fraction * total));
    for (int s = 0; left > 0; ++s) {
      const int frames = static_cast<int>(std::min<int64_t>(left, o.segment_frames));
      jobs.push_back({static_cast<int>(p), s, frames});
      left -= frames;
    }
  }
  std::vector<MotionDatabase> parts(jobs.size());
  std::vector<ControlTrajectory> controls(jobs.size());
  int64_t job_frames = 0;
  for (const Job& j : jobs) job_frames += j.frames;
  Progress progress("augment: synthesizing", job_frames, "frames");
  parallel_for(jobs.size(), o.threads, [&](size_t i) {
    try {
      const Job& j = jobs[i];
      const uint64_t stream = static_cast<uint64_t>(j.part) * 1'000'003ull + static_cast<uint64_t>(j.segment);
      ControlOptions co = o.controls;
      co.seed = mix_seed(o.seed, stream);
      co.fps = source.fps;
      co.total_frames = j.frames;
      std::copy(o.parts[j.part].class_weights, o.parts[j.part].class_weights + kNumControlClasses, co.class_weights);
      controls[i] = generate_controls(co);
      Random rng(mix_seed(o.seed ^ 0x5eedull, stream));
      const auto& cand = data.index->candidates();
      const int start = static_cast<int>(cand[rng.index(static_cast<int>(cand.size()))]);
      const std::string name = o.parts[j.part].name + "_s" + std::to_string(j.segment);
      parts[i] = synthesize(data, controls[i], start, o.warmup_frames, name);
      progress.add(j.frames);
    } catch (const std::exception& e) {
      throw Error(e.what());  // any failure (bad_alloc too) reaches main() as an Error
    }
  });
  progress.finish();
  AugmentResult result;
  int64_t frames = 0;
  for (const auto& p : parts) frames += p.num_frames;
  result.synthesized_frames = static_cast<int>(frames);
  if (o.include_original) frames += source.num_frames;
  result.database.reserve_frames(static_cast<int>(frames), source.num_bones, source.num_contacts());
  for (const auto& p : parts) result.database.append(p);
  if (o.include_original) result.database.append(source);
  if (result.database.num_frames == 0) fail("augment: nothing to write (size_multiplier 0 and include_original false)");
  result.database.validate();
  result.controls = std::move(controls);
  return result;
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
