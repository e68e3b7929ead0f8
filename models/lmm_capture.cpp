#include "models/lmm_capture.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "control/foot_lock.h"
#include "motion/bvh.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"
#include "motion/parallel.h"
#include "motion/random.h"
#include "motion/skeleton_profile.h"
#include "motion/yaml_config.h"

namespace trajaug {

namespace {

constexpr double kMinTakeS = 5.0;

std::string take_name(int k) { return fmt::format("lmm_loco{:02d}_subject5", k + 1); }

// The intent of one control: gait from its label, direction from the stick
// against the held facing (the lafan1 profile's 45° / 135° bands).
void label(const ControlInput& in, GaitSpeed& speed, GaitDirection& dir) {
  speed = static_cast<GaitSpeed>(static_cast<int>(in.gait));
  dir = GaitDirection::kForward;
  if (in.gait == ControlGait::kIdle || in.style == ControlStyle::kForward || in.stick.norm() < 1e-3f) return;
  const float c = std::clamp(in.stick.normalized().dot(in.facing), -1.0f, 1.0f);
  const double deg = std::acos(c) * 180.0 / kPi;
  dir = deg <= 45.0 ? GaitDirection::kForward : deg >= 135.0 ? GaitDirection::kBackward : GaitDirection::kSideways;
}

Quat aligned(const Quat& q, const Quat& ref) { return q.dot(ref) < 0.0f ? Quat(-q.coeffs()) : q; }

// 60 Hz -> 30 Hz: output j = the centred binomial low-pass at 60 Hz frame 2j.
Clip halve_rate(const Clip& c) {
  Clip out;
  out.name = c.name;
  out.fps = c.fps * 0.5f;
  out.resize((c.num_frames + 1) / 2, c.num_bones);
  for (int j = 0; j < out.num_frames; ++j) {
    const int f = 2 * j, a = std::max(f - 1, 0), b = std::min(f + 1, c.num_frames - 1);
    for (int bone = 0; bone < c.num_bones; ++bone) {
      out.pos(j, bone) = 0.25f * c.pos(a, bone) + 0.5f * c.pos(f, bone) + 0.25f * c.pos(b, bone);
      const Quat& mid = c.rot(f, bone);
      Quat q;
      q.coeffs() = 0.25f * aligned(c.rot(a, bone), mid).coeffs() + 0.5f * mid.coeffs() +
                   0.25f * aligned(c.rot(b, bone), mid).coeffs();
      out.rot(j, bone) = q.normalized();
    }
  }
  return out;
}

void check_skeleton(const LmmNets& nets, const Skeleton& lafan1) {
  static const char* kNames[] = {"Hips",          "LeftUpLeg", "LeftLeg",      "LeftFoot", "LeftToe",     "RightUpLeg",
                                 "RightLeg",      "RightFoot", "RightToe",     "Spine",    "Spine1",      "Spine2",
                                 "Neck",          "Head",      "LeftShoulder", "LeftArm",  "LeftForeArm", "LeftHand",
                                 "RightShoulder", "RightArm",  "RightForeArm", "RightHand"};
  constexpr int kJoints = static_cast<int>(sizeof(kNames) / sizeof(kNames[0]));
  if (nets.bones != kJoints + 1) {
    fail("lmm capture: the nets drive {} bones; the LaFAN1 reference nets drive 23 (Simulation + 22 joints)",
         nets.bones);
  }
  if (lafan1.num_bones() != kJoints)
    fail("lmm capture: expected the 22-joint LaFAN1 skeleton, found {} joints", lafan1.num_bones());
  for (int j = 0; j < kJoints; ++j) {
    if (lafan1.names[j] != kNames[j]) {
      fail("lmm capture: joint {} is '{}', the nets' bone order has '{}' (give lafan1_skeleton())", j, lafan1.names[j],
           kNames[j]);
    }
  }
  if (lafan1.roles.hips != 0 || lafan1.parents[0] != -1) fail("lmm capture: the skeleton's root must be Hips");
}

LmmTake make_take(const LmmNets& nets, const Skeleton& skel, const std::vector<int>& parents,
                  const LmmCaptureOptions& o, int k) {
  const ControlTrajectory controls = generate_controls(o.control_options(k));
  LmmOptions lo;
  lo.simulation = o.simulation;
  lo.fps = 60.0f;
  LmmController lmm(nets, parents, lo);
  Pose start;
  start.positions.assign(nets.bones, Vec3::Zero());
  start.rotations.assign(nets.bones, Quat::Identity());
  start.rotations[0] = quat_yaw(yaw_of(controls.inputs[0].facing));
  lmm.reset(start);

  const int n60 = controls.num_frames();
  const int joints = skel.num_bones();
  Clip clip60;
  clip60.name = take_name(k);
  clip60.fps = 60.0f;
  clip60.resize(n60, joints);
  std::vector<uint8_t> contact60(2 * static_cast<size_t>(n60));
  LmmTake take;
  SimulationState sim;
  sim.position = Vec3::Zero();
  sim.rotation = start.rotations[0];
  Vec3 prev_root = Vec3::Zero(), prev_sim = Vec3::Zero();
  const float dt = 1.0f / 60.0f;
  const Skeleton db_skel = add_root_bone(skel, "Simulation");
  FootLocker locker(db_skel, {db_skel.require("LeftToe", "lmm capture"), db_skel.require("RightToe", "lmm capture")});
  FootLockOptions lock;
  lock.enabled = o.foot_lock;
  Pose p;
  for (int f = 0; f < n60; ++f) {
    const ControlInput& in = controls.inputs[static_cast<size_t>(f)];
    p = lmm.step(in);
    for (int j = 1; j < joints; ++j) p.positions[j + 1] = skel.offsets[j];
    locker.apply(p, lock, dt);
    for (int b = 0; b < nets.bones; ++b) {
      if (!p.positions[b].allFinite() || !p.rotations[b].coeffs().allFinite()) {
        fail("lmm capture: take {} frame {} (60 Hz): the nets gave a non-finite value on bone {}", clip60.name, f, b);
      }
    }
    // Hips: the simulation bone composed with the Hips' transform local to it.
    clip60.pos(f, 0) = p.positions[0] + p.rotations[0] * p.positions[1];
    clip60.rot(f, 0) = (p.rotations[0] * p.rotations[1]).normalized();
    for (int j = 1; j < joints; ++j) {
      clip60.pos(f, j) = skel.offsets[j];
      clip60.rot(f, j) = p.rotations[j + 1].normalized();
    }
    contact60[2 * f] = p.contacts[0];
    contact60[2 * f + 1] = p.contacts[1];
    simulate(sim, in, o.simulation, dt);
    if (f > 0) {
      take.travelled_m += (p.positions[0] - prev_root).norm();
      take.nominal_m += (sim.position - prev_sim).norm();
    }
    prev_root = p.positions[0];
    prev_sim = sim.position;
  }
  take.clip = halve_rate(clip60);
  const int n30 = take.clip.num_frames;
  take.toe_contact.resize(2 * static_cast<size_t>(n30));
  take.gait_speed.resize(n30);
  take.gait_direction.resize(n30);
  for (int j = 0; j < n30; ++j) {
    take.toe_contact[2 * j] = contact60[4 * j];
    take.toe_contact[2 * j + 1] = contact60[4 * j + 1];
    label(controls.inputs[static_cast<size_t>(2 * j)], take.gait_speed[j], take.gait_direction[j]);
  }
  take.transitions = lmm.transitions();
  take.recoveries = lmm.recoveries();
  take.clip.validate(skel);
  return take;
}

}  // namespace

LmmCaptureOptions LmmCaptureOptions::from_yaml(const YamlMap& m, LmmCaptureOptions d) {
  m.expect_keys({"seed", "minutes", "takes", "direction_bias", "idle_share", "run_share", "window_min_frames",
                 "window_max_frames", "foot_lock"});
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  d.minutes = m.number("minutes", d.minutes, 0.1, 600.0);
  d.takes = m.integer("takes", d.takes, 1, 100);
  d.direction_bias = m.number("direction_bias", d.direction_bias, 0.0, 1.0);
  d.idle_share = m.number("idle_share", d.idle_share, 0.0, 0.9);
  d.run_share = m.number("run_share", d.run_share, 0.0, 1.0);
  d.window_min_frames = m.integer("window_min_frames", d.window_min_frames, 30, 36000);
  d.window_max_frames = m.integer("window_max_frames", d.window_max_frames, 30, 36000);
  d.foot_lock = m.boolean("foot_lock", d.foot_lock);
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void LmmCaptureOptions::validate() const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(minutes, 0.0, 600.0) || !(minutes > 0.0)) fail("lmm capture: minutes must be in (0, 600], found {}", minutes);
  if (takes < 1 || takes > 100) fail("lmm capture: takes must be in [1, 100], found {}", takes);
  if (!in(direction_bias, 0.0, 1.0)) {
    fail("lmm capture: direction_bias (the forward share of moving windows) must be in [0, 1], found {}",
         direction_bias);
  }
  if (!in(idle_share, 0.0, 0.9)) fail("lmm capture: idle_share must be in [0, 0.9], found {}", idle_share);
  if (!in(run_share, 0.0, 1.0)) fail("lmm capture: run_share must be in [0, 1], found {}", run_share);
  if (window_min_frames < 30 || window_max_frames > 36000 || window_min_frames > window_max_frames) {
    fail("lmm capture: control windows must satisfy 30 <= window_min_frames ({}) <= window_max_frames ({}) <= 36000",
         window_min_frames, window_max_frames);
  }
  const double take_s = minutes * 60.0 / takes;
  if (take_s < kMinTakeS) {
    fail(
        "lmm capture: {} minutes over {} takes gives {:.1f} s per take; each take needs at least {:g} s "
        "(fewer takes or more minutes)",
        minutes, takes, take_s, kMinTakeS);
  }
  if (threads < 1) fail("lmm capture: threads must be at least 1, found {}", threads);
}

