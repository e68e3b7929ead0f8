#include "control/inertialization.h"

#include "control/spring.h"

namespace trajaug {

void Inertializer::resize(int bones) {
  pos_off_.assign(bones, Vec3::Zero());
  vel_off_.assign(bones, Vec3::Zero());
  rot_off_.assign(bones, Vec3::Zero());
  angvel_off_.assign(bones, Vec3::Zero());
}

void Inertializer::clear() { resize(static_cast<int>(pos_off_.size())); }

void Inertializer::transition(const Vec3* src_pos, const Quat* src_rot, const Vec3* src_vel, const Vec3* src_angvel,
                              const Vec3* dst_pos, const Quat* dst_rot, const Vec3* dst_vel, const Vec3* dst_angvel,
                              int first_bone, int bones) {
  // src already includes the current offsets (it is what is on screen), so the
  // new offset is simply src - dst.
  for (int b = first_bone; b < bones; ++b) {
    pos_off_[b] = src_pos[b] - dst_pos[b];
    vel_off_[b] = src_vel[b] - dst_vel[b];
    rot_off_[b] = quat_to_scaled_angle_axis(quat_abs(src_rot[b] * dst_rot[b].conjugate()));
    angvel_off_[b] = src_angvel[b] - dst_angvel[b];
  }
}

void Inertializer::update(const Vec3* pos, const Quat* rot, const Vec3* vel, const Vec3* angvel, float halflife_s,
                          float dt, int first_bone, int bones, Vec3* out_pos, Quat* out_rot, Vec3* out_vel,
                          Vec3* out_angvel) {
  for (int b = first_bone; b < bones; ++b) {
    spring_decay(pos_off_[b], vel_off_[b], halflife_s, dt);
    spring_decay(rot_off_[b], angvel_off_[b], halflife_s, dt);
    out_pos[b] = pos[b] + pos_off_[b];
    out_vel[b] = vel[b] + vel_off_[b];
    out_rot[b] = (quat_from_scaled_angle_axis(rot_off_[b]) * rot[b]).normalized();
    out_angvel[b] = angvel[b] + angvel_off_[b];
  }
}

}  // namespace trajaug
