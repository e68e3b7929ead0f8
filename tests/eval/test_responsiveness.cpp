#include <gtest/gtest.h>

#include <cmath>
#include <deque>

#include "control/control_generator.h"
#include "eval/responsiveness.h"
#include "eval/test_sets.h"
#include "motion/error.h"

namespace trajaug {
namespace {


// A root that travels at `speed` along the stick's heading as it was `delay`
// frames earlier: a character that follows the stick with a known lag.
std::vector<Vec3> delayed_follower(const ControlTrajectory& c, int delay, float speed) {
  std::vector<Vec3> root(c.num_frames());
  Vec3 p = Vec3::Zero();
  double heading = 0.0;
  std::vector<double> stick(c.num_frames(), 0.0);
  for (int f = 0; f < c.num_frames(); ++f) {
    const Vec3& s = c.inputs[f].stick;
    if (s.norm() > 0.2f) heading = std::atan2(s.x(), s.z());
    stick[f] = heading;
  }
  for (int f = 0; f < c.num_frames(); ++f) {
    const double h = stick[std::max(0, f - delay)];
    p += Vec3(static_cast<float>(std::sin(h)), 0.0f, static_cast<float>(std::cos(h))) * (speed / c.fps);
    root[f] = p;
  }
  return root;
}

TEST(Responsiveness, AFollowerWithAKnownDelayGivesThatDelay) {
  const TestSet set = scripted_test_set("walk");
  for (int delay : {0, 12, 24}) {
    const Responsiveness r = responsiveness(set.controls, set.turns, delayed_follower(set.controls, delay, 1.5f));
    EXPECT_EQ(r.turns, static_cast<int>(set.turns.size()));
    EXPECT_EQ(r.completed, r.turns) << "delay " << delay;
    EXPECT_EQ(r.not_completed, 0);
    // Within one frame of the lag (the travel direction is a central difference).
    EXPECT_NEAR(r.mean_delay_s, delay / 60.0, 1.5 / 60.0) << "delay " << delay;
    for (const TurnResponse& t : r.per_turn) EXPECT_NEAR(t.delay_s, delay / 60.0, 1.5 / 60.0);
  }
}

TEST(Responsiveness, StrafeFlicksAreMeasuredOnTheDirectionOfTravel) {
  // Strafing holds the facing: only the travel direction turns, which is what counts.
  const TestSet set = scripted_test_set("strafe");
  const Responsiveness r = responsiveness(set.controls, set.turns, delayed_follower(set.controls, 18, 2.0f));
  EXPECT_EQ(r.completed, r.turns);
  EXPECT_NEAR(r.mean_delay_s, 0.3, 1.5 / 60.0);
}

TEST(Responsiveness, ACharacterThatNeverTurnsCompletesNoTurn) {
  const TestSet set = scripted_test_set("run");
  std::vector<Vec3> straight(set.controls.num_frames());
  for (int f = 0; f < set.controls.num_frames(); ++f) straight[f] = Vec3(0.0f, 0.0f, 3.0f * f / 60.0f);
  const Responsiveness r = responsiveness(set.controls, set.turns, straight);
  EXPECT_EQ(r.completed, 0);
  EXPECT_EQ(r.not_completed, r.turns);
  EXPECT_EQ(r.mean_delay_s, 0.0);
  for (const TurnResponse& t : r.per_turn) {
    EXPECT_FALSE(t.completed);
    EXPECT_EQ(t.motion_apex, -1);
  }
}

TEST(Responsiveness, AStandingCharacterCompletesNoTurn) {
  const TestSet set = scripted_test_set("walk");
  const std::vector<Vec3> still(set.controls.num_frames(), Vec3::Zero());
  const Responsiveness r = responsiveness(set.controls, set.turns, still);
  EXPECT_EQ(r.not_completed, r.turns);
}

TEST(Responsiveness, TheStickApexIsThePeakAngularRateInsideTheWindow) {
  // A smoothstep turn over 12 frames peaks mid-turn.
  const TestSet set = scripted_test_set("walk");
  const Responsiveness r = responsiveness(set.controls, set.turns, delayed_follower(set.controls, 0, 1.5f));
  for (size_t i = 0; i < set.turns.size(); ++i) {
    const int mid = (set.turns[i].start + set.turns[i].end) / 2;
    EXPECT_NEAR(r.per_turn[i].stick_apex, mid, 1) << set.turns[i].label;
  }
}

TEST(Responsiveness, AReversalThroughAStopKeepsItsApex) {
  // A character that slows to a stop, then walks back: its direction is
  // undefined while it stands, and the 180° change spans the gap.
  const TestSet set = scripted_test_set("walk");
  const TestTurn& reversal = set.turns[5];
  ASSERT_EQ(reversal.label, "reversal 180 left");
  std::vector<Vec3> root(set.controls.num_frames());
  const int stop = reversal.start + 6, go = reversal.start + 30;  // stands for 0.4 s
  float z = 0.0f;
  for (int f = 0; f < set.controls.num_frames(); ++f) {
    if (f < stop) z += 1.5f / 60.0f;
    else if (f >= go) z -= 1.5f / 60.0f;
    root[f] = Vec3(0.0f, 0.0f, z);
  }
  const Responsiveness r = responsiveness(set.controls, {reversal}, root);
  ASSERT_EQ(r.completed, 1);
  // The apex falls where the direction comes back, after the stand, not on noise.
  EXPECT_GE(r.per_turn[0].motion_apex, stop);
  EXPECT_LE(r.per_turn[0].motion_apex, go + 6);
}

TEST(Responsiveness, RefusesBadInput) {
  const TestSet set = scripted_test_set("walk");
  EXPECT_THROW(responsiveness(set.controls, set.turns, std::vector<Vec3>(10)), Error);
  std::vector<Vec3> nan_path(set.controls.num_frames(), Vec3::Zero());
  nan_path[5].x() = std::nanf("");
  EXPECT_THROW(responsiveness(set.controls, set.turns, nan_path), Error);
  ResponsivenessOptions o;
  o.complete_within_deg = 0.0;
  EXPECT_THROW(responsiveness(set.controls, set.turns, std::vector<Vec3>(set.controls.num_frames()), o), Error);
  std::vector<TestTurn> outside = {{set.controls.num_frames() - 2, set.controls.num_frames() + 5, "x"}};
  EXPECT_THROW(responsiveness(set.controls, outside, std::vector<Vec3>(set.controls.num_frames())), Error);
}

// --- The test sets.

double stick_heading_deg(const ControlInput& in) { return std::atan2(in.stick.x(), in.stick.z()) * 180.0 / kPi; }

double wrapped_deg(double a) {
  while (a > 180.0) a -= 360.0;
  while (a < -180.0) a += 360.0;
  return a;
}

TEST(TestSets, ScriptedSetsAreDeterministicValidAndMarkTheirTurns) {
  for (const std::string& name : scripted_test_set_names()) {
    const TestSet a = scripted_test_set(name), b = scripted_test_set(name);
    EXPECT_NO_THROW(a.validate());
    EXPECT_EQ(a.controls.num_frames(), b.controls.num_frames());
    EXPECT_EQ(controls_csv(a.controls), controls_csv(b.controls)) << name;
    EXPECT_GE(a.turns.size(), 5u) << name;
    EXPECT_EQ(a.controls.path.size(), a.controls.inputs.size());
    // Each marked turn changes the stick's heading by the angle in its label.
    for (const TestTurn& t : a.turns) {
      const double before = stick_heading_deg(a.controls.inputs[t.start - 1]);
      const double after = stick_heading_deg(a.controls.inputs[t.end - 1]);
      const double label_deg = std::stod(t.label.substr(t.label.find(' ') + 1));
      EXPECT_NEAR(std::abs(wrapped_deg(after - before)), label_deg, 0.5) << name << " " << t.label;
    }
  }
}

TEST(TestSets, WalkIsAStarOfForwardWalkingAndStrafeHoldsTheFacing) {
  const TestSet walk = scripted_test_set("walk");
  int star = 0, reversals = 0;
  for (const TestTurn& t : walk.turns) {
    star += t.label.rfind("star 144", 0) == 0;
    reversals += t.label.rfind("reversal 180", 0) == 0;
  }
  EXPECT_EQ(star, 5);
  EXPECT_EQ(reversals, 2);
  for (const ControlInput& in : walk.controls.inputs) {
    EXPECT_EQ(in.style, ControlStyle::kForward);
    EXPECT_NE(in.gait, ControlGait::kRun);
  }
  const TestSet strafe = scripted_test_set("strafe");
  bool walked = false, ran = false, backward = false;
  for (const ControlInput& in : strafe.controls.inputs) {
    if (in.gait == ControlGait::kIdle) continue;
    EXPECT_EQ(in.style, ControlStyle::kStrafe);
    EXPECT_TRUE(in.facing.isApprox(Vec3::UnitZ()));
    walked |= in.gait == ControlGait::kWalk;
    ran |= in.gait == ControlGait::kRun;
    backward |= in.stick.z() < -0.9f;
  }
  EXPECT_TRUE(walked && ran && backward);
  for (const ControlInput& in : scripted_test_set("run").controls.inputs) {
    EXPECT_TRUE(in.gait == ControlGait::kRun || in.gait == ControlGait::kIdle);
  }
  EXPECT_THROW(scripted_test_set("jog"), Error);
}

TEST(TestSets, DetectTurnsFindsFlicksButNotSlowCurves) {
  ControlTrajectory c;
  c.fps = 60.0f;
  c.window_starts = {0};
  auto add = [&](double heading_deg, int frames) {
    for (int k = 0; k < frames; ++k) {
      ControlInput in;
      in.gait = ControlGait::kWalk;
      const double h = heading_deg * kPi / 180.0;
      in.stick = Vec3(static_cast<float>(std::sin(h)), 0.0f, static_cast<float>(std::cos(h)));
      in.facing = in.stick;
      c.inputs.push_back(in);
    }
  };
  add(0.0, 120);
  add(90.0, 120);  // a flick at frame 120
  for (int k = 0; k < 240; ++k) add(90.0 + 20.0 * k / 60.0, 1);  // a slow 20°/s curve
  const std::vector<TestTurn> turns = detect_turns(c);
  ASSERT_EQ(turns.size(), 1u);
  EXPECT_LE(turns[0].start, 120);
  EXPECT_GE(turns[0].end, 121);
  EXPECT_NE(turns[0].label.find("90 left"), std::string::npos) << turns[0].label;
}

TEST(TestSets, RecordedSetsAreTheHeldOutLastThird) {
  const std::string file = std::string(TRAJAUG_SOURCE_DIR) + "/data/holden-lmm/simulation_walk.bin";
  const ControlTrajectory whole = load_recorded_control(file);
  const TestSet set = recorded_test_set("recorded-walk", file);
  const int train = static_cast<int>(std::lround(whole.num_frames() * kRecordedTrainFraction));
  EXPECT_EQ(set.controls.num_frames(), whole.num_frames() - train);
  EXPECT_TRUE(set.controls.inputs.front().stick.isApprox(whole.inputs[train].stick));
  EXPECT_GE(set.turns.size(), 3u);  // the person turns often
  EXPECT_THROW(recorded_test_set("recorded-jog", file), Error);
}

}  // namespace
}  // namespace trajaug
