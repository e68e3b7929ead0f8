#pragma once
// The character simulation of the motion-matching controller (DESIGN.md): from
// a stick and gait to a desired velocity and facing, followed by critically
// damped springs (half-life ~0.27 s); and the predicted trajectory at future
// frame offsets that the search asks the database to match. Forward gaits face
// their direction of travel; strafe gaits hold the control's facing.

#include <vector>

#include "control/control_input.h"
#include "motion/math.h"

namespace trajaug {

class YamlMap;

struct SimulationOptions {
  float walk_forward_mps = 1.75f, walk_side_mps = 1.5f, walk_back_mps = 1.25f;
  float run_forward_mps = 4.0f, run_side_mps = 3.0f, run_back_mps = 2.5f;
  float velocity_halflife_s = 0.27f;
  float rotation_halflife_s = 0.27f;
  // Every controller keeps the simulation within this distance of the
  // character's root on the ground plane (control/root_motion.h step_root).
  float clamp_distance_m = 0.15f;

  // Keys as the fields (the config's `motion_matching: simulation:`; every
  // controller steers with it).
  static SimulationOptions from_yaml(const YamlMap& section, SimulationOptions defaults);
};

struct SimulationState {
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Vec3 acceleration = Vec3::Zero();
  Quat rotation = Quat::Identity();
  Vec3 angular_velocity = Vec3::Zero();
};

// The world velocity a control asks for, given the character's current facing:
// the stick in the body frame scaled by forward/side/back speeds of the gait.
Vec3 desired_velocity(const ControlInput& input, const Quat& facing, const SimulationOptions& o);
// The facing a control asks for (strafe: hold input.facing; forward: the
// direction of travel, or keep `current` when standing).
Quat desired_rotation(const ControlInput& input, const Vec3& desired_vel, const Quat& current);

// One step of the springs toward the control.
void simulate(SimulationState& s, const ControlInput& input, const SimulationOptions& o, float dt);

// Positions and facings at `offsets` frames ahead (ascending), assuming the
// control stays as it is: the rotation spring is predicted first, then the
// velocity spring, segment by segment, with the desired velocity re-evaluated
// under each predicted facing.
void predict(const SimulationState& s, const ControlInput& input, const SimulationOptions& o, float fps,
             const std::vector<int>& offsets, std::vector<Vec3>& positions, std::vector<Quat>& rotations);

}  // namespace trajaug
