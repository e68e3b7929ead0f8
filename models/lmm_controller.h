#pragma once
// The run-time Learned Motion Matching controller (Holden et al. 2020) on flat
// Eigen networks: the projector at search time (a query -> the nearest
// features and latent), the stepper every frame (integrating d[features,
// latent]/dt), the decompressor to the full pose, inertialization at
// transitions, and the same character simulation as motion matching.

#include <string>
#include <vector>

#include "control/character_sim.h"
#include "control/controller.h"
#include "control/inertialization.h"
#include "control/root_motion.h"
#include "models/nnet.h"

namespace trajaug {

struct LmmNets {
  FlatNet decompressor, stepper, projector;
  std::vector<float> feature_offset, feature_scale;  // raw -> normalised query: (raw - offset) / scale
  int features = 27, latent = 32;
  int bones = 23;  // simulation bone included

  void validate() const;
};

// decompressor.bin, stepper.bin, projector.bin and features_norm.txt of a folder
// (the layout of shared/reference/holden-lmm).
LmmNets load_lmm_nets(const std::string& dir);

struct LmmOptions {
  SimulationOptions simulation;
  std::vector<int> trajectory_offsets = {20, 40, 60};
  float search_interval_s = 0.1f;
  float inertialization_halflife_s = 0.1f;
  float transition_cost = 0.0f;
  float fps = 60.0f;
  float recovery_sigmas = 20.0f;
};

class LmmController : public Controller {
 public:
  LmmController(const LmmNets& nets, const std::vector<int>& parents, const LmmOptions& options);
  void reset(const Pose& pose) override;  // root from the pose; the state from projecting a standing query
  const Pose& step(const ControlInput& input) override;
  float fps() const override { return options_.fps; }
  int transitions() const { return transitions_; }
  // Frames where the stepper had carried the state more than
  // `recovery_sigmas` standard deviations (the projector's output statistics,
  // i.e. the training data's) from the data, or to a non-finite value, and
  // the state was projected afresh instead (an undertrained stepper diverges).
  int recoveries() const { return recoveries_; }
  // The features' raw (denormalised) value of column c, for tests.
  float raw_feature(int c) const { return state_[c] * nets_.feature_scale[c] + nets_.feature_offset[c]; }

 private:
  void decompress(Pose& out);
  void build_query(const ControlInput& input);

  const LmmNets& nets_;
  std::vector<int> parents_;
  LmmOptions options_;
  SimulationState sim_;
  std::vector<float> state_, query_, projected_, delta_, decoded_;  // state = [features, latent]
  std::vector<Eigen::VectorXf> scratch_;
  Pose anim_, out_;
  Inertializer inertializer_;
  RootVelocityBlend root_blend_{/*angular=*/false};  // the reference blends the root's linear velocity only
  float search_timer_ = 0.0f;
  int transitions_ = 0, recoveries_ = 0;
  bool state_in_range() const;
  std::vector<Vec3> traj_pos_;
  std::vector<Quat> traj_rot_;
};

}  // namespace trajaug