int LmmCaptureOptions::take_frames() const { return static_cast<int>(std::lround(minutes * 60.0 * 30.0 / takes)); }

ControlOptions LmmCaptureOptions::control_options(int take) const {
  ControlOptions c;
  c.seed = mix_seed(seed, static_cast<uint64_t>(take));
  c.fps = 60.0;
  c.total_frames = 2 * take_frames() - 1;  // 30 Hz frame j = 60 Hz frame 2j
  c.window_min_frames = window_min_frames;
  c.window_max_frames = window_max_frames;
  const double moving = 1.0 - idle_share;
  const double walk = moving * (1.0 - run_share), run = moving * run_share;
  const double w[kNumControlClasses] = {idle_share * 0.5,      idle_share * 0.5,
                                        walk * direction_bias, walk * (1.0 - direction_bias),
                                        run * direction_bias,  run * (1.0 - direction_bias)};
  std::copy(w, w + kNumControlClasses, c.class_weights);
  c.strafe_facing = StrafeFacing::kRandom;
  return c;
}

std::string LmmCaptureOptions::key_text() const {
  const SimulationOptions& s = simulation;
  // The clamp distance joined the options later: named only when it is not
  // the default, so the keys of existing captures stay as they were.
  const std::string clamp =
      s.clamp_distance_m == SimulationOptions{}.clamp_distance_m ? "" : fmt::format(" clamp {:.9g}", s.clamp_distance_m);
  return fmt::format(
      "lmm capture v1: seed {} minutes {:.17g} takes {} direction_bias {:.17g} idle_share {:.17g} run_share {:.17g} "
      "windows {} {} foot_lock {} simulation {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g}{}",
      seed, minutes, takes, direction_bias, idle_share, run_share, window_min_frames, window_max_frames, foot_lock,
      s.walk_forward_mps, s.walk_side_mps, s.walk_back_mps, s.run_forward_mps, s.run_side_mps, s.run_back_mps,
      s.velocity_halflife_s, s.rotation_halflife_s, clamp);
}

