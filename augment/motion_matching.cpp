#include "augment/motion_matching.h"

#include <cmath>

#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {

MotionMatchingOptions MotionMatchingOptions::from_yaml(const YamlMap& m, MotionMatchingOptions d) {
  m.expect_keys({"features", "simulation", "search_interval_s", "inertialization_halflife_s", "ignore_range_end",
                 "ignore_surrounding", "transition_cost", "force_velocity_change_mps2", "force_rotation_change_rps",
                 "clamp_distance_m", "clamp_angle_rad", "pin_planted_feet", "foot_lock"});
  d.foot_lock = FootLockOptions::from_yaml(m.map("foot_lock"), d.foot_lock);
  if (m.has("features")) d.features = FeatureSchema::from_yaml(m.map("features"));
  d.simulation = SimulationOptions::from_yaml(m.map("simulation"), d.simulation);
  if (m.has("clamp_distance_m") && m.map("simulation").has("clamp_distance_m")) {
    fail("{}: clamp_distance_m is given both here and in simulation:; keep the one in simulation:",
         m.where("clamp_distance_m"));
  }
  auto f = [&](const char* key, float def, double lo, double hi) { return static_cast<float>(m.number(key, def, lo, hi)); };
  d.search_interval_s = f("search_interval_s", d.search_interval_s, 0.0, 10.0);
  d.inertialization_halflife_s = f("inertialization_halflife_s", d.inertialization_halflife_s, 0.001, 5.0);
  d.ignore_range_end = m.integer("ignore_range_end", d.ignore_range_end, 0, 10000);
  d.ignore_surrounding = m.integer("ignore_surrounding", d.ignore_surrounding, 0, 10000);
  d.transition_cost = f("transition_cost", d.transition_cost, 0.0, 1e6);
  d.force_velocity_change_mps2 = f("force_velocity_change_mps2", d.force_velocity_change_mps2, 0.0, 1e6);
  d.force_rotation_change_rps = f("force_rotation_change_rps", d.force_rotation_change_rps, 0.0, 1e6);
  d.simulation.clamp_distance_m = f("clamp_distance_m", d.simulation.clamp_distance_m, 0.0, 100.0);
  d.clamp_angle_rad = f("clamp_angle_rad", d.clamp_angle_rad, 0.0, 3.1415927);
  d.pin_planted_feet = m.boolean("pin_planted_feet", d.pin_planted_feet);
  return d;
}

MotionMatchingData::MotionMatchingData(const MotionDatabase& database, const MotionMatchingOptions& o)
    : db(database), options(o), features(build_features(database, o.features)) {
  index = std::make_unique<FeatureIndex>(features, search_candidates(database, o.ignore_range_end));
  range_of_frame.resize(db.num_frames);
  for (size_t r = 0; r < db.ranges.size(); ++r) {
    for (int f = db.ranges[r].start; f < db.ranges[r].stop; ++f) range_of_frame[f] = static_cast<int>(r);
  }
}

MotionMatchingController::MotionMatchingController(const MotionMatchingData& data)
    : data_(data), inertializer_(data.db.num_bones), foot_locker_(data.db.skeleton, data.db.contact_bones) {
  const int nb = data_.db.num_bones;
  pose_.positions.resize(nb);
  pose_.rotations.resize(nb);
  pose_.velocities.resize(nb);
  pose_.angular_velocities.resize(nb);
  pose_.contacts.resize(data_.db.num_contacts());
  raw_query_.resize(data_.features.dims);
  query_.resize(data_.features.dims);
  for (auto* v : {&world_pos_, &clip_now_, &clip_before_, &scratch_vel_, &scratch_angvel_}) v->resize(nb);
  world_rot_.resize(nb);
  scratch_rot_.resize(nb);
  last_contacts_.resize(data_.db.skeleton.roles.contacts.size());
  reset_to_frame(data_.index->candidates().front(), Vec3::Zero(), Quat::Identity());
}

