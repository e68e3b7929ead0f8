#include "motion/synth/body_pose.h"

#include <algorithm>
#include <cmath>

#include "motion/math.h"

namespace trajaug::synth {

namespace {

// LaFAN1 joint indices (lafan1_skeleton order).
enum Joint {
  kHips, kLeftUpLeg, kLeftLeg, kLeftFoot, kLeftToe, kRightUpLeg, kRightLeg, kRightFoot, kRightToe,
  kSpine, kSpine1, kSpine2, kNeck, kHead, kLeftShoulder, kLeftArm, kLeftForeArm, kLeftHand,
  kRightShoulder, kRightArm, kRightForeArm, kRightHand, kNumJoints
};
constexpr int kUpLeg[2] = {kLeftUpLeg, kRightUpLeg};
constexpr int kLeg[2] = {kLeftLeg, kRightLeg};
constexpr int kFoot[2] = {kLeftFoot, kRightFoot};
constexpr int kToe[2] = {kLeftToe, kRightToe};
constexpr int kShoulder[2] = {kLeftShoulder, kRightShoulder};
constexpr int kArm[2] = {kLeftArm, kRightArm};
constexpr int kForeArm[2] = {kLeftForeArm, kRightForeArm};
constexpr int kHand[2] = {kLeftHand, kRightHand};

double lerp(double a, double b, double t) { return a + (b - a) * t; }
double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}
Vec3 vec(double x, double y, double z) { return Vec3(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)); }

// A heading frame: yaw about +Y, then pitch (forward lean, about the left axis),
// then roll (about the forward axis). Maps heading-frame vectors to world.
Quat heading_frame(double yaw, double pitch, double roll) {
  return quat_yaw(static_cast<float>(yaw)) * Quat(Eigen::AngleAxisf(static_cast<float>(pitch), Vec3::UnitX())) *
         Quat(Eigen::AngleAxisf(static_cast<float>(roll), Vec3::UnitZ()));
}

template <typename T>
T sample_at(const std::vector<T>& v, double t, double dt) {
  const double x = std::clamp(t / dt, 0.0, static_cast<double>(v.size() - 1));
  const size_t i = std::min(static_cast<size_t>(x), v.size() - 2);
  const double f = x - i;
  return static_cast<T>(v[i] * (1.0 - f) + v[i + 1] * f);
}
Vec3 sample_vec(const std::vector<Vec3>& v, double t, double dt) {
  const double x = std::clamp(t / dt, 0.0, static_cast<double>(v.size() - 1));
  const size_t i = std::min(static_cast<size_t>(x), v.size() - 2);
  const float f = static_cast<float>(x - i);
  return v[i] * (1.0f - f) + v[i + 1] * f;
}

double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a < 0) a += 2.0 * kPi;
  return a - kPi;
}

struct FootPose {
  Vec3 ankle, toe;
  double yaw = 0.0, pitch = 0.0;  // pitch > 0: toes up
  bool toe_planted = false;
};

// Rotation that pitches the foot by `pitch` (toes up for > 0) about its lateral axis.
Quat foot_pitch(double yaw, double pitch) {
  const Vec3 left = vec(std::cos(yaw), 0.0, -std::sin(yaw));
  return Quat(Eigen::AngleAxisf(static_cast<float>(-pitch), left));
}

// Flat-foot ankle and toe for a foothold.
void flat_foot(const Support& s, const FootGeometry& g, Vec3* ankle, Vec3* toe) {
  const Vec3 fwd = vec(std::sin(s.yaw), 0.0, std::cos(s.yaw));
  const double rise = g.toe_height_m - g.ankle_height_m;
  const double along = std::sqrt(g.foot_length_m * g.foot_length_m - rise * rise);
  *ankle = s.ground + Vec3(0.0f, g.ankle_height_m, 0.0f);
  *toe = *ankle + fwd * static_cast<float>(along) + Vec3(0.0f, static_cast<float>(rise), 0.0f);
}

