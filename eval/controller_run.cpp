#include "eval/controller_run.h"

#include <algorithm>
#include <cmath>

#include "models/lmm_controller.h"
#include "models/mann.h"
#include "models/mann_controller.h"
#include "motion/error.h"

namespace trajaug {

std::vector<Vec3> ControllerRecording::root_path() const {
  std::vector<Vec3> out(frames);
  for (int f = 0; f < frames; ++f) out[f] = root(f);
  return out;
}

int evaluation_start_frame(const MotionDatabase& db) {
  if (db.num_frames == 0 || db.ranges.empty()) fail("evaluation start pose: the database has no frames");
  for (const ClipRange& r : db.ranges) {
    if (db.gait_speed[r.start] == GaitSpeed::kIdle) return r.start;
  }
  return 0;
}

Pose evaluation_start_pose(const MotionDatabase& db) {
  const int frame = evaluation_start_frame(db);
  Pose p;
  for (int j = 0; j < db.num_bones; ++j) {
    p.positions.push_back(db.bone_positions[db.index(frame, j)]);
    p.rotations.push_back(db.bone_rotations[db.index(frame, j)]);
    p.velocities.push_back(Vec3::Zero());
    p.angular_velocities.push_back(Vec3::Zero());
  }
  p.positions[0] = Vec3::Zero();
  p.rotations[0] = Quat::Identity();
  p.contacts.assign(db.num_contacts(), 1);
  return p;
}

struct EvalController::Model {
  std::unique_ptr<MotionMatchingData> mm;
  std::unique_ptr<MannNet> mann;
  std::unique_ptr<LmmNets> lmm;
};

EvalController::EvalController(const std::string& kind, const std::string& model_dir, const MotionDatabase& skeleton_db,
                               const MotionDatabase& search_db, const MotionMatchingOptions& mm,
                               const MannControllerOptions& mann, int instances)
    : model_(std::make_unique<Model>()) {
  if (instances < 1) fail("eval: {} controller instances; expected at least 1", instances);
  if (kind == "mm") {
    model_->mm = std::make_unique<MotionMatchingData>(search_db, mm);
  } else if (kind == "mann") {
    model_->mann = std::make_unique<MannNet>(read_mann(model_dir + "/mann.bin"));
  } else if (kind == "lmm") {
    model_->lmm = std::make_unique<LmmNets>(load_lmm_nets(model_dir));
  } else {
    fail("unknown controller '{}'; expected mm, mann or lmm", kind);
  }
  for (int i = 0; i < instances; ++i) {
    if (model_->mm) {
      controllers_.push_back(std::make_unique<MotionMatchingController>(*model_->mm));
    } else if (model_->mann) {
      MannControllerOptions o = mann;
      o.simulation = mm.simulation;
      controllers_.push_back(std::make_unique<MannController>(*model_->mann, o));
    } else {
      LmmOptions o;
      o.simulation = mm.simulation;
      o.fps = skeleton_db.fps;
      controllers_.push_back(std::make_unique<LmmController>(*model_->lmm, skeleton_db.skeleton.parents, o));
    }
  }
}

EvalController::~EvalController() = default;

ControllerRecording run_controller(Controller& controller, const Skeleton& skeleton, const Pose& start,
                                   const TestSet& set) {
  std::vector<ControllerRunResult> r = run_controllers({&controller}, skeleton, start, {&set});
  if (!r[0].error.empty()) throw Error(r[0].error);
  return std::move(r[0].recording);
}

namespace {

// One set's run: its checks, its recording so far, its error.
struct SetRun {
  Controller* controller = nullptr;
  const TestSet* set = nullptr;
  ControllerRunResult result;
  bool active = false;
};

std::string run_check(const Controller& controller, const Skeleton& skeleton, const Pose& start, const TestSet& set) {
  try {
    set.validate();
  } catch (const Error& e) {
    return e.what();
  }
  if (std::abs(controller.fps() - set.controls.fps) > 1e-3f) {
    return fmt::format("eval '{}': the controller runs at {:g} Hz, the test set at {:g} Hz", set.name, controller.fps(),
                       set.controls.fps);
  }
  if (start.num_bones() != skeleton.num_bones()) {
    return fmt::format("eval '{}': start pose has {} bones, the skeleton {}", set.name, start.num_bones(),
                       skeleton.num_bones());
  }
  return "";
}

// Records frame f's pose, or returns why it cannot be (the run then stops).
std::string record_frame(ControllerRecording& rec, const Skeleton& skeleton, const TestSet& set, int f, const Pose& p,
                         std::vector<Quat>& world_rot) {
  const int nb = rec.bones;
  if (p.num_bones() != nb) return fmt::format("eval '{}': frame {}: the controller gave {} bones, expected {}", set.name, f, p.num_bones(), nb);
  for (int b = 0; b < nb; ++b) {
    if (!p.positions[b].allFinite() || !p.rotations[b].coeffs().allFinite()) {
      return fmt::format("eval '{}': frame {}: bone {} ({}) is not finite: the controller diverged", set.name, f, b,
                         skeleton.names[b]);
    }
  }
  const size_t o = static_cast<size_t>(f) * nb;
  std::copy(p.positions.begin(), p.positions.end(), rec.local_positions.begin() + o);
  std::copy(p.rotations.begin(), p.rotations.end(), rec.local_rotations.begin() + o);
  forward_kinematics(skeleton.parents, p.positions.data(), p.rotations.data(), &rec.world_positions[o], world_rot.data());
  for (int c = 0; c < rec.num_contacts && c < static_cast<int>(p.contacts.size()); ++c) {
    rec.contacts[static_cast<size_t>(f) * rec.num_contacts + c] = p.contacts[c];
  }
  return "";
}

}  // namespace

std::vector<ControllerRunResult> run_controllers(const std::vector<Controller*>& controllers, const Skeleton& skeleton,
                                                 const Pose& start, const std::vector<const TestSet*>& sets) {
  if (controllers.size() != sets.size()) fail("eval: {} controllers for {} test sets", controllers.size(), sets.size());
  for (size_t j = 0; j < controllers.size(); ++j) {
    if (!controllers[j]) fail("eval: controller {} of {} is missing", j, controllers.size());
    for (size_t k = 0; k < j; ++k) {
      if (controllers[k] == controllers[j]) {
        fail("eval: test sets {} and {} were given the same controller; each set needs its own (its state is per run)", k, j);
      }
    }
  }
  const int nb = skeleton.num_bones();
  std::vector<SetRun> runs(sets.size());
  int frames = 0;
  for (size_t j = 0; j < sets.size(); ++j) {
    SetRun& r = runs[j];
    r.controller = controllers[j];
    r.set = sets[j];
    r.result.error = run_check(*r.controller, skeleton, start, *r.set);
    if (!r.result.error.empty()) continue;
    ControllerRecording& rec = r.result.recording;
    rec.fps = r.set->controls.fps;
    rec.frames = r.set->controls.num_frames();
    rec.bones = nb;
    rec.num_contacts = static_cast<int>(start.contacts.size());
    const size_t total = static_cast<size_t>(rec.frames) * nb;
    rec.local_positions.resize(total);
    rec.local_rotations.resize(total);
    rec.world_positions.resize(total);
    rec.contacts.assign(static_cast<size_t>(rec.frames) * rec.num_contacts, 0);
    r.controller->reset(start);
    r.active = true;
    frames = std::max(frames, rec.frames);
  }
  std::vector<Quat> world_rot(nb);
  std::vector<Controller*> step_controllers;
  std::vector<const ControlInput*> inputs;
  std::vector<const Pose*> poses;
  std::vector<SetRun*> stepping;
  for (int f = 0; f < frames; ++f) {
    step_controllers.clear();
    inputs.clear();
    stepping.clear();
    for (SetRun& r : runs) {
      if (!r.active || f >= r.result.recording.frames) continue;
      step_controllers.push_back(r.controller);
      inputs.push_back(&r.set->controls.inputs[f]);
      stepping.push_back(&r);
    }
    if (stepping.empty()) break;
    poses.assign(stepping.size(), nullptr);
    step_controllers.front()->step_together(step_controllers.data(), inputs.data(), static_cast<int>(stepping.size()),
                                            poses.data());
    for (size_t k = 0; k < stepping.size(); ++k) {
      SetRun& r = *stepping[k];
      r.result.error = record_frame(r.result.recording, skeleton, *r.set, f, *poses[k], world_rot);
      if (!r.result.error.empty()) {
        r.active = false;
        r.result.recording = ControllerRecording{};
      }
    }
  }
  std::vector<ControllerRunResult> out;
  for (SetRun& r : runs) out.push_back(std::move(r.result));
  return out;
}

FollowReference follow_reference(const TestSet& set, const SimulationOptions& simulation, const Pose& start,
                                 const MotionDatabase& training_db, const FollowOptions& options) {
  FollowReference r;
  r.simulation_path = simulation_root_path(set, simulation, start);
  r.simulation = simulation;
  r.envelope = MotionEnvelope::of(training_db, options.speed_window_s);
  r.options = options;
  return r;
}

ControllerScore score_run(const ControllerRecording& run, const Skeleton& skeleton, const TestSet& set,
                          const FollowReference& reference, const ResponsivenessOptions& options) {
  if (run.frames != set.controls.num_frames()) {
    fail("eval '{}': the run has {} frames, the test set {}", set.name, run.frames, set.controls.num_frames());
  }
  ControllerScore s;
  s.test_set = set.name;
  s.frames = run.frames;
  s.foot_skating = foot_skating(skeleton, run.world_positions, run.frames, run.fps);
  const std::vector<Vec3> path = run.root_path();
  s.responsiveness = responsiveness(set.controls, set.turns, path, options);
  s.follow = follow_score(run, skeleton, set, reference);
  s.travelled_m = s.follow.travelled_m;
  return s;
}

MotionDatabase recording_database(const ControllerRecording& run, const MotionDatabase& like, const std::string& name) {
  MotionDatabase db;
  db.skeleton = like.skeleton;
  db.profile = like.profile;
  db.fps = run.fps;
  db.num_frames = run.frames;
  db.num_bones = run.bones;
  db.bone_positions = run.local_positions;
  db.bone_rotations = run.local_rotations;
  db.bone_velocities.assign(run.local_positions.size(), Vec3::Zero());
  db.bone_angular_velocities.assign(run.local_positions.size(), Vec3::Zero());
  for (int f = 0; f < run.frames; ++f) {
    const int a = f > 0 ? f - 1 : f, b = f + 1 < run.frames ? f + 1 : f;
    if (a == b) continue;
    const float dt = (b - a) / run.fps;
    for (int j = 0; j < run.bones; ++j) {
      const size_t i = db.index(f, j), ia = db.index(a, j), ib = db.index(b, j);
      db.bone_velocities[i] = (run.local_positions[ib] - run.local_positions[ia]) / dt;
      db.bone_angular_velocities[i] =
          quat_to_scaled_angle_axis(quat_abs(run.local_rotations[ib] * run.local_rotations[ia].conjugate())) / dt;
    }
  }
  db.contact_bones = like.contact_bones;
  db.contacts.assign(static_cast<size_t>(run.frames) * like.contact_bones.size(), 0);
  if (run.num_contacts == like.num_contacts()) db.contacts = run.contacts;
  db.gait_speed.assign(run.frames, GaitSpeed::kIdle);
  db.gait_direction.assign(run.frames, GaitDirection::kForward);
  db.ranges.push_back({0, run.frames, name, false});
  db.validate();
  return db;
}

std::string root_path_csv(const ControllerRecording& run) {
  std::string text = "frame,x,z\n";
  for (int f = 0; f < run.frames; ++f) text += fmt::format("{},{:.4f},{:.4f}\n", f, run.root(f).x(), run.root(f).z());
  return text;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    const unsigned char c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20) {
      out += fmt::format("\\u{:04x}", c);
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string follow_json(const FollowScore& f) {
  return fmt::format(
      "{{\"follows\": {}, \"nominal_m\": {}, \"travelled_m\": {}, \"mean_deviation_m\": {}, \"p95_deviation_m\": {}, "
      "\"strafe_frames\": {}, \"mean_facing_deviation_deg\": {}, \"p95_facing_deviation_deg\": {}, "
      "\"diverged\": {}, \"first_out_of_range_frame\": {}, \"frames_out_of_range\": {}, \"verdict\": {}}}",
      f.follows ? "true" : "false", json_number(f.nominal_m), json_number(f.travelled_m), json_number(f.mean_deviation_m),
      json_number(f.p95_deviation_m), f.strafe_frames, json_number(f.mean_facing_deviation_deg), json_number(f.p95_facing_deviation_deg),
      f.diverged ? "true" : "false", f.first_out_of_range_frame >= 0 ? std::to_string(f.first_out_of_range_frame) : "null",
      f.frames_out_of_range, json_string(f.verdict));
}

std::string json_number(double x) { return std::isfinite(x) ? fmt::format("{}", x) : "null"; }

std::string score_json(const ControllerScore& s) {
  const Responsiveness& r = s.responsiveness;
  std::string turns;
  for (size_t i = 0; i < r.per_turn.size(); ++i) {
    const TurnResponse& t = r.per_turn[i];
    turns += fmt::format("{}{{\"stick_apex\": {}, \"motion_apex\": {}, \"completed\": {}, \"delay_s\": {}}}",
                         i ? ", " : "", t.stick_apex, t.motion_apex, t.completed ? "true" : "false",
                         t.completed ? json_number(t.delay_s) : "null");
  }
  return fmt::format(
      "{{\"test_set\": \"{}\", \"frames\": {}, \"foot_skating_m_per_frame_30hz\": {}, \"foot_skating_m_per_s\": {}, "
      "\"responsiveness_s\": {}, \"turns\": {}, \"turns_completed\": {}, \"turns_not_completed\": {}, "
      "\"travelled_m\": {}, \"follow\": {}, \"per_turn\": [{}]}}",
      s.test_set, s.frames, json_number(s.foot_skating.metres_per_frame_30hz), json_number(s.foot_skating.metres_per_second),
      r.completed > 0 ? json_number(r.mean_delay_s) : "null", r.turns, r.completed, r.not_completed,
      json_number(s.travelled_m), follow_json(s.follow), turns);
}

}  // namespace trajaug