Pose MotionMatchingController::database_pose(int frame) const {
  const MotionDatabase& db = data_.db;
  Pose p;
  const size_t i = db.index(frame, 0);
  p.positions.assign(db.bone_positions.begin() + i, db.bone_positions.begin() + i + db.num_bones);
  p.rotations.assign(db.bone_rotations.begin() + i, db.bone_rotations.begin() + i + db.num_bones);
  p.velocities.assign(db.bone_velocities.begin() + i, db.bone_velocities.begin() + i + db.num_bones);
  p.angular_velocities.assign(db.bone_angular_velocities.begin() + i,
                              db.bone_angular_velocities.begin() + i + db.num_bones);
  for (int c = 0; c < db.num_contacts(); ++c) p.contacts.push_back(db.contact(frame, c) ? 1 : 0);
  return p;
}

void MotionMatchingController::reset_to_frame(int frame, const Vec3& root_position, const Quat& root_rotation) {
  const MotionDatabase& db = data_.db;
  if (frame < 0 || frame >= db.num_frames) fail("motion matching: reset frame {} outside the {} frames", frame, db.num_frames);
  frame_ = frame;
  pose_ = database_pose(frame);
  const Quat db_root = db.bone_rotations[db.index(frame, 0)];
  pose_.positions[0] = Vec3(root_position.x(), 0.0f, root_position.z());
  pose_.rotations[0] = quat_yaw(yaw_of(root_rotation * Vec3::UnitZ()));
  pose_.velocities[0] = pose_.rotations[0] * (db_root.conjugate() * db.bone_velocities[db.index(frame, 0)]);
  pose_.angular_velocities[0] = pose_.rotations[0] * (db_root.conjugate() * db.bone_angular_velocities[db.index(frame, 0)]);
  sim_ = SimulationState{};
  sim_.position = pose_.positions[0];
  sim_.rotation = pose_.rotations[0];
  sim_.velocity = pose_.velocities[0];
  inertializer_.clear();
  root_blend_.clear();
  search_timer_ = 0.0f;
  last_desired_vel_ = Vec3::Zero();
  last_desired_rot_ = sim_.rotation;
  last_gait_class_ = -1;
  transitions_ = 0;
  foot_locker_.reset();
  have_last_contacts_ = false;
  out_ = pose_;
}

void MotionMatchingController::reset(const Pose& pose) {
  const MotionDatabase& db = data_.db;
  if (pose.num_bones() != db.num_bones) fail("motion matching: reset pose has {} bones, the database {}", pose.num_bones(), db.num_bones);
  // The candidate whose local pose (bones 1..) is closest.
  int best = data_.index->candidates().front();
  float best_d = std::numeric_limits<float>::infinity();
  for (uint32_t f : data_.index->candidates()) {
    float d = 0.0f;
    for (int b = 1; b < db.num_bones; ++b) {
      d += (db.bone_positions[db.index(f, b)] - pose.positions[b]).squaredNorm();
      d += db.bone_rotations[db.index(f, b)].angularDistance(pose.rotations[b]) * 0.1f;
    }
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(f);
    }
  }
  reset_to_frame(best, pose.positions[0], pose.rotations[0]);
}

