// The follow-the-stick gate (eval/follow.h): controllers built to stand still,
// to overshoot and to diverge are flagged; one that rides the character
// simulation follows.

#include <gtest/gtest.h>

#include <cmath>

#include "control/character_sim.h"
#include "eval/controller_run.h"
#include "eval/table1.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"
#include "tests/eval/toe_fixture.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::Still;
using test_fixture::toe_pose;
using test_fixture::toe_skeleton;

// The toe stays within 10 cm of its rest place in the root frame; the data's
// fastest 0.25 s of root motion is 4 m/s.
MotionEnvelope toe_envelope() {
  MotionEnvelope e;
  e.lo = {Vec3::Zero(), Vec3(-0.1f, -1.0f, -0.1f)};
  e.hi = {Vec3::Zero(), Vec3(0.1f, -0.8f, 0.1f)};
  e.max_root_speed_mps = 4.0;
  return e;
}

// Rides the character simulation, its velocity scaled by `gain` (1: exactly
// the simulation's path). From frame `flail_at` to `flail_until` the toe
// swings `flail_m` sideways; from `teleport_at` the root jumps 2 m every frame;
// with `face_travel` the root faces its direction of travel instead of the
// simulation's facing (a body that turns to walk forward where a strafe asks
// it to keep its facing).
class SimulationRider : public Controller {
 public:
  explicit SimulationRider(float gain) : gain_(gain) {}
  void reset(const Pose& pose) override {
    out_ = pose;
    sim_ = SimulationState{};
    frame_ = 0;
  }
  const Pose& step(const ControlInput& in) override {
    const Vec3 before = sim_.position;
    simulate(sim_, in, SimulationOptions{}, 1.0f / 60.0f);
    out_.positions[0] += (sim_.position - before) * gain_;
    out_.rotations[0] = sim_.rotation;
    const Vec3 step = sim_.position - before;
    if (face_travel && Vec3(step.x(), 0.0f, step.z()).norm() > 1e-4f) travel_yaw_ = yaw_of(step);
    if (face_travel) out_.rotations[0] = quat_yaw(travel_yaw_);
    out_.positions[1] = Vec3(0.0f, -0.9f, 0.0f);
    if (flail_at >= 0 && frame_ >= flail_at && frame_ < flail_until) out_.positions[1] = Vec3(flail_m, -0.9f, 0.0f);
    if (teleport_at >= 0 && frame_ >= teleport_at) out_.positions[0].x() += 2.0f;
    ++frame_;
    return out_;
  }
  float fps() const override { return 60.0f; }
  int flail_at = -1, flail_until = 1 << 30, teleport_at = -1;
  float flail_m = 1.0f;
  bool face_travel = false;

 private:
  float gain_;
  SimulationState sim_;
  Pose out_;
  int frame_ = 0;
  float travel_yaw_ = 0.0f;
};

ControllerScore score_of(Controller& c, const std::string& set_name) {
  const Skeleton s = toe_skeleton();
  const TestSet set = scripted_test_set(set_name);
  const ControllerRecording rec = run_controller(c, s, toe_pose(), set);
  const FollowReference ref{simulation_root_path(set, SimulationOptions{}, toe_pose()), SimulationOptions{}, toe_envelope(), {}};
  return score_run(rec, s, set, ref);
}

TEST(Follow, AControllerOnTheSimulationsPathFollows) {
  for (const std::string name : {"walk", "strafe", "run"}) {
    SimulationRider rider(1.0f);
    const FollowScore f = score_of(rider, name).follow;
    EXPECT_TRUE(f.follows) << name << ": " << f.verdict;
    EXPECT_EQ(f.verdict, "follows");
    EXPECT_GT(f.nominal_m, 30.0) << name;
    EXPECT_NEAR(f.travelled_m, f.nominal_m, 1e-3 * f.nominal_m) << name;
    // Re-anchoring takes the velocity from the last frame's step: mm off.
    EXPECT_LT(f.mean_deviation_m, 0.01) << name;
    EXPECT_LT(f.p95_deviation_m, 0.02) << name;
    EXPECT_EQ(f.strafe_frames > 0, name == "strafe") << name;
    if (f.strafe_frames > 0) {
      EXPECT_LT(f.mean_facing_deviation_deg, 0.5) << name;
    }
    EXPECT_FALSE(f.diverged);
  }
}