// The foot while planted on support `s` at time t (heel-strike roll about the
// heel, flat, toe-off roll about the toe joint).
FootPose planted_foot(const Support& s, const FootGeometry& g, double t) {
  FootPose p;
  p.yaw = s.yaw;
  Vec3 a, toe;
  flat_foot(s, g, &a, &toe);
  const Vec3 fwd = vec(std::sin(s.yaw), 0.0, std::cos(s.yaw));
  if (t < s.toe_down && s.toe_down > s.t_start) {
    const double u = (t - s.t_start) / (s.toe_down - s.t_start);
    p.pitch = s.heel_strike_rad * (1.0 - smoothstep(u));
    const Vec3 heel = s.ground - fwd * g.heel_back_m;
    const Quat r = foot_pitch(s.yaw, p.pitch);
    p.ankle = heel + r * (a - heel);
    p.toe = heel + r * (toe - heel);
    p.toe_planted = false;
  } else if (t > s.heel_up && s.t_end > s.heel_up) {
    const double u = (t - s.heel_up) / (s.t_end - s.heel_up);
    p.pitch = -s.toe_off_rad * u * u;
    const Quat r = foot_pitch(s.yaw, p.pitch);
    p.ankle = toe + r * (a - toe);
    p.toe = toe;
    p.toe_planted = true;
  } else {
    p.ankle = a;
    p.toe = toe;
    p.toe_planted = true;
  }
  return p;
}

// The foot in the air between supports `from` and `to`.
FootPose swing_foot(const Support& from, const Support& to, const FootGeometry& g, double t, double run_blend) {
  const FootPose lift = planted_foot(from, g, from.t_end);
  const FootPose land = planted_foot(to, g, to.t_start);
  const double u = std::clamp((t - from.t_end) / std::max(1e-6, to.t_start - from.t_end), 0.0, 1.0);
  const double s = smoothstep(u);
  FootPose p;
  p.yaw = from.yaw + wrap_angle(to.yaw - from.yaw) * s;
  p.pitch = lerp(lift.pitch, land.pitch, s);
  const double dist = (land.ankle - lift.ankle).norm();
  const double clearance = lerp(0.07, 0.12, run_blend) * std::clamp(dist / 0.5, 0.25, 1.0);
  p.ankle = lift.ankle + (land.ankle - lift.ankle) * static_cast<float>(s);
  p.ankle.y() = static_cast<float>(lerp(lift.ankle.y(), land.ankle.y(), u) + clearance * std::sin(kPi * u));
  const double rise = g.toe_height_m - g.ankle_height_m;
  const double along = std::sqrt(g.foot_length_m * g.foot_length_m - rise * rise);
  const Vec3 fwd = vec(std::sin(p.yaw), 0.0, std::cos(p.yaw));
  p.toe = p.ankle + foot_pitch(p.yaw, p.pitch) * (fwd * static_cast<float>(along) + Vec3(0.0f, static_cast<float>(rise), 0.0f));
  // Never through the floor: lift the whole foot if the toe would dip below its flat height.
  const float dip = g.toe_height_m - p.toe.y();
  if (dip > 0.0f) {
    p.ankle.y() += dip;
    p.toe.y() += dip;
  }
  p.toe_planted = false;
  return p;
}

FootPose foot_at(const std::vector<Support>& sup, const FootGeometry& g, double t, double run_blend) {
  // Supports are sorted; find the first that ends at or after t.
  auto it = std::lower_bound(sup.begin(), sup.end(), t, [](const Support& s, double x) { return s.t_end < x; });
  if (it == sup.end()) return planted_foot(sup.back(), g, sup.back().t_end);
  if (t >= it->t_start) return planted_foot(*it, g, t);
  if (it == sup.begin()) return planted_foot(*it, g, it->t_start);
  return swing_foot(*(it - 1), *it, g, t, run_blend);
}

// Two-bone IK: knee position for hip H, ankle target A, bone lengths, pole.
Vec3 solve_knee(const Vec3& hip, const Vec3& ankle, float l1, float l2, const Vec3& pole, Vec3* ankle_reached) {
  Vec3 d = ankle - hip;
  float dist = d.norm();
  const Vec3 u = d / std::max(dist, 1e-6f);
  const float max_reach = (l1 + l2) * 0.9999f, min_reach = std::abs(l1 - l2) + 1e-3f;
  dist = std::clamp(dist, min_reach, max_reach);
  *ankle_reached = hip + u * dist;
  const float cos_a = std::clamp((l1 * l1 + dist * dist - l2 * l2) / (2.0f * l1 * dist), -1.0f, 1.0f);
  Vec3 n = pole - u * u.dot(pole);
  if (n.squaredNorm() < 1e-10f) n = u.unitOrthogonal();
  n.normalize();
  return hip + (u * cos_a + n * std::sqrt(std::max(0.0f, 1.0f - cos_a * cos_a))) * l1;
}

}  // namespace

