#pragma once
// Steering a controller with a test set and scoring what it does (`trajaug
// eval`): the controller starts from a fixed pose, takes one control input per
// frame, and every produced pose is recorded (full pose, world joints, root
// path). The score is the paper's foot skating (Eq. 5) over the whole run and
// responsiveness (Eq. 6) over the set's marked turns.

#include <memory>
#include <string>
#include <vector>

#include "augment/motion_matching.h"
#include "control/controller.h"
#include "models/mann_controller.h"
#include "eval/follow.h"
#include "eval/foot_skating.h"
#include "eval/responsiveness.h"
#include "eval/test_sets.h"
#include "motion/database.h"

namespace trajaug {

struct ControllerRecording {
  float fps = 60.0f;
  int frames = 0, bones = 0;
  std::vector<Vec3> local_positions;  // [frame * bones + bone], as the controller gave them (bone 0 world)
  std::vector<Quat> local_rotations;
  std::vector<Vec3> world_positions;  // forward kinematics of the above
  std::vector<uint8_t> contacts;      // [frame * contacts + c], the controller's own contact flags
  int num_contacts = 0;

  Vec3 root(int f) const { return local_positions[static_cast<size_t>(f) * bones]; }
  std::vector<Vec3> root_path() const;
};

// The fixed start pose of every evaluation: the first frame of the
// database's first standing range (idle gait) — or frame 0 when none stands —
// with its root moved to the origin facing +Z, zero velocities and both feet
// in contact. Controllers trained on different datasets of one source start
// from the same pose when given that source.
Pose evaluation_start_pose(const MotionDatabase& db);
// The frame that pose is taken from.
int evaluation_start_frame(const MotionDatabase& db);

// A controller of one kind and what it runs on:
//  * "mm"   motion matching searching `search_db` (held by reference);
//  * "mann" the MANN of `model_dir`/mann.bin;
//  * "lmm"  the LMM nets of `model_dir` on `skeleton_db`'s hierarchy.
// Every kind uses `mm.simulation`, so all steer with the same speeds; `mann`
// gives the MANN's run-time options (its `simulation` is replaced by mm's). Throws
// Error for an unknown kind or an unreadable model.
class EvalController {
 public:
  // `instances` controllers on one loaded model (each with its own state), to
  // run several test sets together (run_controllers).
  EvalController(const std::string& kind, const std::string& model_dir, const MotionDatabase& skeleton_db,
                 const MotionDatabase& search_db, const MotionMatchingOptions& mm,
                 const MannControllerOptions& mann = MannControllerOptions{}, int instances = 1);
  ~EvalController();
  EvalController(const EvalController&) = delete;
  EvalController& operator=(const EvalController&) = delete;
  Controller& get(int i = 0) { return *controllers_.at(static_cast<size_t>(i)); }
  int instances() const { return static_cast<int>(controllers_.size()); }

 private:
  struct Model;
  std::unique_ptr<Model> model_;
  std::vector<std::unique_ptr<Controller>> controllers_;
};

// Steers `controller` (reset to `start`) with every input of `set`. Throws
// Error naming the set, the frame and the bone when a pose is not finite or has
// the wrong number of bones, and when the controller's rate differs from the
// set's.
ControllerRecording run_controller(Controller& controller, const Skeleton& skeleton, const Pose& start,
                                   const TestSet& set);

// run_controller for several sets at once, `controllers[j]` steered by
// `sets[j]` (distinct controllers, usually one EvalController's instances),
// frame by frame in lockstep through Controller::step_together, so MANN
// controllers of one net read its weights once per frame for all sets. Each
// result is what run_controller gives for that pair, or the message of the
// Error it would throw (`error` non-empty; the other sets go on). Throws
// Error when the counts differ or one controller is given for two sets.
struct ControllerRunResult {
  ControllerRecording recording;
  std::string error;
};
std::vector<ControllerRunResult> run_controllers(const std::vector<Controller*>& controllers, const Skeleton& skeleton,
                                                 const Pose& start, const std::vector<const TestSet*>& sets);

struct ControllerScore {
  std::string test_set;
  FootSkating foot_skating;      // Eq. (5)
  Responsiveness responsiveness;  // Eq. (6)
  double travelled_m = 0.0;      // ground-plane length of the root path (= follow.travelled_m)
  int frames = 0;
  FollowScore follow;            // the gate: FS and R compare only runs that follow (eval/follow.h)
};

// `reference` is the simulation's path for `set` and the envelope of the data
// the controller was trained on (follow_reference).
ControllerScore score_run(const ControllerRecording& run, const Skeleton& skeleton, const TestSet& set,
                          const FollowReference& reference, const ResponsivenessOptions& options = {});

// The follow reference of a run of `set` from `start` by a controller whose
// data is `training_db`, steered with `simulation`'s speeds.
FollowReference follow_reference(const TestSet& set, const SimulationOptions& simulation, const Pose& start,
                                 const MotionDatabase& training_db, const FollowOptions& options = {});

// The run as a one-range database of `like`'s skeleton (for BVH export):
// velocities by finite differences, contacts as recorded, gait idle.
MotionDatabase recording_database(const ControllerRecording& run, const MotionDatabase& like, const std::string& name);

// CSV `frame,x,z` of the run's root on the ground (metres).
std::string root_path_csv(const ControllerRecording& run);

// A JSON number in shortest round-trip form; null when not finite.
std::string json_number(double x);
// A JSON string literal (quotes, backslashes and control characters escaped).
std::string json_string(const std::string& s);
// JSON object of a follow score (fixed key order).
std::string follow_json(const FollowScore& f);
// JSON object of a score (fixed key order). `responsiveness_s` and a turn's
// `delay_s` are null when no turn (or that turn) was completed.
std::string score_json(const ControllerScore& score);

}  // namespace trajaug