TEST(Follow, FlagsAControllerThatTurnsItsBodyWhereAStrafeKeepsTheFacing) {
  // The same path as the simulation's, but facing the way it travels: on the
  // strafe set, which asks for a facing of its own, that is not following.
  SimulationRider strafe_turner(1.0f);
  strafe_turner.face_travel = true;
  const FollowScore f = score_of(strafe_turner, "strafe").follow;
  EXPECT_FALSE(f.follows);
  EXPECT_GT(f.strafe_frames, 1000);
  // The right places (~0.1 m: each re-anchored simulation starts from the
  // turned body and turns back to the strafe's facing on its springs).
  EXPECT_LT(f.mean_deviation_m, 0.3);
  EXPECT_GT(f.mean_facing_deviation_deg, 30.0);
  EXPECT_NE(f.verdict.find("mean facing error while strafing"), std::string::npos) << f.verdict;
  EXPECT_EQ(f.verdict.find("mean distance"), std::string::npos) << f.verdict;
  EXPECT_NE(follow_json(f).find("\"strafe_frames\": " + std::to_string(f.strafe_frames)), std::string::npos);
  // On the forward sets the simulation faces the way it goes and no frame
  // asks for a facing: nothing to hold, and it follows.
  for (const std::string name : {"walk", "run"}) {
    SimulationRider walker(1.0f);
    walker.face_travel = true;
    const FollowScore g = score_of(walker, name).follow;
    EXPECT_TRUE(g.follows) << name << ": " << g.verdict;
    EXPECT_EQ(g.strafe_frames, 0) << name;
    EXPECT_TRUE(std::isnan(g.mean_facing_deviation_deg)) << name;
    EXPECT_NE(follow_json(g).find("\"mean_facing_deviation_deg\": null"), std::string::npos) << follow_json(g);
  }
}

TEST(Follow, FlagsAControllerThatStandsStill) {
  Still still;
  const FollowScore f = score_of(still, "walk").follow;
  EXPECT_FALSE(f.follows);
  EXPECT_EQ(f.travelled_m, 0.0);
  EXPECT_GT(f.mean_deviation_m, 0.5);  // 2 s of the springs from rest, again and again
  EXPECT_NE(f.verdict.find("travelled 0.0 m of"), std::string::npos) << f.verdict;
  // Turning on the spot at walking speed: the distance is right, the place is not.
  class Circler : public Controller {
   public:
    void reset(const Pose& p) override { p_ = p; k_ = 0; }
    const Pose& step(const ControlInput&) override {
      const float a = 6.2831853f * (++k_) / 240.0f;  // a 4 s circle of 1.1 m radius: 1.75 m/s
      p_.positions[0] = Vec3(1.114f * std::sin(a), 0.92f, 1.114f * (1.0f - std::cos(a)));
      p_.rotations[0] = quat_yaw(a);
      return p_;
    }
    float fps() const override { return 60.0f; }
    Pose p_;
    int k_ = 0;
  } circler;
  const FollowScore c = score_of(circler, "walk").follow;
  EXPECT_FALSE(c.follows);
  EXPECT_EQ(c.verdict.find("travelled"), std::string::npos) << c.verdict;
  EXPECT_NE(c.verdict.find("mean distance to the simulation"), std::string::npos) << c.verdict;
  EXPECT_FALSE(f.diverged);
}

TEST(Follow, FlagsAControllerThatOvershoots) {
  SimulationRider fast(1.3f);  // 30% further than asked
  const FollowScore f = score_of(fast, "walk").follow;
  EXPECT_FALSE(f.follows);
  EXPECT_NEAR(f.travelled_m / f.nominal_m, 1.3, 0.01);
  EXPECT_NE(f.verdict.find("+30%"), std::string::npos) << f.verdict;
  // 10% too fast is within the tolerance; the re-anchored simulation does not
  // add its drift up over the minute-long set, so it follows.
  SimulationRider close(1.1f);
  const FollowScore g = score_of(close, "walk").follow;
  EXPECT_TRUE(g.follows) << g.verdict;
  EXPECT_LT(g.mean_deviation_m, 0.3);
}

TEST(Follow, FlagsAControllerWhosePoseOrRootDiverges) {
  SimulationRider flail(1.0f);
  flail.flail_at = 500;
  const FollowScore f = score_of(flail, "walk").follow;
  EXPECT_FALSE(f.follows);
  EXPECT_TRUE(f.diverged);
  EXPECT_EQ(f.first_out_of_range_frame, 500);
  EXPECT_NE(f.verdict.find("Toe is 0.90 m outside"), std::string::npos) << f.verdict;
  EXPECT_EQ(f.frames_out_of_range, scripted_test_set("walk").controls.num_frames() - 500);
  // A swing inside the margin (0.3 m) is not a divergence.
  SimulationRider sway(1.0f);
  sway.flail_at = 500;
  sway.flail_m = 0.35f;
  EXPECT_FALSE(score_of(sway, "walk").follow.diverged);
  // Three frames of a limb far out are an overshoot, not a divergence.
  SimulationRider blip(1.0f);
  blip.flail_at = 500;
  blip.flail_until = 503;
  const FollowScore b = score_of(blip, "walk").follow;
  EXPECT_FALSE(b.diverged);
  EXPECT_TRUE(b.follows) << b.verdict;
  EXPECT_EQ(b.frames_out_of_range, 3);
  EXPECT_EQ(b.first_out_of_range_frame, 500);
  SimulationRider jump(1.0f);
  jump.teleport_at = 300;
  const FollowScore j = score_of(jump, "run").follow;
  EXPECT_TRUE(j.diverged);
  EXPECT_EQ(j.first_out_of_range_frame, 300);
  EXPECT_NE(j.diverged_reason.find("the root moves at"), std::string::npos) << j.diverged_reason;
}