void MotionMatchingController::build_query(const ControlInput& input, const std::vector<Vec3>* future_pos,
                                           const std::vector<Quat>* future_rot) {
  const FeatureMatrix& F = data_.features;
  const FeatureSchema& S = F.schema;
  // Pose blocks from the playing frame; trajectory blocks from the prediction in
  // the character's frame; gait from the control.
  std::copy(F.row(frame_), F.row(frame_) + F.dims, query_.begin());
  if (future_pos && future_rot) {
    if (future_pos->size() != S.trajectory_offsets.size() || future_rot->size() != S.trajectory_offsets.size()) {
      fail("motion matching: {} future samples given, the schema has {}", future_pos->size(), S.trajectory_offsets.size());
    }
    traj_pos_ = *future_pos;
    traj_rot_ = *future_rot;
  } else {
    predict(sim_, input, data_.options.simulation, data_.db.fps, S.trajectory_offsets, traj_pos_, traj_rot_);
  }
  const Vec3 root = pose_.positions[0];
  const Quat inv = pose_.rotations[0].conjugate();
  auto put = [&](int col, float raw) { query_[col] = (raw - F.offset[col]) / F.scale[col]; };
  const int tp = S.column(FeatureBlock::kTrajectoryPositions);
  const int td = S.column(FeatureBlock::kTrajectoryDirections);
  for (size_t k = 0; k < traj_pos_.size(); ++k) {
    if (tp >= 0) {
      const Vec3 x = inv * (traj_pos_[k] - root);
      put(tp + 2 * static_cast<int>(k), x.x());
      put(tp + 2 * static_cast<int>(k) + 1, x.z());
    }
    if (td >= 0) {
      const Vec3 x = inv * (traj_rot_[k] * Vec3::UnitZ());
      put(td + 2 * static_cast<int>(k), x.x());
      put(td + 2 * static_cast<int>(k) + 1, x.z());
    }
  }
  const int g = S.column(FeatureBlock::kGait);
  if (g >= 0) {
    for (int c = 0; c < kNumControlClasses; ++c) put(g + c, c == input.gait_class() ? 1.0f : 0.0f);
  }
}

const Pose& MotionMatchingController::step(const ControlInput& input) { return advance(input, nullptr, nullptr); }

const Pose& MotionMatchingController::step_along(const ControlInput& input, const std::vector<Vec3>& future_positions,
                                                 const std::vector<Quat>& future_rotations) {
  return advance(input, &future_positions, &future_rotations);
}

const Pose& MotionMatchingController::advance(const ControlInput& input, const std::vector<Vec3>* future_pos,
                                              const std::vector<Quat>* future_rot) {
  const MotionDatabase& db = data_.db;
  const MotionMatchingOptions& o = data_.options;
  const float dt = 1.0f / db.fps;

  // 1. Simulation, and whether the input changed sharply.
  const Vec3 want_vel = desired_velocity(input, sim_.rotation, o.simulation);
  const Quat want_rot = desired_rotation(input, want_vel, sim_.rotation);
  const bool force = (want_vel - last_desired_vel_).norm() / dt > o.force_velocity_change_mps2 ||
                     want_rot.angularDistance(last_desired_rot_) / dt > o.force_rotation_change_rps ||
                     (last_gait_class_ >= 0 && input.gait_class() != last_gait_class_);
  last_desired_vel_ = want_vel;
  last_desired_rot_ = want_rot;
  last_gait_class_ = input.gait_class();
  simulate(sim_, input, o.simulation, dt);

  // 2. Search, now and then.
  const ClipRange& range = db.ranges[data_.range_of_frame[frame_]];
  const bool at_end = frame_ + 1 >= range.stop;
  search_timer_ -= dt;
  int next = at_end ? frame_ : frame_ + 1;
  bool jump = false;
  if (force || at_end || search_timer_ <= 0.0f) {
    build_query(input, future_pos, future_rot);
    // Staying and jumping are compared alike: the query is built from the playing
    // frame, so staying costs the playing frame's own distance (its trajectory
    // mismatch alone), and either way the successor of the matched frame plays.
    const bool playable = frame_ < range.stop - o.ignore_range_end && !at_end;
    const float current = playable ? data_.index->cost(query_.data(), frame_) : std::numeric_limits<float>::infinity();
    // Warm start: only a candidate that beats staying by the transition cost matters.
    const SearchResult best = data_.index->search(query_.data(), frame_ - o.ignore_surrounding,
                                                  frame_ + o.ignore_surrounding, current - o.transition_cost);
    if (best.frame >= 0 && best.cost + o.transition_cost < current) {
      next = std::min(best.frame + 1, db.ranges[data_.range_of_frame[best.frame]].stop - 1);
      jump = true;
    }
    search_timer_ = o.search_interval_s;
  }

  // 3. Play `next`: inertialize a jump, move the root by the clip's own velocity.
  const int nb = db.num_bones;
  const size_t i = db.index(next, 0);
  const Quat db_root_inv = db.bone_rotations[i].conjugate();
  const Vec3 root_vel = pose_.rotations[0] * (db_root_inv * db.bone_velocities[i]);
  const Vec3 root_angvel = pose_.rotations[0] * (db_root_inv * db.bone_angular_velocities[i]);
  if (jump) {
    inertializer_.transition(pose_.positions.data(), pose_.rotations.data(), pose_.velocities.data(),
                             pose_.angular_velocities.data(), &db.bone_positions[i], &db.bone_rotations[i],
                             &db.bone_velocities[i], &db.bone_angular_velocities[i], 1, nb);
    root_blend_.transition(pose_.velocities[0], root_vel, pose_.angular_velocities[0], root_angvel);
    ++transitions_;
  }
  frame_ = next;
  inertializer_.update(&db.bone_positions[i], &db.bone_rotations[i], &db.bone_velocities[i],
                       &db.bone_angular_velocities[i], o.inertialization_halflife_s, dt, 1, nb, pose_.positions.data(),
                       pose_.rotations.data(), pose_.velocities.data(), pose_.angular_velocities.data());
  // 4. The root moves by the clip's velocity; the simulation is kept near it.
  const RootMotion motion = root_blend_.step(root_vel, root_angvel, o.inertialization_halflife_s, dt);
  pose_.velocities[0] = motion.velocity;
  pose_.angular_velocities[0] = motion.angular_velocity;
  step_root(motion, o.simulation, pose_.positions[0], pose_.rotations[0], sim_);
  clamp_simulation_rotation(sim_, pose_.rotations[0], o.clamp_angle_rad);
  if (o.pin_planted_feet) pin_planted_feet();
  for (int c = 0; c < db.num_contacts(); ++c) pose_.contacts[c] = db.contact(frame_, c) ? 1 : 0;
  out_ = pose_;
  foot_locker_.apply(out_, o.foot_lock, dt);
  return out_;
}

