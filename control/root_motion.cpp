#include "control/root_motion.h"

#include "control/spring.h"

namespace trajaug {

void RootVelocityBlend::clear() {
  velocity_offset = velocity_offset_rate = angular_offset = angular_offset_rate = Vec3::Zero();
}

void RootVelocityBlend::transition(const Vec3& shown_velocity, const Vec3& source_velocity,
                                   const Vec3& shown_angular_velocity, const Vec3& source_angular_velocity) {
  velocity_offset = shown_velocity - source_velocity;
  velocity_offset_rate = Vec3::Zero();
  if (angular) {
    angular_offset = shown_angular_velocity - source_angular_velocity;
    angular_offset_rate = Vec3::Zero();
  }
}

RootMotion RootVelocityBlend::step(const Vec3& source_velocity, const Vec3& source_angular_velocity, float halflife_s,
                                   float dt) {
  spring_decay(velocity_offset, velocity_offset_rate, halflife_s, dt);
  RootMotion m;
  m.velocity = source_velocity + velocity_offset;
  m.velocity.y() = 0.0f;
  if (angular) {
    spring_decay(angular_offset, angular_offset_rate, halflife_s, dt);
    m.angular_velocity = source_angular_velocity + angular_offset;
  } else {
    m.angular_velocity = source_angular_velocity;
  }
  m.angular_velocity.x() = m.angular_velocity.z() = 0.0f;  // the root turns about +Y only
  m.displacement = m.velocity * dt;
  m.turn = quat_from_scaled_angle_axis(m.angular_velocity * dt);
  return m;
}

RootMotion root_motion_from_delta(const Vec3& displacement, float yaw_rad, float fps) {
  RootMotion m;
  m.displacement = displacement;
  m.turn = quat_yaw(yaw_rad);
  m.velocity = displacement * fps;
  m.angular_velocity = Vec3(0.0f, yaw_rad * fps, 0.0f);
  return m;
}

void step_root(const RootMotion& motion, const SimulationOptions& options, Vec3& position, Quat& rotation,
               SimulationState& simulation) {
  position += motion.displacement;
  rotation = (motion.turn * rotation).normalized();
  Vec3 d = simulation.position - position;
  d.y() = 0.0f;
  if (d.norm() > options.clamp_distance_m) simulation.position = position + d.normalized() * options.clamp_distance_m;
}

void clamp_simulation_rotation(SimulationState& simulation, const Quat& root_rotation, float max_angle_rad) {
  const float angle = simulation.rotation.angularDistance(root_rotation);
  if (angle > max_angle_rad)
    simulation.rotation = quat_slerp(root_rotation, simulation.rotation, max_angle_rad / angle);
}

}  // namespace trajaug
