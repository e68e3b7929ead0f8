#include "motion/synth/synth_capture.h"

#include <cmath>
#include <filesystem>

#include "motion/bvh.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/parallel.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/body_pose.h"
#include "motion/synth/footsteps.h"
#include "motion/synth/root_path.h"
#include "motion/yaml_config.h"

namespace trajaug {


SynthOptions SynthOptions::from_yaml(const YamlMap& m, SynthOptions d) {
  m.expect_keys({"seed", "minutes", "forward_fraction", "sideways_fraction", "backward_fraction", "idle_fraction",
                 "standing_take_s", "run_share"});
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  d.minutes = m.number("minutes", d.minutes, 0.2, 600.0);
  d.forward_fraction = m.number("forward_fraction", d.forward_fraction, 0.0, 1.0);
  d.sideways_fraction = m.number("sideways_fraction", d.sideways_fraction, 0.0, 1.0);
  d.backward_fraction = m.number("backward_fraction", d.backward_fraction, 0.0, 1.0);
  d.idle_fraction = m.number("idle_fraction", d.idle_fraction, 0.0, 0.5);
  d.standing_take_s = m.number("standing_take_s", d.standing_take_s, 0.0, 600.0);
  d.run_share = m.number("run_share", d.run_share, 0.0, 1.0);
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void SynthOptions::validate() const {
  const double sum = forward_fraction + sideways_fraction + backward_fraction;
  if (std::abs(sum - 1.0) > 1e-6) {
    fail("synth: forward_fraction + sideways_fraction + backward_fraction must be 1, found {:.4f}", sum);
  }
  if (!(minutes > 0.0)) fail("synth: minutes must be positive, found {}", minutes);
  if (standing_take_s >= minutes * 60.0) {
    fail("synth: standing_take_s ({} s) must be shorter than the whole capture ({} s)", standing_take_s, minutes * 60.0);
  }
}

Skeleton lafan1_skeleton() {
  // Names, parents and rest offsets (cm) as published in the LaFAN1 BVH files.
  struct J {
    const char* name;
    int parent;
    double x, y, z;
  };
  static const J kJoints[] = {
      {"Hips", -1, 0.0, 0.0, 0.0},
      {"LeftUpLeg", 0, 0.103456, 1.857840, 10.548509},
      {"LeftLeg", 1, 43.500000, -0.000042, 0.000010},
      {"LeftFoot", 2, 42.372192, 0.000019, 0.000000},
      {"LeftToe", 3, 17.299999, 0.000000, 0.000003},
      {"RightUpLeg", 0, 0.103456, 1.857823, -10.548508},
      {"RightLeg", 5, 43.500042, -0.000027, 0.000004},
      {"RightFoot", 6, 42.372261, 0.000000, 0.000010},
      {"RightToe", 7, 17.299994, -0.000006, 0.000017},
      {"Spine", 0, 6.901967, -2.603732, -0.000003},
      {"Spine1", 9, 12.588099, 0.000010, 0.000008},
      {"Spine2", 10, 12.343201, -0.000018, -0.000005},
      {"Neck", 11, 25.832890, 0.000023, 0.000007},
      {"Head", 12, 11.766609, -0.000008, -0.000006},
      {"LeftShoulder", 11, 19.745909, -1.480347, 6.000101},
      {"LeftArm", 14, 11.284133, 0.000018, -0.000020},
      {"LeftForeArm", 15, 33.000050, -0.000013, 0.000019},
      {"LeftHand", 16, 25.200005, 0.000032, 0.000011},
      {"RightShoulder", 11, 19.746101, -1.480358, -6.000078},
      {"RightArm", 18, 11.284140, 0.000000, -0.000001},
      {"RightForeArm", 19, 33.000103, 0.000016, -0.000001},
      {"RightHand", 20, 25.199762, 0.000123, 0.000432},
  };
  Skeleton s;
  for (const J& j : kJoints) {
    s.names.emplace_back(j.name);
    s.parents.push_back(j.parent);
    s.offsets.push_back(Vec3(static_cast<float>(j.x), static_cast<float>(j.y), static_cast<float>(j.z)) * 0.01f);
  }
  SkeletonProfile::load("lafan1").apply(s);
  s.validate();
  return s;
}

namespace {

struct TakePlan {
  std::string name;
  synth::TakeKind kind;
  double duration_s;
};

SynthTake make_take(const Skeleton& skel, const TakePlan& plan, const SynthOptions& o, uint64_t stream) {
  Random rng(mix_seed(o.seed, stream));
  synth::ScheduleOptions so;
  so.kind = plan.kind;
  so.duration_s = plan.duration_s;
  so.forward = o.forward_fraction;
  so.sideways = o.sideways_fraction;
  so.backward = o.backward_fraction;
  so.idle = o.idle_fraction;
  const auto schedule = synth::make_schedule(so, rng);
  const synth::RootPath root = synth::simulate_root(schedule, plan.kind, 1.0 / 120.0);
  const synth::Footsteps steps = synth::plan_footsteps(root);
  const synth::FootGeometry geometry;
  synth::BodyTrack body = synth::animate_body(skel, root, steps, geometry, 30.0, rng, plan.name);
  SynthTake take;
  take.clip = std::move(body.clip);
  take.toe_contact = std::move(body.toe_contact);
  take.step_hz = std::move(body.step_hz);
  for (synth::Mode m : body.mode) {
    take.gait_speed.push_back(synth::gait_speed_of(m, plan.kind));
    take.gait_direction.push_back(synth::gait_direction_of(m));
  }
  take.clip.validate(skel);
  return take;
}

}  // namespace

SynthCapture generate_capture(const SynthOptions& o) {
  o.validate();
  SynthCapture cap;
  cap.skeleton = lafan1_skeleton();
  const double total = o.minutes * 60.0;
  const double moving = total - o.standing_take_s;
  std::vector<TakePlan> plans = {
      {"walk1_subject5", synth::TakeKind::kWalk, moving * (1.0 - o.run_share)},
      {"run1_subject5", synth::TakeKind::kRun, moving * o.run_share},
      {"pushAndStumble1_subject5", synth::TakeKind::kStand, o.standing_take_s},
  };
  std::vector<TakePlan> kept;
  for (const auto& p : plans) {
    if (p.duration_s >= 5.0) kept.push_back(p);
  }
  if (kept.empty()) fail("synth: {} minutes leave no take of at least 5 s", o.minutes);
  cap.takes.resize(kept.size());
  // Each take has its own random stream, so threads change nothing in the output.
  parallel_for(kept.size(), o.threads, [&](size_t i) {
    try {
      cap.takes[i] = make_take(cap.skeleton, kept[i], o, i);
    } catch (const std::exception& e) {
      throw Error(e.what());  // bad_alloc too reaches main() as an Error
    }
  });
  return cap;
}

MotionDatabase capture_database(const SynthCapture& capture, const ImportOptions& options) {
  std::vector<Clip> clips;
  for (const SynthTake& t : capture.takes) clips.push_back(t.clip);
  return build_database(capture.skeleton, SkeletonProfile::load("lafan1"), clips, options);
}

void write_capture(const SynthCapture& cap, const std::string& dir) {
  StagedDirectory staged(dir);  // all takes appear together or none does
  for (const SynthTake& take : cap.takes) {
    const BvhFile bvh = clip_to_bvh(cap.skeleton, take.clip, 0.01f, EulerOrder::parse("ZYX"));
    write_bvh(staged.path(take.clip.name + ".bvh"), bvh);
    std::string csv = "frame,left_toe_contact,right_toe_contact,gait,direction,step_hz\n";
    for (int f = 0; f < take.clip.num_frames; ++f) {
      csv += fmt::format("{},{},{},{},{},{:.4f}\n", f, take.toe_contact[2 * f], take.toe_contact[2 * f + 1],
                         gait_speed_name(take.gait_speed[f]), gait_direction_name(take.gait_direction[f]),
                         take.step_hz[f]);
    }
    write_file_atomic(staged.path(take.clip.name + ".contacts.csv"), csv);
  }
  staged.commit();
}

}  // namespace trajaug