BodyTrack animate_body(const Skeleton& skel, const RootPath& root, const Footsteps& steps, const FootGeometry& g,
                       double fps, Random& rng, const std::string& name) {
  const double dt = root.dt_s;
  const double duration = (root.size() - 1) * dt;
  const int frames = static_cast<int>(std::floor(duration * fps + 1e-9)) + 1;
  const int nb = skel.num_bones();

  // Idle layer parameters for this take.
  const double shift_hz = rng.uniform(0.10, 0.20), shift_ph = rng.uniform(0.0, 2.0 * kPi);
  const double shift2_hz = rng.uniform(0.31, 0.45), shift2_ph = rng.uniform(0.0, 2.0 * kPi);
  const double breath_hz = rng.uniform(0.22, 0.30), breath_ph = rng.uniform(0.0, 2.0 * kPi);
  const double look_hz = rng.uniform(0.05, 0.09), look_ph = rng.uniform(0.0, 2.0 * kPi);
  const double arm_hz = rng.uniform(0.15, 0.25), arm_ph = rng.uniform(0.0, 2.0 * kPi);

  const float l1 = skel.offsets[kLeftLeg].norm(), l2 = skel.offsets[kLeftFoot].norm();
  const float leg_reach = 0.985f * (l1 + l2);

  struct FrameState {
    double t, yaw, speed, blend, activity, phase, stance, step_hz, yaw_rate, accel;
    Vec3 pos, vel_body;
    FootPose foot[2];
    Quat hips_rot;
    Vec3 pelvis_xz;
    double height;
  };
  std::vector<FrameState> st(frames);
  for (int k = 0; k < frames; ++k) {
    FrameState& s = st[k];
    s.t = k / fps;
    s.pos = sample_vec(root.position, s.t, dt);
    s.yaw = sample_at(root.yaw, s.t, dt);
    s.vel_body = sample_vec(root.velocity_body, s.t, dt);
    s.speed = s.vel_body.norm();
    s.blend = sample_at(root.run_blend, s.t, dt);
    s.activity = smoothstep(s.speed / 0.6);
    s.phase = sample_at(steps.phase, s.t, dt);
    s.stance = sample_at(steps.stance, s.t, dt);
    s.step_hz = sample_at(steps.step_hz, s.t, dt);
    s.yaw_rate = sample_at(root.yaw_rate, s.t, dt);
    s.accel = sample_at(root.accel_forward, s.t, dt);
    for (int side = 0; side < 2; ++side) s.foot[side] = foot_at(steps.supports[side], g, s.t, s.blend);

    // Pelvis rotation: yaw oscillation with the stride, roll toward the stance
    // side, lean into speed and acceleration, bank into turns.
    const double cyc = 2.0 * kPi * (s.phase - 0.5 * s.stance);
    const double a = s.activity;
    const double psi = -lerp(0.09, 0.14, s.blend) * a * std::cos(2.0 * kPi * s.phase);
    const double idle_shift = (1.0 - a) * (0.7 * std::sin(2.0 * kPi * shift_hz * s.t + shift_ph) +
                                           0.3 * std::sin(2.0 * kPi * shift2_hz * s.t + shift2_ph));
    const double roll = lerp(0.05, 0.02, s.blend) * a * std::cos(cyc) + 0.035 * idle_shift -
                        0.5 * std::atan(s.speed * s.yaw_rate / 9.81);
    const double lean = 0.02 + 0.03 * s.vel_body.z() + std::clamp(0.02 * s.accel, -0.08, 0.08);
    s.hips_rot = quat_from_axes(Vec3::UnitX(), Vec3::UnitY(), heading_frame(s.yaw + psi, 0.6 * lean, roll) * Vec3::UnitY(),
                                heading_frame(s.yaw + psi, 0.6 * lean, roll) * Vec3::UnitZ());
    const Vec3 left = vec(std::cos(s.yaw), 0.0, -std::sin(s.yaw));
    const double sway = lerp(0.022, 0.008, s.blend) * a * std::cos(cyc) + 0.035 * idle_shift;
    s.pelvis_xz = s.pos + left * static_cast<float>(sway);
    // Nominal height: lower at speed; running bobs lowest at mid-stance.
    const double run_bob = 0.025 * s.blend * -std::cos(2.0 * kPi * 2.0 * (s.phase - 0.5 * s.stance));
    double h = 0.905 - 0.012 * std::min(s.speed, 2.0) - 0.025 * s.blend + run_bob - 0.006 * std::abs(idle_shift);
    // Keep both ankles within reach of their hips.
    for (int side = 0; side < 2; ++side) {
      const Vec3 hip_off = s.hips_rot * skel.offsets[kUpLeg[side]];
      const Vec3 hip_xz = s.pelvis_xz + hip_off;
      const Vec3 d = s.foot[side].ankle - hip_xz;
      const double horiz2 = static_cast<double>(d.x()) * d.x() + static_cast<double>(d.z()) * d.z();
      const double reach2 = static_cast<double>(leg_reach) * leg_reach;
      if (horiz2 < reach2) h = std::min(h, s.foot[side].ankle.y() - hip_off.y() + std::sqrt(reach2 - horiz2));
    }
    s.height = h;
  }
  // Smooth the height without breaking reach: a moving minimum, then a moving
  // average over a window no wider, stays at or below every constraint.
  {
    const int r = 3;
    std::vector<double> mn(frames), avg(frames);
    for (int k = 0; k < frames; ++k) {
      double m = st[k].height;
      for (int j = std::max(0, k - r); j <= std::min(frames - 1, k + r); ++j) m = std::min(m, st[j].height);
      mn[k] = m;
    }
    for (int k = 0; k < frames; ++k) {
      double sum = 0.0;
      int cnt = 0;
      for (int j = std::max(0, k - r); j <= std::min(frames - 1, k + r); ++j) {
        sum += mn[j];
        ++cnt;
      }
      avg[k] = sum / cnt;
    }
    for (int k = 0; k < frames; ++k) st[k].height = avg[k];
  }

  BodyTrack out;
  out.clip.name = name;
  out.clip.fps = static_cast<float>(fps);
  out.clip.resize(frames, nb);
  out.toe_contact.resize(static_cast<size_t>(frames) * 2);
  out.step_hz.resize(frames);
  out.mode.resize(frames);
  std::vector<Quat> world_rot(nb);
  std::vector<Vec3> world_pos(nb);
  auto axis_of = [&](int j) {
    for (int c = j + 1; c < nb; ++c) {
      if (skel.parents[c] == j) return Vec3(skel.offsets[c].normalized());
    }
    return Vec3(Vec3::UnitX());
  };
  std::vector<Vec3> local_axis(nb);
  for (int j = 0; j < nb; ++j) local_axis[j] = axis_of(j);
  const Vec3 local_hint = Vec3::UnitY();

  for (int k = 0; k < frames; ++k) {
    const FrameState& s = st[k];
    const double a = s.activity;
    const Vec3 up = Vec3::UnitY();
    world_pos[kHips] = s.pelvis_xz + Vec3(0.0f, static_cast<float>(s.height), 0.0f);
    world_rot[kHips] = s.hips_rot;
    const Vec3 pelvis_fwd = s.hips_rot * Vec3::UnitY();

    // Legs: two-bone IK onto the ankle targets, knees toward the foot's heading.
    for (int side = 0; side < 2; ++side) {
      const FootPose& f = s.foot[side];
      const Vec3 hip = world_pos[kHips] + s.hips_rot * skel.offsets[kUpLeg[side]];
      const Vec3 foot_fwd = vec(std::sin(f.yaw), 0.0, std::cos(f.yaw));
      const Vec3 pole = (foot_fwd + pelvis_fwd).normalized();
      Vec3 reached;
      const Vec3 knee = solve_knee(hip, f.ankle, l1, l2, pole, &reached);
      const Vec3 n = (pole - ((reached - hip).normalized()) * ((reached - hip).normalized().dot(pole))).normalized();
      world_rot[kUpLeg[side]] = quat_from_axes(local_axis[kUpLeg[side]], local_hint, knee - hip, n);
      world_rot[kLeg[side]] = quat_from_axes(local_axis[kLeg[side]], local_hint, reached - knee, n);
      const Quat pitch = foot_pitch(f.yaw, f.pitch);
      world_rot[kFoot[side]] = quat_from_axes(local_axis[kFoot[side]], local_hint, f.toe - f.ankle, pitch * up);
      const double toe_pitch = std::max(f.pitch, 0.0);
      world_rot[kToe[side]] = quat_from_axes(local_axis[kToe[side]], local_hint,
                                             foot_pitch(f.yaw, toe_pitch) * foot_fwd, foot_pitch(f.yaw, toe_pitch) * up);
      out.toe_contact[static_cast<size_t>(k) * 2 + side] = f.toe_planted ? 1 : 0;
    }

    // Spine: counter-rotate the pelvis yaw so the chest turns the other way,
    // lean with speed, breathe, stay upright against the pelvis roll.
    const double psi = -lerp(0.09, 0.14, s.blend) * a * std::cos(2.0 * kPi * s.phase);
    const double cyc = 2.0 * kPi * (s.phase - 0.5 * s.stance);
    const double lean = 0.02 + 0.03 * s.vel_body.z() + std::clamp(0.02 * s.accel, -0.08, 0.08);
    const double breath = 0.012 * std::sin(2.0 * kPi * breath_hz * s.t + breath_ph);
    const double turn_bank = -0.5 * std::atan(s.speed * s.yaw_rate / 9.81);
    const double counter_roll = -lerp(0.05, 0.02, s.blend) * a * std::cos(cyc);
    const int spine[3] = {kSpine, kSpine1, kSpine2};
    Quat chest = Quat::Identity();
    for (int i = 0; i < 3; ++i) {
      const double w = (i + 1) / 3.0;
      const double yaw = s.yaw + psi * (1.0 - 1.35 * w);
      const double pitch = lean * (0.7 + 0.25 * i) + breath * w;
      const double roll = turn_bank * 0.8 + counter_roll * 0.3 * w;
      const Quat fr = heading_frame(yaw, pitch, roll);
      world_rot[spine[i]] = quat_from_axes(local_axis[spine[i]], local_hint, fr * up, fr * Vec3::UnitZ());
      chest = fr;
    }
    // Head: stabilised on the heading, with idle glances.
    const double look = (1.0 - a) * 0.25 * std::sin(2.0 * kPi * look_hz * s.t + look_ph);
    const Quat neck_fr = heading_frame(s.yaw + 0.5 * look, 0.12 + 0.3 * lean, 0.3 * turn_bank);
    world_rot[kNeck] = quat_from_axes(local_axis[kNeck], local_hint, neck_fr * up, neck_fr * Vec3::UnitZ());
    const Quat head_fr = heading_frame(s.yaw + look, -0.06, 0.0);
    world_rot[kHead] = quat_from_axes(local_axis[kHead], local_hint, head_fr * up, head_fr * Vec3::UnitZ());

    // Arms: swing against the same-side foot's stride, elbows bend more when running.
    const Vec3 up_c = chest * up, fwd_c = chest * Vec3::UnitZ(), left_c = chest * Vec3::UnitX();
    const Vec3 heading_fwd = vec(std::sin(s.yaw), 0.0, std::cos(s.yaw));
    for (int side = 0; side < 2; ++side) {
      const float sgn = side == 0 ? 1.0f : -1.0f;
      const Vec3 out_c = left_c * sgn;
      const double stride = (s.foot[side].ankle - world_pos[kHips]).dot(heading_fwd);
      const double idle_arm = (1.0 - a) * 0.04 * std::sin(2.0 * kPi * arm_hz * s.t + arm_ph + side);
      const double swing = std::clamp(-lerp(1.0, 1.6, s.blend) * stride * a, -0.75, 0.75) + idle_arm;
      const double elbow = lerp(0.22 + 0.3 * std::max(swing, 0.0), 1.45, s.blend * a);
      const Vec3 clav = (out_c * 0.95f - up_c * 0.15f + fwd_c * static_cast<float>(0.05 * swing)).normalized();
      world_rot[kShoulder[side]] = quat_from_axes(local_axis[kShoulder[side]], local_hint, clav, fwd_c);
      Vec3 arm = (-up_c * static_cast<float>(std::cos(swing)) + fwd_c * static_cast<float>(std::sin(swing))).normalized();
      const float abd = 0.12f + 0.05f * static_cast<float>(s.blend);
      arm = (arm * std::cos(abd) + out_c * std::sin(abd)).normalized();
      world_rot[kArm[side]] = quat_from_axes(local_axis[kArm[side]], local_hint, arm, out_c);
      Vec3 perp = fwd_c - arm * arm.dot(fwd_c);
      perp = perp.squaredNorm() > 1e-8f ? perp.normalized() : Vec3(-up_c);
      const Vec3 fore = (arm * static_cast<float>(std::cos(elbow)) + perp * static_cast<float>(std::sin(elbow))).normalized();
      world_rot[kForeArm[side]] = quat_from_axes(local_axis[kForeArm[side]], local_hint, fore, out_c);
      world_rot[kHand[side]] = quat_from_axes(local_axis[kHand[side]], local_hint, fore, out_c);
    }

    // World frames -> local rotations; positions are the rest offsets but the root.
    for (int j = 0; j < nb; ++j) {
      const int p = skel.parents[j];
      out.clip.rot(k, j) = p < 0 ? world_rot[j] : (world_rot[p].conjugate() * world_rot[j]).normalized();
      out.clip.pos(k, j) = p < 0 ? world_pos[kHips] : skel.offsets[j];
    }
    out.step_hz[k] = static_cast<float>(a > 0.5 ? s.step_hz : 0.0);
    out.mode[k] = root.mode[std::min(static_cast<size_t>(std::lround(s.t / dt)), root.mode.size() - 1)];
  }
  return out;
}

}  // namespace trajaug::synth
