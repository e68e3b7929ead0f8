#pragma once
// Critically damped springs, solved exactly for any time step (so a prediction
// 20 frames ahead is one evaluation). Half-life: the time to halve the distance
// to the goal. Used by the character simulation and by inertialization.

#include <cmath>

#include "motion/math.h"

namespace trajaug {

inline float halflife_to_half_damping(float halflife_s) { return 2.0f * 0.69314718f / (halflife_s + 1e-5f); }

// Velocity x -> goal; also integrates the position it drives (the character
// simulation: x = velocity, a = its rate, pos += exact integral over dt).
inline void spring_velocity(Vec3& pos, Vec3& vel, Vec3& acc, const Vec3& goal_vel, float halflife_s, float dt) {
  const float y = halflife_to_half_damping(halflife_s);
  const Vec3 j0 = vel - goal_vel;
  const Vec3 j1 = acc + j0 * y;
  const float e = std::exp(-y * dt);
  pos = e * ((-j1 / (y * y)) + ((-j0 - j1 * dt) / y)) + (j1 / (y * y)) + j0 / y + goal_vel * dt + pos;
  vel = e * (j0 + j1 * dt) + goal_vel;
  acc = e * (acc - j1 * y * dt);
}

// Rotation q -> goal with angular velocity w (rad/s, world).
inline void spring_rotation(Quat& q, Vec3& w, const Quat& goal, float halflife_s, float dt) {
  const float y = halflife_to_half_damping(halflife_s);
  const Vec3 j0 = quat_to_scaled_angle_axis(quat_abs(q * goal.conjugate()));
  const Vec3 j1 = w + j0 * y;
  const float e = std::exp(-y * dt);
  q = (quat_from_scaled_angle_axis(e * (j0 + j1 * dt)) * goal).normalized();
  w = e * (w - j1 * y * dt);
}

// An offset x with rate v decaying to zero (inertialization).
template <typename T>
inline void spring_decay(T& x, T& v, float halflife_s, float dt) {
  const float y = halflife_to_half_damping(halflife_s);
  const T j1 = v + x * y;
  const float e = std::exp(-y * dt);
  x = e * (x + j1 * dt);
  v = e * (v - j1 * y * dt);
}

}  // namespace trajaug
