#include "models/lmm_controller.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "models/lmm_pose_layout.h"
#include "motion/error.h"

namespace trajaug {

void LmmNets::validate() const {
  const int state = features + latent;
  if (decompressor.inputs() != state) fail("lmm: the decompressor takes {} inputs, expected {}", decompressor.inputs(), state);
  if (stepper.inputs() != state || stepper.outputs() != state) fail("lmm: the stepper must map {} to {}", state, state);
  if (projector.inputs() != features || projector.outputs() != state) fail("lmm: the projector must map {} to {}", features, state);
  const int expect = LmmPoseLayout::from_bones(bones).size();
  if (decompressor.outputs() != expect) fail("lmm: the decompressor gives {} outputs, {} bones need {}", decompressor.outputs(), bones, expect);
  if (feature_offset.size() != static_cast<size_t>(features) || feature_scale.size() != static_cast<size_t>(features)) {
    fail("lmm: the feature normalisation has {} / {} values, expected {}", feature_offset.size(), feature_scale.size(), features);
  }
}

LmmNets load_lmm_nets(const std::string& dir) {
  LmmNets n;
  n.decompressor = read_nnet(dir + "/decompressor.bin");
  n.stepper = read_nnet(dir + "/stepper.bin");
  n.projector = read_nnet(dir + "/projector.bin");
  const std::string norm = dir + "/features_norm.txt";
  std::ifstream in(norm);
  if (!in) fail("{}: cannot open the feature normalisation", norm);
  std::string line;
  for (std::vector<float>* v : {&n.feature_offset, &n.feature_scale}) {
    if (!std::getline(in, line)) fail("{}: expected two lines (offsets, scales)", norm);
    std::istringstream ss(line);
    float x;
    while (ss >> x) v->push_back(x);
  }
  n.features = n.projector.inputs();
  n.latent = n.projector.outputs() - n.features;
  for (float s : n.feature_scale) {
    if (!(s > 0.0f) || !std::isfinite(s)) fail("{}: a feature scale is not positive", norm);
  }
  try {
    n.bones = LmmPoseLayout::from_size(n.decompressor.outputs()).num_bones;
    n.validate();
  } catch (const Error& e) {
    fail("{}: {}", dir, e.what());
  }
  return n;
}

LmmController::LmmController(const LmmNets& nets, const std::vector<int>& parents, const LmmOptions& options)
    : nets_(nets), parents_(parents), options_(options), inertializer_(nets.bones) {
  nets_.validate();
  if (static_cast<int>(parents_.size()) != nets_.bones) fail("lmm: {} skeleton bones for nets of {}", parents_.size(), nets_.bones);
  const int state = nets_.features + nets_.latent;
  state_.assign(state, 0.0f);
  projected_.assign(state, 0.0f);
  delta_.assign(state, 0.0f);
  query_.assign(nets_.features, 0.0f);
  decoded_.assign(nets_.decompressor.outputs(), 0.0f);
  for (Pose* p : {&anim_, &out_}) {
    p->positions.assign(nets_.bones, Vec3::Zero());
    p->rotations.assign(nets_.bones, Quat::Identity());
    p->velocities.assign(nets_.bones, Vec3::Zero());
    p->angular_velocities.assign(nets_.bones, Vec3::Zero());
    p->contacts.assign(2, 0);
  }
  Pose start = anim_;
  reset(start);
}

void LmmController::decompress(Pose& out) {
  nets_.decompressor.evaluate(state_.data(), decoded_.data(), scratch_);
  const LmmPoseLayout layout{nets_.bones, 2};  // checked by nets_.validate()
  const int nb = layout.moving_bones();
  const float* o = decoded_.data();
  const float* pos = o + layout.positions().offset;
  const float* rot = o + layout.rotations().offset;
  const float* vel = o + layout.velocities().offset;
  const float* ang = o + layout.angular_velocities().offset;
  const float* rvel = o + layout.root_velocity().offset;
  const float* rang = o + layout.root_angular_velocity().offset;
  const float* con = o + layout.contacts().offset;
  for (int b = 0; b < nb; ++b) {
    out.positions[b + 1] = Vec3(pos[3 * b], pos[3 * b + 1], pos[3 * b + 2]);
    // Two columns of the rotation matrix, stored row-major as a 3x2 block.
    Mat32 m;
    m << rot[6 * b + 0], rot[6 * b + 1], rot[6 * b + 2], rot[6 * b + 3], rot[6 * b + 4], rot[6 * b + 5];
    out.rotations[b + 1] = quat_from_6d(m);
    out.velocities[b + 1] = Vec3(vel[3 * b], vel[3 * b + 1], vel[3 * b + 2]);
    out.angular_velocities[b + 1] = Vec3(ang[3 * b], ang[3 * b + 1], ang[3 * b + 2]);
  }
  out.velocities[0] = Vec3(rvel[0], rvel[1], rvel[2]);  // local to the root, made world by the caller
  out.angular_velocities[0] = Vec3(rang[0], rang[1], rang[2]);
  out.contacts[0] = con[0] > 0.5f ? 1 : 0;
  out.contacts[1] = con[1] > 0.5f ? 1 : 0;
}

void LmmController::build_query(const ControlInput& input) {
  // Pose part (feet and hip) from the current features; trajectory from the
  // simulation's prediction in the character's frame.
  std::copy(state_.begin(), state_.begin() + 15, query_.begin());
  predict(sim_, input, options_.simulation, options_.fps, options_.trajectory_offsets, traj_pos_, traj_rot_);
  const Quat inv = out_.rotations[0].conjugate();
  const size_t t = traj_pos_.size();
  for (size_t k = 0; k < t; ++k) {
    const Vec3 p = inv * (traj_pos_[k] - out_.positions[0]);
    const Vec3 d = inv * (traj_rot_[k] * Vec3::UnitZ());
    const int cp = 15 + 2 * static_cast<int>(k), cd = 15 + 2 * static_cast<int>(t) + 2 * static_cast<int>(k);
    query_[cp] = (p.x() - nets_.feature_offset[cp]) / nets_.feature_scale[cp];
    query_[cp + 1] = (p.z() - nets_.feature_offset[cp + 1]) / nets_.feature_scale[cp + 1];
    query_[cd] = (d.x() - nets_.feature_offset[cd]) / nets_.feature_scale[cd];
    query_[cd + 1] = (d.z() - nets_.feature_offset[cd + 1]) / nets_.feature_scale[cd + 1];
  }
}

bool LmmController::state_in_range() const {
  const FlatNet& p = nets_.projector;  // its outputs are [features, latent]
  for (size_t i = 0; i < state_.size(); ++i) {
    const float d = std::abs(state_[i] - p.output_mean[i]);
    if (!(d <= options_.recovery_sigmas * p.output_std[i] + 1e-6f)) return false;  // also catches NaN
  }
  return true;
}

void LmmController::reset(const Pose& pose) {
  sim_ = SimulationState{};
  sim_.position = Vec3(pose.positions[0].x(), 0.0f, pose.positions[0].z());
  sim_.rotation = quat_yaw(yaw_of(pose.rotations[0] * Vec3::UnitZ()));
  anim_.positions[0] = out_.positions[0] = sim_.position;
  anim_.rotations[0] = out_.rotations[0] = sim_.rotation;
  // Project a standing query: zero trajectory, the feature means elsewhere.
  for (int c = 0; c < nets_.features; ++c) query_[c] = 0.0f;
  ControlInput idle;
  build_query(idle);
  for (int c = 0; c < 15; ++c) query_[c] = 0.0f;
  nets_.projector.evaluate(query_.data(), state_.data(), scratch_);
  decompress(anim_);
  inertializer_.clear();
  root_blend_.clear();
  search_timer_ = 0.0f;
  transitions_ = recoveries_ = 0;
  out_ = anim_;
}

const Pose& LmmController::step(const ControlInput& input) {
  const float dt = 1.0f / options_.fps;
  simulate(sim_, input, options_.simulation, dt);
  search_timer_ -= dt;
  bool jump = false;
  if (search_timer_ <= 0.0f) {
    build_query(input);
    nets_.projector.evaluate(query_.data(), projected_.data(), scratch_);
    float current = 0.0f, best = 0.0f;
    for (int c = 0; c < nets_.features; ++c) {
      current += (query_[c] - state_[c]) * (query_[c] - state_[c]);
      best += (query_[c] - projected_[c]) * (query_[c] - projected_[c]);
    }
    if (best + options_.transition_cost < current) {
      state_ = projected_;
      jump = true;
      ++transitions_;
    }
    search_timer_ = options_.search_interval_s;
  }
  if (!jump) {
    nets_.stepper.evaluate(state_.data(), delta_.data(), scratch_);
    for (size_t i = 0; i < state_.size(); ++i) state_[i] += delta_[i] * dt;
    if (!state_in_range()) {
      build_query(input);
      nets_.projector.evaluate(query_.data(), state_.data(), scratch_);
      jump = true;
      ++recoveries_;
      search_timer_ = options_.search_interval_s;
    }
  }
  Pose src = out_;
  decompress(anim_);
  const int nb = nets_.bones;
  const Vec3 root_vel = out_.rotations[0] * anim_.velocities[0];
  const Vec3 root_ang = out_.rotations[0] * anim_.angular_velocities[0];
  if (jump) {
    inertializer_.transition(src.positions.data(), src.rotations.data(), src.velocities.data(),
                             src.angular_velocities.data(), anim_.positions.data(), anim_.rotations.data(),
                             anim_.velocities.data(), anim_.angular_velocities.data(), 1, nb);
    root_blend_.transition(out_.velocities[0], root_vel, out_.angular_velocities[0], root_ang);
  }
  inertializer_.update(anim_.positions.data(), anim_.rotations.data(), anim_.velocities.data(),
                       anim_.angular_velocities.data(), options_.inertialization_halflife_s, dt, 1, nb,
                       out_.positions.data(), out_.rotations.data(), out_.velocities.data(),
                       out_.angular_velocities.data());
  // The root moves by the decompressed root velocity; the simulation is kept near it.
  const RootMotion motion = root_blend_.step(root_vel, root_ang, options_.inertialization_halflife_s, dt);
  out_.velocities[0] = motion.velocity;
  out_.angular_velocities[0] = motion.angular_velocity;
  step_root(motion, options_.simulation, out_.positions[0], out_.rotations[0], sim_);
  out_.contacts = anim_.contacts;
  return out_;
}

}  // namespace trajaug
