#include "models/mann_controller.h"

#include <algorithm>
#include <cmath>

#include "control/features.h"
#include "control/root_motion.h"
#include "models/mann_dataset.h"
#include "motion/error.h"
#include "motion/math.h"
#include "motion/yaml_config.h"

namespace trajaug {

namespace {
constexpr int kHistory = MannLayout::kPast * MannLayout::kTrajectoryStride;  // 60 frames
constexpr int kPhaseHistory = MannLayout::kPast * MannLayout::kPhaseStride;  // 12 frames
}  // namespace

float mann_phase_update(float phase, float predicted, float frequency_hz, float dt, float pull) {
  const float advanced = phase + frequency_hz * dt;
  float d = predicted - advanced;
  d -= std::round(d);  // [-0.5, 0.5]: the shorter way round
  const float p = advanced + pull * d;
  return p - std::floor(p);
}

MannControllerOptions MannControllerOptions::from_yaml(const YamlMap& m, MannControllerOptions d) {
  m.expect_keys({"phase_pull_halflife_s", "amplitude_smoothing_s", "moving_amplitude_floor", "trajectory_bias",
                 "clamp_sigmas"});
  auto f = [&](const char* key, float def, double lo, double hi) { return static_cast<float>(m.number(key, def, lo, hi)); };
  d.phase_pull_halflife_s = f("phase_pull_halflife_s", d.phase_pull_halflife_s, 0.0, 100.0);
  d.amplitude_smoothing_s = f("amplitude_smoothing_s", d.amplitude_smoothing_s, 0.0, 10.0);
  d.moving_amplitude_floor = f("moving_amplitude_floor", d.moving_amplitude_floor, 0.0, 2.0);
  d.trajectory_bias = f("trajectory_bias", d.trajectory_bias, 0.1, 20.0);
  d.clamp_sigmas = f("clamp_sigmas", d.clamp_sigmas, 1.0, 1000.0);
  return d;
}

MannController::MannController(const MannNet& net, const MannControllerOptions& options)
    : net_(net), options_(options) {
  net_.validate();
  const MannLayout& l = net_.layout;
  x_.resize(l.x_size());
  g_.resize(l.g_size());
  y_.resize(l.y_size());
  for (int j = 1; j <= MannLayout::kPast; ++j) {
    offsets_.push_back(j * MannLayout::kTrajectoryStride - 1);
    offsets_.push_back(j * MannLayout::kTrajectoryStride);
  }
  out_.positions.assign(l.bones, Vec3::Zero());
  out_.rotations.assign(l.bones, Quat::Identity());
  out_.velocities.assign(l.bones, Vec3::Zero());
  out_.angular_velocities.assign(l.bones, Vec3::Zero());
  out_.contacts.assign(l.contacts, 0);
  for (int c = 0; c < l.channels; ++c) {
    const int i = l.y_phase() + 2 * l.channels + c;
    max_frequency_.push_back(std::max(0.0f, net_.y_mean[i] + 4.0f * net_.y_std[i]));
  }
  if (!(options_.phase_pull_halflife_s >= 0.0f) || !(options_.amplitude_smoothing_s >= 0.0f) ||
      !(options_.moving_amplitude_floor >= 0.0f)) {
    fail("mann: phase_pull_halflife_s {}, amplitude_smoothing_s {}, moving_amplitude_floor {}: expected >= 0",
         options_.phase_pull_halflife_s, options_.amplitude_smoothing_s, options_.moving_amplitude_floor);
  }
  Pose rest = out_;
  reset(rest);
}

void MannController::reset(const Pose& pose) {
  const MannLayout& l = net_.layout;
  if (pose.num_bones() != l.bones) fail("mann: a pose of {} bones for a net of {}", pose.num_bones(), l.bones);
  root_pos_ = Vec3(pose.positions[0].x(), 0.0f, pose.positions[0].z());
  root_rot_ = quat_yaw(yaw_of(pose.rotations[0] * Vec3::UnitZ()));
  root_vel_ = Vec3::Zero();
  sim_ = SimulationState{};
  sim_.position = root_pos_;
  sim_.rotation = root_rot_;
  // The pose in the root frame (FK of the local pose, root at the origin).
  std::vector<Vec3> wp(l.bones), wv(l.bones, Vec3::Zero());
  std::vector<Quat> wr(l.bones);
  std::vector<Vec3> local_pos = pose.positions;
  std::vector<Quat> local_rot = pose.rotations;
  local_pos[0] = Vec3::Zero();
  local_rot[0] = Quat::Identity();
  forward_kinematics(net_.skeleton_parents, local_pos.data(), local_rot.data(), wp.data(), wr.data());
  root_frame_pose(wp, wr, wv, pose_);
  history_.assign(kHistory, RootSample{root_pos_, root_rot_ * Vec3::UnitZ(), Vec3::Zero(), 0});
  phase_.assign(l.channels, 0.0f);
  frequency_.assign(l.channels, 0.0f);
  amplitude_.assign(l.channels, 0.0f);
  phase_history_.assign(kPhaseHistory, std::vector<float>(2 * l.channels, 0.0f));
  for (int k = 0; k < MannLayout::kPast; ++k) {
    predicted_.traj_pos[k] = Vec3::Zero();
    predicted_.traj_dir[k] = Vec3::UnitZ();
    predicted_.traj_vel[k] = Vec3::Zero();
  }
  clamped_ = 0;
  write_pose();
}

const Pose& MannController::step(const ControlInput& input) {
  prepare(input);
  net_.evaluate(x_.data(), g_.data(), y_.data(), &alpha_);
  return finish();
}

void MannController::step_together(Controller* const* controllers, const ControlInput* const* inputs, int n,
                                   const Pose** poses) {
  std::vector<MannController*> cs(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    cs[j] = dynamic_cast<MannController*>(controllers[j]);
    if (!cs[j] || &cs[j]->net_ != &net_) return Controller::step_together(controllers, inputs, n, poses);
  }
  std::vector<const float*> x(static_cast<size_t>(n)), g(static_cast<size_t>(n));
  std::vector<float*> y(static_cast<size_t>(n));
  std::vector<std::vector<float>*> alpha(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    cs[j]->prepare(*inputs[j]);
    x[j] = cs[j]->x_.data();
    g[j] = cs[j]->g_.data();
    y[j] = cs[j]->y_.data();
    alpha[j] = &cs[j]->alpha_;
  }
  net_.evaluate_batch(n, x.data(), g.data(), y.data(), alpha.data());
  for (int j = 0; j < n; ++j) poses[j] = &cs[j]->finish();
}

void MannController::prepare(const ControlInput& input) {
  const MannLayout& l = net_.layout;
  const float fps = net_.fps, dt = 1.0f / fps;
  const int C = l.channels;
  simulate(sim_, input, options_.simulation, dt);
  predict(sim_, input, options_.simulation, fps, offsets_, desired_pos_, desired_rot_);
  const Quat inv = root_rot_.conjugate();
  // Past and current trajectory from the history, in the current root frame.
  for (int k = 0; k < MannLayout::kPast; ++k) {
    const RootSample& s = history_[static_cast<size_t>(k * MannLayout::kTrajectoryStride)];
    in_.traj_pos[k] = inv * (s.position - root_pos_);
    in_.traj_dir[k] = inv * s.direction;
    in_.traj_vel[k] = inv * s.velocity;
    in_.traj_gait[k] = s.gait;
  }
  const int cur = MannLayout::kPast;
  in_.traj_pos[cur] = Vec3::Zero();
  in_.traj_dir[cur] = Vec3::UnitZ();
  in_.traj_vel[cur] = inv * root_vel_;
  // The class the training labels would give this motion (a strafe-style stick
  // straight ahead is forward motion; idle is always class 0).
  const int gait = control_gait_class_as_labelled(input);
  in_.traj_gait[cur] = gait;
  // Future: the network's last prediction blended toward the user's.
  for (int j = 1; j <= MannLayout::kPast; ++j) {
    const Vec3 p = inv * (desired_pos_[2 * j - 1] - root_pos_);
    const Vec3 d = inv * (desired_rot_[2 * j - 1] * Vec3::UnitZ());
    const Vec3 v = inv * ((desired_pos_[2 * j - 1] - desired_pos_[2 * j - 2]) * fps);
    const float a = 1.0f - std::pow(1.0f - static_cast<float>(j) / MannLayout::kPast, options_.trajectory_bias);
    const int k = cur + j;
    in_.traj_pos[k] = (1.0f - a) * predicted_.traj_pos[j - 1] + a * Vec3(p.x(), 0.0f, p.z());
    Vec3 dir = (1.0f - a) * predicted_.traj_dir[j - 1] + a * Vec3(d.x(), 0.0f, d.z());
    in_.traj_dir[k] = dir.norm() > 1e-6f ? dir.normalized() : Vec3::UnitZ();
    in_.traj_vel[k] = (1.0f - a) * predicted_.traj_vel[j - 1] + a * Vec3(v.x(), 0.0f, v.z());
    in_.traj_gait[k] = gait;
  }
  in_.pose = pose_;
  // Gating: past manifold from the history, the future extrapolated.
  in_.manifold.resize(static_cast<size_t>(l.g_size()));
  for (int k = 0; k < MannLayout::kSamples; ++k) {
    const int o = (k - MannLayout::kPast) * MannLayout::kPhaseStride;
    float* m = in_.manifold.data() + static_cast<size_t>(k) * 2 * C;
    if (o < 0) {
      const std::vector<float>& h = phase_history_[static_cast<size_t>(kPhaseHistory + o)];
      std::copy(h.begin(), h.end(), m);
    } else {
      extrapolate_manifold(phase_.data(), frequency_.data(), amplitude_.data(), C, o / fps, m);
    }
  }
  encode_mann_input(l, in_, x_.data(), g_.data());
  gait_ = gait;
  moving_ = input.gait != ControlGait::kIdle && input.stick.norm() >= 0.1f;
}

const Pose& MannController::finish() {
  const MannLayout& l = net_.layout;
  const float fps = net_.fps, dt = 1.0f / fps;
  const int C = l.channels;
  const int gait = gait_;
  for (int i = 0; i < l.y_size(); ++i) {
    const float lo = net_.y_mean[i] - options_.clamp_sigmas * net_.y_std[i];
    const float hi = net_.y_mean[i] + options_.clamp_sigmas * net_.y_std[i];
    if (!(y_[i] >= lo && y_[i] <= hi)) {  // also a NaN
      y_[i] = std::isnan(y_[i]) ? net_.y_mean[i] : std::clamp(y_[i], lo, hi);
      ++clamped_;
    }
  }
  decode_mann_output(l, y_.data(), predicted_);

  // History, then the root's motion to the next frame.
  history_.pop_front();
  history_.push_back(RootSample{root_pos_, root_rot_ * Vec3::UnitZ(), root_vel_, gait});
  std::vector<float> m(2 * C);
  extrapolate_manifold(phase_.data(), frequency_.data(), amplitude_.data(), C, 0.0f, m.data());
  phase_history_.pop_front();
  phase_history_.push_back(m);
  // The root moves by the predicted displacement and yaw; the simulation is kept near it.
  const RootMotion motion = root_motion_from_delta(root_rot_ * Vec3(predicted_.dx, 0.0f, predicted_.dz), predicted_.dyaw, fps);
  root_vel_ = motion.velocity;
  step_root(motion, options_.simulation, root_pos_, root_rot_, sim_);
  // The phase update (DESIGN.md "MANN at run time"): integrate the predicted
  // frequency, then pull toward the predicted angle along the shorter arc.
  // A half-life of 0 gives weight 1: the predicted angle as it is.
  const float pull = options_.phase_pull_halflife_s > 0.0f ? 1.0f - std::exp2(-dt / options_.phase_pull_halflife_s) : 1.0f;
  const float smooth = options_.amplitude_smoothing_s > 0.0f ? 1.0f - std::exp(-dt / options_.amplitude_smoothing_s) : 1.0f;
  const bool moving = moving_;
  for (int c = 0; c < C; ++c) {
    const float s = predicted_.manifold[2 * c], co = predicted_.manifold[2 * c + 1];
    const float f = std::clamp(predicted_.frequency[c], 0.0f, max_frequency_[c]);
    phase_[c] = mann_phase_update(phase_[c], std::atan2(s, co) / kTwoPiF, f, dt, pull);
    frequency_[c] = f;
    amplitude_[c] += smooth * (std::hypot(s, co) - amplitude_[c]);
    if (moving) {
      // A strafe class the data lacks falls back to the forward one of its speed.
      float reference = net_.gait_amplitude[static_cast<size_t>(gait) * C + c];
      if (reference == 0.0f) reference = net_.gait_amplitude[static_cast<size_t>(gait & ~1) * C + c];
      const float floor = options_.moving_amplitude_floor * reference;
      amplitude_[c] = std::max(amplitude_[c], floor);
    }
  }
  pose_ = predicted_.pose;
  write_pose();
  return out_;
}

void MannController::write_pose() {
  const MannLayout& l = net_.layout;
  out_.positions[0] = root_pos_;
  out_.rotations[0] = root_rot_;
  out_.velocities[0] = root_vel_;
  out_.angular_velocities[0] = Vec3(0.0f, predicted_.dyaw * net_.fps, 0.0f);
  // Root-frame rotations and positions back to parent-local ones.
  std::vector<Quat> r(l.bones, Quat::Identity());
  std::vector<Vec3> p(l.bones, Vec3::Zero()), v(l.bones, Vec3::Zero());
  for (int j = 1; j < l.bones; ++j) {
    r[j] = quat_from_6d(pose_.rotation[j - 1]);
    p[j] = pose_.position[j - 1];
    v[j] = pose_.velocity[j - 1];
  }
  for (int j = 1; j < l.bones; ++j) {
    const int q = net_.skeleton_parents[j];
    const Quat pinv = r[q].conjugate();
    out_.rotations[j] = (pinv * r[j]).normalized();
    out_.positions[j] = pinv * (p[j] - p[q]);
    out_.velocities[j] = pinv * (v[j] - v[q]);  // relative velocity in the parent frame (no rotational term)
    out_.angular_velocities[j] = Vec3::Zero();
  }
  for (int c = 0; c < l.contacts; ++c) {
    out_.contacts[c] = predicted_.contacts.size() > static_cast<size_t>(c) && predicted_.contacts[c] > 0.5f ? 1 : 0;
  }
}

}  // namespace trajaug
