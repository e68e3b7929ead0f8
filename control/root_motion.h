#pragma once
// One frame of the character root, the step the run-time controllers share
// (motion matching, LMM, MANN). The root moves by the frame's root motion
// (the playing source's root velocities for MM and LMM, with a transition's
// jump in velocity blended out like the pose's; the predicted displacement and
// yaw for MANN), then the character simulation is pulled back to within
// SimulationOptions::clamp_distance_m of the root on the ground plane
// (synchronisation by clamping, as in Holden's reference), so the trajectory
// the controller is asked to follow starts where the character is.

#include "control/character_sim.h"
#include "motion/math.h"

namespace trajaug {

// The root's motion over one frame, world space.
struct RootMotion {
  Vec3 displacement = Vec3::Zero();      // m over the frame (no vertical part)
  Quat turn = Quat::Identity();          // a yaw; the new rotation is turn * rotation
  Vec3 velocity = Vec3::Zero();          // m/s, what the pose reports
  Vec3 angular_velocity = Vec3::Zero();  // rad/s, about +Y only
};

// Inertialization of the root's velocities (MM, LMM). At a transition the
// velocity shown minus the new source's becomes an offset that decays to zero
// with the pose's half-life (control/spring.h spring_decay), so the root keeps
// moving as it was and blends into the new clip.
struct RootVelocityBlend {
  // Whether the angular velocity is blended too: motion matching does; the LMM
  // controller blends the linear velocity only (its root turns at the
  // decompressed rate at once).
  bool angular = true;
  Vec3 velocity_offset = Vec3::Zero(), velocity_offset_rate = Vec3::Zero();
  Vec3 angular_offset = Vec3::Zero(), angular_offset_rate = Vec3::Zero();

  void clear();
  // The root velocities shown (source + offset of the last frame) and the new
  // source's, all world.
  void transition(const Vec3& shown_velocity, const Vec3& source_velocity, const Vec3& shown_angular_velocity,
                  const Vec3& source_angular_velocity);
  // Decays the offsets by dt and returns the frame's motion: velocity =
  // source + offset without its vertical part, angular velocity = source (+
  // offset) about +Y only, integrated over dt.
  RootMotion step(const Vec3& source_velocity, const Vec3& source_angular_velocity, float halflife_s, float dt);
};

// MANN: a predicted ground displacement (world, m) and yaw (rad) over one
// frame at `fps`.
RootMotion root_motion_from_delta(const Vec3& displacement, float yaw_rad, float fps);

// The shared step: position += motion.displacement, rotation = (motion.turn *
// rotation) normalised; then the simulation's position is clamped to within
// options.clamp_distance_m of the new root position on the ground plane (a
// clamped simulation takes the root's height; one within the distance is left
// as it is). The caller stores motion.velocity / angular_velocity in its pose.
// No allocation.
void step_root(const RootMotion& motion, const SimulationOptions& options, Vec3& position, Quat& rotation,
               SimulationState& simulation);

// Motion matching's second clamp: the simulation's facing is kept within
// max_angle_rad of the root's (slerp toward the root's rotation).
void clamp_simulation_rotation(SimulationState& simulation, const Quat& root_rotation, float max_angle_rad);

}  // namespace trajaug
