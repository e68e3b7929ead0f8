#include "control/character_sim.h"

#include <cmath>

#include "control/spring.h"
#include "motion/yaml_config.h"

namespace trajaug {

SimulationOptions SimulationOptions::from_yaml(const YamlMap& m, SimulationOptions d) {
  m.expect_keys({"walk_forward_mps", "walk_side_mps", "walk_back_mps", "run_forward_mps", "run_side_mps", "run_back_mps",
                 "velocity_halflife_s", "rotation_halflife_s", "clamp_distance_m"});
  auto f = [&](const char* key, float def, double lo, double hi) { return static_cast<float>(m.number(key, def, lo, hi)); };
  d.walk_forward_mps = f("walk_forward_mps", d.walk_forward_mps, 0.0, 20.0);
  d.walk_side_mps = f("walk_side_mps", d.walk_side_mps, 0.0, 20.0);
  d.walk_back_mps = f("walk_back_mps", d.walk_back_mps, 0.0, 20.0);
  d.run_forward_mps = f("run_forward_mps", d.run_forward_mps, 0.0, 20.0);
  d.run_side_mps = f("run_side_mps", d.run_side_mps, 0.0, 20.0);
  d.run_back_mps = f("run_back_mps", d.run_back_mps, 0.0, 20.0);
  d.velocity_halflife_s = f("velocity_halflife_s", d.velocity_halflife_s, 0.01, 5.0);
  d.rotation_halflife_s = f("rotation_halflife_s", d.rotation_halflife_s, 0.01, 5.0);
  d.clamp_distance_m = f("clamp_distance_m", d.clamp_distance_m, 0.0, 100.0);
  return d;
}

Vec3 desired_velocity(const ControlInput& in, const Quat& facing, const SimulationOptions& o) {
  if (in.gait == ControlGait::kIdle) return Vec3::Zero();
  const bool run = in.gait == ControlGait::kRun;
  const float fwd = run ? o.run_forward_mps : o.walk_forward_mps;
  const float side = run ? o.run_side_mps : o.walk_side_mps;
  const float back = run ? o.run_back_mps : o.walk_back_mps;
  const Vec3 local = facing.conjugate() * in.stick;
  const Vec3 scaled(local.x() * side, 0.0f, local.z() > 0.0f ? local.z() * fwd : local.z() * back);
  Vec3 world = facing * scaled;
  world.y() = 0.0f;
  return world;
}

Quat desired_rotation(const ControlInput& in, const Vec3& desired_vel, const Quat& current) {
  if (in.style == ControlStyle::kStrafe) return quat_yaw(yaw_of(in.facing));
  if (desired_vel.norm() > 1e-5f) return quat_yaw(yaw_of(desired_vel));
  return current;
}

void simulate(SimulationState& s, const ControlInput& in, const SimulationOptions& o, float dt) {
  const Vec3 vel = desired_velocity(in, s.rotation, o);
  const Quat rot = desired_rotation(in, vel, s.rotation);
  spring_velocity(s.position, s.velocity, s.acceleration, vel, o.velocity_halflife_s, dt);
  spring_rotation(s.rotation, s.angular_velocity, rot, o.rotation_halflife_s, dt);
}

void predict(const SimulationState& s, const ControlInput& in, const SimulationOptions& o, float fps,
             const std::vector<int>& offsets, std::vector<Vec3>& positions, std::vector<Quat>& rotations) {
  positions.resize(offsets.size());
  rotations.resize(offsets.size());
  const Vec3 vel0 = desired_velocity(in, s.rotation, o);
  const Quat goal_rot = desired_rotation(in, vel0, s.rotation);
  // Rotations: exact spring evaluation at each horizon from the current state.
  for (size_t k = 0; k < offsets.size(); ++k) {
    Quat q = s.rotation;
    Vec3 w = s.angular_velocity;
    spring_rotation(q, w, goal_rot, o.rotation_halflife_s, offsets[k] / fps);
    rotations[k] = q;
  }
  // Positions: segment by segment, the goal velocity under the predicted facing.
  Vec3 p = s.position, v = s.velocity, a = s.acceleration;
  int prev = 0;
  for (size_t k = 0; k < offsets.size(); ++k) {
    const Vec3 goal = desired_velocity(in, rotations[k], o);
    spring_velocity(p, v, a, goal, o.velocity_halflife_s, (offsets[k] - prev) / fps);
    positions[k] = p;
    prev = offsets[k];
  }
}

}  // namespace trajaug
