#pragma once
// The run-time phase-based MANN controller (Controller interface), on the flat
// Eigen net (models/mann.h). Every frame it builds the input from the
// character's own past trajectory (kept in a history), the desired future
// trajectory of the character simulation blended with the network's own
// previous prediction (as PFNN/MANN controllers do: the far samples follow
// the user, the near ones the motion), the gait, the current pose and the
// phases; runs the network; integrates the predicted root motion; and feeds
// the predicted pose, phases and trajectory back in. No IK or other
// post-process: the paper measures foot skating without one.

#include <deque>
#include <vector>

#include "augment/character_sim.h"
#include "augment/controller.h"
#include "models/mann.h"

namespace trajaug {

struct MannControllerOptions {
  SimulationOptions simulation;
  // Future sample j of 6 takes (1 - (1 - j/6)^bias) of the user's trajectory.
  float trajectory_bias = 2.0f;
  // Outputs are clamped to the training data's mean +- this many std before
  // they are fed back: an autoregressive net that drifts off the data would
  // otherwise run away (an undertrained one reached NaN in ~3000 frames).
  float clamp_sigmas = 10.0f;
};

class MannController : public Controller {
 public:
  MannController(const MannNet& net, const MannControllerOptions& options);
  // Starts standing in `pose` (root world, bones local), phases at rest.
  void reset(const Pose& pose) override;
  const Pose& step(const ControlInput& input) override;
  float fps() const override { return net_.fps; }
  const std::vector<float>& gate() const { return alpha_; }
  // Output values clamped so far (0 for a net that stays on its data).
  long clamped() const { return clamped_; }

 private:
  struct RootSample {
    Vec3 position, direction, velocity;
    int gait = 0;
  };
  void write_pose();

  const MannNet& net_;
  MannControllerOptions options_;
  SimulationState sim_;
  Vec3 root_pos_ = Vec3::Zero(), root_vel_ = Vec3::Zero();
  Quat root_rot_ = Quat::Identity();
  std::deque<RootSample> history_;         // the last 60 frames, oldest first
  std::deque<std::vector<float>> phase_history_;  // manifold [2C] of the last 12 frames
  std::vector<float> phase_, frequency_, amplitude_;
  MannPose pose_;
  MannOutputState predicted_;  // the last output (future trajectory in the current root frame)
  MannInputState in_;
  std::vector<float> x_, g_, y_, alpha_;
  std::vector<int> offsets_;
  std::vector<Vec3> desired_pos_;
  std::vector<Quat> desired_rot_;
  Pose out_;
  long clamped_ = 0;
};

}  // namespace trajaug
