#include "motion/database.h"

#include <cmath>

#include "motion/error.h"
#include "motion/plausibility.h"

namespace trajaug {

const char* gait_speed_name(GaitSpeed g) {
  switch (g) {
    case GaitSpeed::kIdle: return "idle";
    case GaitSpeed::kWalk: return "walk";
    case GaitSpeed::kRun: return "run";
  }
  return "?";
}

const char* gait_direction_name(GaitDirection d) {
  switch (d) {
    case GaitDirection::kForward: return "forward";
    case GaitDirection::kSideways: return "sideways";
    case GaitDirection::kBackward: return "backward";
  }
  return "?";
}

GaitSpeed parse_gait_speed(const std::string& s, const std::string& context) {
  if (s == "idle") return GaitSpeed::kIdle;
  if (s == "walk") return GaitSpeed::kWalk;
  if (s == "run") return GaitSpeed::kRun;
  fail("{}: gait '{}' is not idle, walk or run", context, s);
}

GaitDirection parse_gait_direction(const std::string& s, const std::string& context) {
  if (s == "forward") return GaitDirection::kForward;
  if (s == "sideways" || s == "strafe") return GaitDirection::kSideways;
  if (s == "backward") return GaitDirection::kBackward;
  fail("{}: direction '{}' is not forward, sideways or backward", context, s);
}

void MotionDatabase::validate() const {
  skeleton.validate();
  if (num_bones != skeleton.num_bones()) fail("database: {} bones but the skeleton has {}", num_bones, skeleton.num_bones());
  if (!(fps >= kMinDatabaseFps && fps <= kMaxDatabaseFps)) {
    fail("database: frame rate {:g} Hz is outside the plausible [{:g}, {:g}] Hz", fps, kMinDatabaseFps, kMaxDatabaseFps);
  }
  const size_t n = static_cast<size_t>(num_frames) * num_bones;
  if (bone_positions.size() != n || bone_rotations.size() != n || bone_velocities.size() != n ||
      bone_angular_velocities.size() != n) {
    fail("database: bone arrays do not hold {} frames x {} bones", num_frames, num_bones);
  }
  if (contacts.size() != static_cast<size_t>(num_frames) * contact_bones.size()) {
    fail("database: contact array holds {} values, expected {}", contacts.size(), num_frames * contact_bones.size());
  }
  if (contact_bones != skeleton.detect_contact_joints()) {
    fail("database: contact bones do not match the skeleton's detect contact joints");
  }
  if (gait_speed.size() != static_cast<size_t>(num_frames) || gait_direction.size() != static_cast<size_t>(num_frames)) {
    fail("database: gait labels do not cover the {} frames", num_frames);
  }
  for (int f = 0; f < num_frames; ++f) {
    if (static_cast<int>(gait_speed[f]) >= kNumGaitSpeeds || static_cast<int>(gait_direction[f]) >= kNumGaitDirections) {
      fail("database: frame {} has an unknown gait label", f);
    }
  }
  for (size_t i = 0; i < contacts.size(); ++i) {
    if (contacts[i] > 1) fail("database: contact value {} at index {} is not 0 or 1", contacts[i], i);
  }
  int expect = 0;
  for (size_t r = 0; r < ranges.size(); ++r) {
    if (ranges[r].start != expect || ranges[r].stop <= ranges[r].start) {
      fail("database: range {} ('{}') is [{}, {}), expected to start at {} and be non-empty", r, ranges[r].source,
           ranges[r].start, ranges[r].stop, expect);
    }
    expect = ranges[r].stop;
  }
  if (expect != num_frames) fail("database: ranges cover {} frames of {}", expect, num_frames);
  const FeatureNormalisation& fn = features;
  if (!fn.empty()) {
    if (fn.blocks.size() != fn.weights.size() || fn.offset.size() != fn.scale.size() || fn.blocks.empty()) {
      fail("database: feature normalisation has mismatched sizes");
    }
    for (size_t c = 0; c < fn.offset.size(); ++c) {
      if (!std::isfinite(fn.offset[c]) || !std::isfinite(fn.scale[c]) || !(fn.scale[c] > 0.0f)) {
        fail("database: feature normalisation column {} is not finite or has a non-positive scale", c);
      }
    }
    for (float w : fn.weights) {
      if (!std::isfinite(w) || !(w > 0.0f)) fail("database: feature block weight {} is not positive", w);
    }
  }
  if (!phases.empty()) {
    const PhaseData& p = phases;
    const size_t m = static_cast<size_t>(num_frames) * p.channels;
    if (p.channels < 0 || p.channels > 256 || p.phase.size() != m || p.frequency.size() != m ||
        p.amplitude.size() != m || p.offset.size() != m || p.manifold.size() != 2 * m) {
      fail("database: phase arrays do not hold {} frames of {} channels", num_frames, p.channels);
    }
    if (!(p.window_s > 0.0f)) fail("database: phase window {} s is not positive", p.window_s);
    for (size_t i = 0; i < m; ++i) {
      if (!(p.phase[i] >= 0.0f && p.phase[i] < 1.0f) || !std::isfinite(p.frequency[i]) || !(p.amplitude[i] >= 0.0f) ||
          !std::isfinite(p.amplitude[i]) || !std::isfinite(p.offset[i])) {
        fail("database: frame {} phase channel {} is out of range (phase {}, frequency {}, amplitude {})",
             i / p.channels, i % p.channels, p.phase[i], p.frequency[i], p.amplitude[i]);
      }
      const float s = p.amplitude[i] * std::sin(6.2831853f * p.phase[i]);
      const float c = p.amplitude[i] * std::cos(6.2831853f * p.phase[i]);
      if (!(std::abs(p.manifold[2 * i] - s) <= 1e-3f * (1.0f + p.amplitude[i])) ||
          !(std::abs(p.manifold[2 * i + 1] - c) <= 1e-3f * (1.0f + p.amplitude[i]))) {
        fail("database: frame {} phase channel {}: the manifold does not match phase and amplitude", i / p.channels,
             i % p.channels);
      }
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const Quat& q = bone_rotations[i];
    if (!bone_positions[i].allFinite() || !bone_velocities[i].allFinite() || !bone_angular_velocities[i].allFinite() ||
        !q.coeffs().allFinite() || std::abs(q.norm() - 1.0f) > 1e-3f) {
      fail("database: frame {} bone '{}' has a non-finite value or a non-unit rotation",
           i / num_bones, shorten(skeleton.names[i % num_bones]));
    }
    // Finite but absurd values (3e38) would overflow in the first square downstream.
    auto bound = [&](const Vec3& v, float limit, const char* what, const char* unit) {
      if (!(v.cwiseAbs().maxCoeff() <= limit)) {
        fail("database: frame {} bone '{}' has {} ({:g}, {:g}, {:g}) {}, beyond the plausible +-{:g} {}", i / num_bones,
             shorten(skeleton.names[i % num_bones]), what, v.x(), v.y(), v.z(), unit, limit, unit);
      }
    };
    bound(bone_positions[i], kMaxAbsPositionM, "position", "m");
    bound(bone_velocities[i], kMaxAbsVelocityMps, "velocity", "m/s");
    bound(bone_angular_velocities[i], kMaxAbsAngularVelocityRadps, "angular velocity", "rad/s");
  }
}

void MotionDatabase::reserve_frames(int frames, int bones, int ncontacts) {
  const size_t n = static_cast<size_t>(frames) * bones;
  bone_positions.reserve(n);
  bone_rotations.reserve(n);
  bone_velocities.reserve(n);
  bone_angular_velocities.reserve(n);
  contacts.reserve(static_cast<size_t>(frames) * ncontacts);
  gait_speed.reserve(frames);
  gait_direction.reserve(frames);
}

void MotionDatabase::append(const MotionDatabase& o) {
  if (num_frames == 0 && ranges.empty()) {
    // Adopt the skeleton and metadata, keep any reserved capacity.
    skeleton = o.skeleton;
    profile = o.profile;
    fps = o.fps;
    num_bones = o.num_bones;
    contact_bones = o.contact_bones;
  } else if (o.num_bones != num_bones || o.fps != fps || o.skeleton.names != skeleton.names ||
             o.contact_bones != contact_bones) {
    fail("database append: '{}' has another skeleton, rate or contact set", o.ranges.empty() ? "" : o.ranges[0].source);
  }
  auto cat = [](auto& a, const auto& b) { a.insert(a.end(), b.begin(), b.end()); };
  cat(bone_positions, o.bone_positions);
  cat(bone_rotations, o.bone_rotations);
  cat(bone_velocities, o.bone_velocities);
  cat(bone_angular_velocities, o.bone_angular_velocities);
  cat(contacts, o.contacts);
  cat(gait_speed, o.gait_speed);
  cat(gait_direction, o.gait_direction);
  features = FeatureNormalisation{};  // the statistics of the parts do not describe the whole
  phases = PhaseData{};               // nor do phases from separately trained autoencoders
  for (ClipRange r : o.ranges) {
    r.start += num_frames;
    r.stop += num_frames;
    ranges.push_back(r);
  }
  num_frames += o.num_frames;
}

void PhaseData::compute_manifold() {
  manifold.resize(2 * phase.size());
  for (size_t i = 0; i < phase.size(); ++i) {
    manifold[2 * i] = amplitude[i] * std::sin(6.2831853f * phase[i]);
    manifold[2 * i + 1] = amplitude[i] * std::cos(6.2831853f * phase[i]);
  }
}

void database_world(const MotionDatabase& db, int frame, Vec3* pos, Quat* rot, Vec3* vel, Vec3* angvel) {
  const size_t i = db.index(frame, 0);
  forward_kinematics_velocity(db.skeleton.parents, &db.bone_positions[i], &db.bone_rotations[i],
                              &db.bone_velocities[i], &db.bone_angular_velocities[i], pos, rot, vel, angvel);
}

}  // namespace trajaug
