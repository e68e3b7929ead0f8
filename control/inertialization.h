#pragma once
// Inertialization (Bollo; Holden's "dead blending" variant): at a transition the
// difference between the pose being shown and the new source pose becomes an
// offset (position and velocity per bone) that decays to zero with a critically
// damped spring (half-life ~0.1 s). Nothing pops, and the new clip plays at once.

#include <vector>

#include "motion/math.h"

namespace trajaug {

class Inertializer {
 public:
  explicit Inertializer(int bones = 0) { resize(bones); }
  void resize(int bones);
  void clear();  // zero offsets

  // Transition from the shown pose (src, including current offsets) to dst.
  void transition(const Vec3* src_pos, const Quat* src_rot, const Vec3* src_vel, const Vec3* src_angvel,
                  const Vec3* dst_pos, const Quat* dst_rot, const Vec3* dst_vel, const Vec3* dst_angvel, int first_bone,
                  int bones);
  // Decays the offsets by dt and writes source + offset into out.
  void update(const Vec3* pos, const Quat* rot, const Vec3* vel, const Vec3* angvel, float halflife_s, float dt,
              int first_bone, int bones, Vec3* out_pos, Quat* out_rot, Vec3* out_vel, Vec3* out_angvel);

 private:
  std::vector<Vec3> pos_off_, vel_off_, rot_off_, angvel_off_;  // rotation offsets as scaled angle-axis
};

}  // namespace trajaug
