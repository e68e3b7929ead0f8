#pragma once
// The motion-matching controller (paper §3.1; Clavet & Büttner; Holden's
// reference): a character simulation follows the control; every search interval
// (or at once on a sharp change of input, or at the end of a clip) the database
// is searched for the frame whose features best match the current pose and the
// predicted trajectory; a better frame starts playing through inertialization.
// The character's root moves by the playing clip's own root velocity (so feet
// stay planted); the simulation is clamped to stay near it (control/root_motion.h).

#include <memory>
#include <vector>

#include "control/character_sim.h"
#include "control/controller.h"
#include "control/feature_search.h"
#include "control/features.h"
#include "control/foot_lock.h"
#include "control/inertialization.h"
#include "control/root_motion.h"
#include "motion/database.h"

namespace trajaug {

class YamlMap;

struct MotionMatchingOptions {
  FeatureSchema features = FeatureSchema::defaults();
  SimulationOptions simulation;
  float search_interval_s = 0.1f;
  float inertialization_halflife_s = 0.1f;
  int ignore_range_end = 20;       // candidates keep this many frames before their range end
  int ignore_surrounding = 20;     // do not jump within this many frames of the playing one
  float transition_cost = 1.0f;    // a candidate must beat the current frame by this (bias to stay; see docs/AUGMENTATION.md)
  float force_velocity_change_mps2 = 50.0f;  // desired-velocity change rate that forces a search
  float force_rotation_change_rps = 50.0f;   // desired-facing change rate that forces a search
  // The simulation stays within simulation.clamp_distance_m of the character
  // (every controller's clamp) and within this angle of its facing (MM only).
  float clamp_angle_rad = 1.5707963f;
  // Planted feet stay put without IK: while a contact joint is on the ground
  // (under its Eq. (5) height threshold) in this frame and the last, the
  // character root's ground position is shifted by the mean of what those
  // joints slid beyond the playing clip's own foot motion (a transition's
  // blend otherwise drags planted feet). Only the root moves; every joint is
  // the animation's. Off by default: it moves the root off the clip's root
  // motion and motion matching then follows the stick worse (6 of 15 quick
  // runs failed the follow gate). docs/AUGMENTATION.md has the measurements.
  bool pin_planted_feet = false;
  FootLockOptions foot_lock;       // IK post-process of the output pose (section `foot_lock:`; on by default)

  // Section `motion_matching:` (keys as the fields; `features:` and
  // `simulation:` subsections). `clamp_distance_m` is still read here too, as
  // before it moved to `simulation:`; giving it in both places is an error.
  static MotionMatchingOptions from_yaml(const YamlMap& section, MotionMatchingOptions defaults);
};

// The shared, read-only part: database, features and search index. Build once,
// then run any number of controllers over it (one per thread).
struct MotionMatchingData {
  MotionMatchingData(const MotionDatabase& db, const MotionMatchingOptions& options);
  const MotionDatabase& db;
  MotionMatchingOptions options;
  FeatureMatrix features;
  std::unique_ptr<FeatureIndex> index;
  std::vector<int> range_of_frame;  // range index per frame
};

class MotionMatchingController : public Controller {
 public:
  explicit MotionMatchingController(const MotionMatchingData& data);

  // Starts on the database frame whose local pose is closest to `pose`, with the
  // character root at the pose's root.
  void reset(const Pose& pose) override;
  // Starts playing database frame `frame` with the character root at (position, rotation).
  void reset_to_frame(int frame, const Vec3& root_position, const Quat& root_rotation);
  const Pose& step(const ControlInput& input) override;
  // As step, but the search matches the given future root positions and
  // rotations (world, at the schema's trajectory offsets) instead of the
  // simulation's prediction: path following, and the test that a clip steered by
  // its own future stays on itself.
  const Pose& step_along(const ControlInput& input, const std::vector<Vec3>& future_positions,
                         const std::vector<Quat>& future_rotations);
  float fps() const override { return data_.db.fps; }

  int frame() const { return frame_; }
  const Pose& pose() const { return out_; }
  int transitions() const { return transitions_; }
  const SimulationState& simulation() const { return sim_; }
  // The pose of a database frame with the root taken from the database (for tests).
  Pose database_pose(int frame) const;

 private:
  void build_query(const ControlInput& input, const std::vector<Vec3>* future_pos, const std::vector<Quat>* future_rot);
  const Pose& advance(const ControlInput& input, const std::vector<Vec3>* future_pos, const std::vector<Quat>* future_rot);

  const MotionMatchingData& data_;
  SimulationState sim_;
  Pose pose_;  // the animation (source frames + inertialization): what transitions blend from
  Pose out_;   // pose_ with the foot-lock IK: what step returns
  Inertializer inertializer_;
  FootLocker foot_locker_;
  int frame_ = 0;
  float search_timer_ = 0.0f;
  int transitions_ = 0;
  Vec3 last_desired_vel_ = Vec3::Zero();
  Quat last_desired_rot_ = Quat::Identity();
  int last_gait_class_ = -1;
  std::vector<float> raw_query_, query_;
  std::vector<Vec3> traj_pos_;
  std::vector<Quat> traj_rot_;
  RootVelocityBlend root_blend_;
  // pin_planted_feet: world positions of the shown pose, of the playing clip's
  // frame and the one before it, and the contact joints' shown positions last frame.
  void pin_planted_feet();
  std::vector<Vec3> world_pos_, clip_now_, clip_before_, last_contacts_;
  std::vector<Quat> world_rot_, scratch_rot_;
  std::vector<Vec3> scratch_vel_, scratch_angvel_;
  bool have_last_contacts_ = false;
};

}  // namespace trajaug