TEST(Follow, RefusesAReferenceOfAnotherSizeAndWritesJson) {
  const Skeleton s = toe_skeleton();
  const TestSet set = scripted_test_set("walk");
  Still still;
  const ControllerRecording rec = run_controller(still, s, toe_pose(), set);
  FollowReference ref{simulation_root_path(set, SimulationOptions{}, toe_pose()), SimulationOptions{}, toe_envelope(), {}};
  ref.simulation_path.pop_back();
  EXPECT_THROW(score_run(rec, s, set, ref), Error);
  ref.simulation_path = simulation_root_path(set, SimulationOptions{}, toe_pose());
  ref.envelope.lo.pop_back();
  EXPECT_THROW(score_run(rec, s, set, ref), Error);
  ref.envelope = toe_envelope();
  const std::string j = score_json(score_run(rec, s, set, ref));
  EXPECT_NE(j.find("\"follow\": {\"follows\": false, \"nominal_m\": "), std::string::npos) << j;
  EXPECT_NE(j.find("\"diverged\": false, \"first_out_of_range_frame\": null"), std::string::npos) << j;
}

TEST(Follow, TheEnvelopeOfADatabaseHoldsItsOwnFrames) {
  const MotionDatabase db = test_fixture::procedural_database(0.5, 4.0);  // a 4 s standing take; the rest walks and runs
  const MotionEnvelope e = MotionEnvelope::of(db);
  ASSERT_EQ(static_cast<int>(e.lo.size()), db.num_bones);
  EXPECT_TRUE(e.lo[0].isZero() && e.hi[0].isZero());
  // The head is above the root and the data walks and runs.
  const int head = db.skeleton.find("Head");
  ASSERT_GE(head, 0);
  EXPECT_GT(e.lo[head].y(), 1.0f);
  EXPECT_GT(e.max_root_speed_mps, 1.0);
  EXPECT_LT(e.max_root_speed_mps, 8.0);
  EXPECT_THROW(MotionEnvelope::of(MotionDatabase{}), Error);
}

// Table 1 keeps the numbers of a cell whose runs did not follow, marked.
TEST(Follow, Table1MarksCellsThatDidNotFollow) {
  Table1 t;
  t.preset = "x.yaml";
  t.seeds = {1, 2};
  t.datasets = {"Original"};
  t.controllers = {"mann"};
  t.test_sets = {"walk"};
  for (uint64_t seed : {1, 2}) {
    Table1Run r;
    r.dataset = "Original";
    r.controller = "mann";
    r.test_set = "walk";
    r.seed = seed;
    r.ok = true;
    r.score.test_set = "walk";
    r.score.foot_skating.metres_per_frame_30hz = 0.01;
    r.score.responsiveness.turns = r.score.responsiveness.completed = 1;
    r.score.responsiveness.mean_delay_s = 0.5;
    r.score.follow.follows = seed == 1;
    r.score.follow.nominal_m = 86.0;
    r.score.follow.travelled_m = seed == 1 ? 85.0 : 18.0;
    r.score.travelled_m = r.score.follow.travelled_m;
    r.score.follow.mean_deviation_m = seed == 1 ? 0.4 : 9.3;
    r.score.follow.strafe_frames = 100;
    r.score.follow.mean_facing_deviation_deg = seed == 1 ? 4.0 : 60.0;
    t.runs.push_back(r);
  }
  const std::string md = table1_markdown(t);
  EXPECT_NE(md.find("| 0.0100 ± 0.0000 ✗ 1/2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| mann | Original | 1/2, 4.85 m, 32° facing |"), std::string::npos) << md;
  EXPECT_NE(md.find("| 52 of 86 |"), std::string::npos) << md;
  const std::string js = table1_json(t);
  EXPECT_NE(js.find("\"runs_following\": 1, \"runs_diverged\": 0, \"comparable\": false"), std::string::npos) << js;
  EXPECT_NE(table1_csv(t).find(",1,0,86,51.5,4.85"), std::string::npos) << table1_csv(t);
  EXPECT_NE(table1_csv(t).find(",0,32\n"), std::string::npos) << table1_csv(t);
  EXPECT_NE(js.find("\"mean_facing_deviation_deg_mean\": 32}"), std::string::npos) << js;
  t.runs[1].score.follow.follows = true;
  EXPECT_NE(table1_markdown(t).find("| 0.0100 ± 0.0000 |"), std::string::npos);
}

}  // namespace
}  // namespace trajaug
