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

#include "control/character_sim.h"
#include "control/controller.h"
#include "models/mann.h"

namespace trajaug {

class YamlMap;

// The run-time options; the config's `mann_controller:` section (outside every
// training cache key: changing them re-evaluates, it never retrains).
struct MannControllerOptions {
  SimulationOptions simulation;
  // Future sample j of 6 takes (1 - (1 - j/6)^bias) of the user's trajectory.
  float trajectory_bias = 5.0f;
  // Outputs are clamped to the training data's mean +- this many std before
  // they are fed back: an autoregressive net that drifts off the data would
  // otherwise run away (an undertrained one reached NaN in ~3000 frames).
  float clamp_sigmas = 10.0f;
  // The phase of each channel integrates the predicted frequency every frame
  // (phi += f dt, f clamped to [0, the training data's mean + 4 std]) and then
  // moves toward the angle of the predicted manifold: the gap halves every
  // `phase_pull_halflife_s` (default 1/60 s: half-way per 60 Hz frame, the
  // blend DeepPhase's controllers use). Taking the predicted angle as it is
  // (0: the behaviour before issue 11) stalls at 60 Hz, where the true advance
  // (0.02-0.03 cycles per frame) is below the net's manifold error; a much
  // weaker pull lets phase and pose drift apart and the Original MANN diverged
  // on strafe and recorded-run (docs/DECISIONS.md has the measurements).
  float phase_pull_halflife_s = 1.0f / 60.0f;
  // The amplitude follows the predicted one through a low-pass with this time
  // constant (s).
  float amplitude_smoothing_s = 0.1f;
  // While the stick asks to move (a walk or run gait, |stick| >= 0.1) each
  // channel's amplitude is kept at least this fraction of the training data's
  // mean amplitude for the requested gait class (MannNet::gait_amplitude), so
  // it cannot settle at the idle level; 0 disables the floor.
  float moving_amplitude_floor = 0.8f;

  // Keys phase_pull_halflife_s, amplitude_smoothing_s, moving_amplitude_floor,
  // trajectory_bias, clamp_sigmas; `simulation` is not read here.
  static MannControllerOptions from_yaml(const YamlMap& section, MannControllerOptions defaults);
};

// One channel's run-time phase update (cycles): advance by frequency * dt,
// then move the fraction `pull` of the shorter arc toward `predicted`.
// Returns a phase in [0, 1).
float mann_phase_update(float phase, float predicted, float frequency_hz, float dt, float pull);

class MannController : public Controller {
 public:
  MannController(const MannNet& net, const MannControllerOptions& options);
  // Starts standing in `pose` (root world, bones local), phases at rest.
  void reset(const Pose& pose) override;
  const Pose& step(const ControlInput& input) override;
  // MANN controllers of one net step with one pass over its weights
  // (MannNet::evaluate_batch); the same poses as stepping each alone.
  void step_together(Controller* const* controllers, const ControlInput* const* inputs, int n,
                     const Pose** poses) override;
  float fps() const override { return net_.fps; }
  const std::vector<float>& gate() const { return alpha_; }
  // Output values clamped so far (0 for a net that stays on its data).
  long clamped() const { return clamped_; }
  // The run-time phase state per channel: phase in cycles [0, 1), frequency
  // (Hz) and amplitude, as fed to the gating network.
  const std::vector<float>& phases() const { return phase_; }
  const std::vector<float>& frequencies() const { return frequency_; }
  const std::vector<float>& amplitudes() const { return amplitude_; }

 private:
  struct RootSample {
    Vec3 position, direction, velocity;
    int gait = 0;
  };
  void write_pose();
  void prepare(const ControlInput& input);  // step() up to the net's input
  const Pose& finish();                     // step() after the net's output

  const MannNet& net_;
  MannControllerOptions options_;
  SimulationState sim_;
  Vec3 root_pos_ = Vec3::Zero(), root_vel_ = Vec3::Zero();
  Quat root_rot_ = Quat::Identity();
  std::deque<RootSample> history_;         // the last 60 frames, oldest first
  std::deque<std::vector<float>> phase_history_;  // manifold [2C] of the last 12 frames
  std::vector<float> phase_, frequency_, amplitude_;
  std::vector<float> max_frequency_;  // per channel, from the output statistics
  MannPose pose_;
  MannOutputState predicted_;  // the last output (future trajectory in the current root frame)
  MannInputState in_;
  std::vector<float> x_, g_, y_, alpha_;
  std::vector<int> offsets_;
  std::vector<Vec3> desired_pos_;
  std::vector<Quat> desired_rot_;
  Pose out_;
  long clamped_ = 0;
  int gait_ = 0;         // prepare()'s gait class, for finish()
  bool moving_ = false;  // prepare()'s "the stick asks to move"
};

}  // namespace trajaug
