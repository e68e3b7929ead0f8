#pragma once
// The run-time controller interface (DESIGN.md): reset to a pose, then step with
// one control input per frame at the controller's rate and get the full pose.
// Motion matching, MANN and LMM implement it; augmentation and evaluation only
// talk to this interface.

#include <cstdint>
#include <vector>

#include "control/control_input.h"
#include "motion/math.h"

namespace trajaug {

// A full pose of the database skeleton: bone 0 is the character root (world),
// the others local to their parents. Velocities in the same frames (m/s, rad/s).
struct Pose {
  std::vector<Vec3> positions;
  std::vector<Quat> rotations;
  std::vector<Vec3> velocities;
  std::vector<Vec3> angular_velocities;
  std::vector<uint8_t> contacts;  // one per database contact bone

  int num_bones() const { return static_cast<int>(positions.size()); }
  Vec3 root_position() const { return positions[0]; }
  Vec3 facing() const { return rotations[0] * Vec3::UnitZ(); }
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual void reset(const Pose& pose) = 0;
  virtual const Pose& step(const ControlInput& input) = 0;
  virtual float fps() const = 0;
  // Steps n controllers, `controllers[j]` with `inputs[j]`, and points
  // `poses[j]` at each one's new pose (valid until its next step). Called on
  // one of them; the result is that of stepping each alone. The default does
  // exactly that; a controller whose model costs more to read than to use
  // (MannController) steps those sharing its model in one pass.
  virtual void step_together(Controller* const* controllers, const ControlInput* const* inputs, int n,
                             const Pose** poses) {
    for (int j = 0; j < n; ++j) poses[j] = &controllers[j]->step(*inputs[j]);
  }
};

}  // namespace trajaug