void MotionMatchingController::pin_planted_feet() {
  const MotionDatabase& db = data_.db;
  const std::vector<ContactJoint>& joints = db.skeleton.roles.contacts;
  if (joints.empty()) return;
  forward_kinematics(db.skeleton.parents, pose_.positions.data(), pose_.rotations.data(), world_pos_.data(),
                     world_rot_.data());
  const ClipRange& range = db.ranges[data_.range_of_frame[frame_]];
  if (have_last_contacts_ && frame_ > range.start) {
    // The clip's own motion of each joint from frame_ - 1 to frame_, turned from
    // the database's ground frame into the character's (yaw of the root).
    database_world(db, frame_, clip_now_.data(), scratch_rot_.data(), scratch_vel_.data(), scratch_angvel_.data());
    const Quat to_character = pose_.rotations[0] * scratch_rot_[0].conjugate();
    database_world(db, frame_ - 1, clip_before_.data(), scratch_rot_.data(), scratch_vel_.data(), scratch_angvel_.data());
    Vec3 slide = Vec3::Zero();
    int planted = 0;
    for (size_t c = 0; c < joints.size(); ++c) {
      const int j = joints[c].joint;
      const float h = joints[c].height_threshold_m;
      if (world_pos_[j].y() >= h || last_contacts_[c].y() >= h) continue;
      const Vec3 shown = world_pos_[j] - last_contacts_[c];
      const Vec3 own = to_character * (clip_now_[j] - clip_before_[j]);
      slide += shown - own;
      ++planted;
    }
    if (planted > 0) {
      slide /= static_cast<float>(planted);
      const Vec3 shift(-slide.x(), 0.0f, -slide.z());
      pose_.positions[0] += shift;
      for (Vec3& p : world_pos_) p += shift;
      step_root(RootMotion{}, data_.options.simulation, pose_.positions[0], pose_.rotations[0], sim_);  // re-clamp
    }
  }
  for (size_t c = 0; c < joints.size(); ++c) last_contacts_[c] = world_pos_[joints[c].joint];
  have_last_contacts_ = true;
}

}  // namespace trajaug
