#include "eval/follow.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "eval/controller_run.h"
#include "motion/error.h"

namespace trajaug {

namespace {

Vec3 ground(const Vec3& p) { return Vec3(p.x(), 0.0f, p.z()); }

float wrap_angle(float a) { return std::atan2(std::sin(a), std::cos(a)); }

int window_frames(double window_s, float fps) { return std::max(1, static_cast<int>(std::lround(window_s * fps))); }

// Fastest ground speed of `root` over `w` frames within [start, stop).
double max_window_speed(const std::vector<Vec3>& root, int start, int stop, int w, float fps) {
  double best = 0.0;
  for (int f = start + w; f < stop; ++f) best = std::max(best, static_cast<double>((ground(root[f]) - ground(root[f - w])).norm() * fps / w));
  return best;
}

}  // namespace

MotionEnvelope MotionEnvelope::of(const MotionDatabase& db, double window_s) {
  if (db.num_frames == 0 || db.num_bones == 0) fail("follow: the database has no frames to take the pose range from");
  const int nb = db.num_bones;
  MotionEnvelope e;
  e.lo.assign(nb, Vec3::Constant(std::numeric_limits<float>::max()));
  e.hi.assign(nb, Vec3::Constant(-std::numeric_limits<float>::max()));
  std::vector<Vec3> wp(nb);
  std::vector<Quat> wr(nb);
  std::vector<Vec3> root(db.num_frames);
  for (int f = 0; f < db.num_frames; ++f) {
    const size_t o = db.index(f, 0);
    forward_kinematics(db.skeleton.parents, &db.bone_positions[o], &db.bone_rotations[o], wp.data(), wr.data());
    const Quat inv = wr[0].conjugate();
    for (int j = 0; j < nb; ++j) {
      const Vec3 p = inv * (wp[j] - wp[0]);
      e.lo[j] = e.lo[j].cwiseMin(p);
      e.hi[j] = e.hi[j].cwiseMax(p);
    }
    root[f] = wp[0];
  }
  const int w = window_frames(window_s, db.fps);
  for (const ClipRange& r : db.ranges) {
    e.max_root_speed_mps = std::max(e.max_root_speed_mps, max_window_speed(root, r.start, r.stop, w, db.fps));
  }
  return e;
}

std::vector<Vec3> simulation_root_path(const TestSet& set, const SimulationOptions& simulation, const Pose& start) {
  SimulationState s;
  s.position = ground(start.positions.at(0));
  s.rotation = quat_yaw(yaw_of(start.rotations.at(0) * Vec3::UnitZ()));
  const float dt = 1.0f / set.controls.fps;
  std::vector<Vec3> path;
  path.reserve(set.controls.inputs.size());
  for (const ControlInput& in : set.controls.inputs) {
    simulate(s, in, simulation, dt);
    path.push_back(s.position);
  }
  return path;
}

FollowScore follow_score(const ControllerRecording& run, const Skeleton& skeleton, const TestSet& set,
                         const FollowReference& ref) {
  const FollowOptions& o = ref.options;
  const MotionEnvelope& env = ref.envelope;
  if (static_cast<int>(ref.simulation_path.size()) != run.frames || set.controls.num_frames() != run.frames) {
    fail("follow: the run has {} frames, the simulation path {}, the set '{}' {}", run.frames,
         ref.simulation_path.size(), set.name, set.controls.num_frames());
  }
  if (static_cast<int>(env.lo.size()) != run.bones || static_cast<int>(env.hi.size()) != run.bones) {
    fail("follow: the run has {} bones, the training data's pose range {}", run.bones, env.lo.size());
  }
  FollowScore s;
  std::vector<double> dev(run.frames), facing_dev;
  std::vector<Vec3> root(run.frames);
  for (int f = 0; f < run.frames; ++f) root[f] = run.root(f);
  // The re-anchored simulation: from the character's root every `anchor`
  // frames (its velocity and turning rate from the last frame), then on the
  // stick; frame f's simulated root is after input f, as the run's.
  const int anchor = window_frames(o.anchor_s, run.fps);
  const float dt = 1.0f / run.fps;
  SimulationState sim;
  for (int f = 0; f < run.frames; ++f) {
    const float yaw = yaw_of(run.local_rotations[static_cast<size_t>(f) * run.bones] * Vec3::UnitZ());
    const Quat facing = quat_yaw(yaw);
    if (f % anchor == 0) {
      sim = SimulationState{};
      sim.position = ground(root[f]);
      sim.rotation = facing;
      if (f > 1) {
        // The last two steps: velocity at the frame (the last step's mean
        // plus half a step of acceleration) and acceleration.
        const Vec3 v1 = (ground(root[f]) - ground(root[f - 1])) / dt, v0 = (ground(root[f - 1]) - ground(root[f - 2])) / dt;
        sim.acceleration = (v1 - v0) / dt;
        sim.velocity = v1 + 0.5f * dt * sim.acceleration;
        const Vec3 before = run.local_rotations[static_cast<size_t>(f - 1) * run.bones] * Vec3::UnitZ();
        const Vec3 now = facing * Vec3::UnitZ();
        sim.angular_velocity = Vec3(0.0f, wrap_angle(yaw_of(now) - yaw_of(before)) / dt, 0.0f);
      }
    } else {
      simulate(sim, set.controls.inputs[f], ref.simulation, dt);
    }
    dev[f] = (ground(root[f]) - ground(sim.position)).norm();
    s.mean_deviation_m += dev[f];
    if (set.controls.inputs[f].style == ControlStyle::kStrafe) {
      facing_dev.push_back(std::abs(wrap_angle(yaw - yaw_of(sim.rotation * Vec3::UnitZ()))) * 180.0 / M_PI);
      s.mean_facing_deviation_deg += facing_dev.back();
    }
    if (f > 0) {
      s.travelled_m += (ground(root[f]) - ground(root[f - 1])).norm();
      s.nominal_m += (ground(ref.simulation_path[f]) - ground(ref.simulation_path[f - 1])).norm();
    }
  }
  auto p95 = [](std::vector<double> v) {
    const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.95 * v.size())) - 1);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return v[k];
  };
  if (run.frames > 0) {
    s.mean_deviation_m /= run.frames;
    s.p95_deviation_m = p95(dev);
  }
  s.strafe_frames = static_cast<int>(facing_dev.size());
  if (s.strafe_frames > 0) {
    s.mean_facing_deviation_deg /= s.strafe_frames;
    s.p95_facing_deviation_deg = p95(facing_dev);
  } else {
    s.mean_facing_deviation_deg = s.p95_facing_deviation_deg = std::numeric_limits<double>::quiet_NaN();
  }
  // Divergence: a joint far outside the data's box, or the root too fast.
  const int w = window_frames(o.speed_window_s, run.fps);
  const double speed_limit = o.speed_factor * env.max_root_speed_mps;
  for (int f = 0; f < run.frames; ++f) {
    const size_t base = static_cast<size_t>(f) * run.bones;
    const Quat inv = run.local_rotations[base].conjugate();
    std::string why;
    for (int j = 1; j < run.bones && why.empty(); ++j) {
      const Vec3 p = inv * (run.world_positions[base + j] - run.world_positions[base]);
      const Vec3 out = (env.lo[j] - p).cwiseMax(p - env.hi[j]).cwiseMax(Vec3::Zero());
      if (out.maxCoeff() > o.pose_margin_m) {
        const std::string name = j < static_cast<int>(skeleton.names.size()) ? skeleton.names[j] : std::to_string(j);
        why = fmt::format("{} is {:.2f} m outside the training data's range (margin {:.2f} m)", name, out.maxCoeff(),
                          o.pose_margin_m);
      }
    }
    if (why.empty() && f >= w) {
      const double v = (ground(root[f]) - ground(root[f - w])).norm() * run.fps / w;
      if (v > speed_limit) {
        why = fmt::format("the root moves at {:.2f} m/s over {:.2f} s, above {:.2f} m/s ({:g} x the data's {:.2f})", v,
                          o.speed_window_s, speed_limit, o.speed_factor, env.max_root_speed_mps);
      }
    }
    if (!why.empty()) {
      if (s.frames_out_of_range++ == 0) {
        s.first_out_of_range_frame = f;
        s.diverged_reason = fmt::format("frame {}: {}", f, why);
      }
    }
  }
  // A few frames of a limb past the data's extremes is an overshoot; 0.25 s
  // of them in all is a divergence.
  s.diverged = s.frames_out_of_range >= window_frames(o.diverged_min_s, run.fps);
  std::vector<std::string> reasons;
  const double ratio = s.nominal_m > 0.0 ? s.travelled_m / s.nominal_m : (s.travelled_m > 0.5 ? INFINITY : 1.0);
  if (!(std::abs(ratio - 1.0) <= o.travel_tolerance)) {
    reasons.push_back(fmt::format("travelled {:.1f} m of {:.1f} m nominal ({:+.0f}%, allowed +-{:.0f}%)", s.travelled_m,
                                  s.nominal_m, 100.0 * (ratio - 1.0), 100.0 * o.travel_tolerance));
  }
  if (!(s.mean_deviation_m <= o.max_mean_deviation_m)) {
    reasons.push_back(fmt::format("mean distance to the simulation {:.2f} m (allowed {:.2f} m; p95 {:.2f} m)",
                                  s.mean_deviation_m, o.max_mean_deviation_m, s.p95_deviation_m));
  }
  if (s.strafe_frames > 0 && !(s.mean_facing_deviation_deg <= o.max_mean_facing_deviation_deg)) {
    reasons.push_back(fmt::format(
        "mean facing error while strafing {:.0f} deg against the simulation's (allowed {:.0f} deg; p95 {:.0f} deg, {} "
        "strafe frames)",
        s.mean_facing_deviation_deg, o.max_mean_facing_deviation_deg, s.p95_facing_deviation_deg, s.strafe_frames));
  }
  if (s.diverged) reasons.push_back(fmt::format("diverged at {} ({} frames out of range)", s.diverged_reason, s.frames_out_of_range));
  s.follows = reasons.empty();
  s.verdict = s.follows ? "follows" : fmt::format("{}", fmt::join(reasons, "; "));
  return s;
}

}  // namespace trajaug