LmmCapture generate_lmm_capture(const LmmNets& nets, const Skeleton& lafan1, const LmmCaptureOptions& o) {
  o.validate();
  nets.validate();
  check_skeleton(nets, lafan1);
  LmmCapture cap;
  cap.skeleton = lafan1;
  const std::vector<int> parents = add_root_bone(lafan1, "Simulation").parents;
  cap.takes.resize(static_cast<size_t>(o.takes));
  // Each take has its own control seed and controller, so threads change nothing.
  parallel_for(cap.takes.size(), o.threads, [&](size_t k) {
    try {
      cap.takes[k] = make_take(nets, lafan1, parents, o, static_cast<int>(k));
    } catch (const std::exception& e) {
      throw Error(e.what());  // bad_alloc too reaches main() as an Error
    }
  });
  return cap;
}

MotionDatabase lmm_capture_database(const LmmCapture& capture, const ImportOptions& options) {
  std::vector<Clip> clips;
  for (const LmmTake& t : capture.takes) clips.push_back(t.clip);
  return build_database(capture.skeleton, SkeletonProfile::load("lafan1"), clips, options);
}

void write_lmm_capture(const LmmCapture& cap, const std::string& dir) {
  StagedDirectory staged(dir);  // all takes appear together or none does
  for (const LmmTake& take : cap.takes) {
    const BvhFile bvh = clip_to_bvh(cap.skeleton, take.clip, 0.01f, EulerOrder::parse("ZYX"));
    write_bvh(staged.path(take.clip.name + ".bvh"), bvh);
    std::string csv = "frame,left_toe_contact,right_toe_contact,gait,direction\n";
    for (int f = 0; f < take.clip.num_frames; ++f) {
      csv += fmt::format("{},{},{},{},{}\n", f, take.toe_contact[2 * f], take.toe_contact[2 * f + 1],
                         gait_speed_name(take.gait_speed[f]), gait_direction_name(take.gait_direction[f]));
    }
    write_file_atomic(staged.path(take.clip.name + ".contacts.csv"), csv);
  }
  staged.commit();
}

}  // namespace trajaug
