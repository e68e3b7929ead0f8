#include <gtest/gtest.h>

#include <cmath>

#include "control/character_sim.h"
#include "control/control_input.h"
#include "control/root_motion.h"
#include "motion/error.h"
#include "motion/math.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

float ground_distance(const Vec3& a, const Vec3& b) { return Vec3(a.x() - b.x(), 0.0f, a.z() - b.z()).norm(); }

TEST(RootMotion, StepRootClampsTheSimulationToTheConfiguredDistance) {
  for (float clamp : {0.15f, 0.5f}) {
    SimulationOptions o;
    o.clamp_distance_m = clamp;
    SimulationState sim;
    sim.position = Vec3(3.0f, 0.25f, 4.0f);  // 5 m from the origin on the ground
    Vec3 root = Vec3::Zero();
    Quat rot = Quat::Identity();
    step_root(RootMotion{}, o, root, rot, sim);
    EXPECT_NEAR(ground_distance(sim.position, root), clamp, 1e-6f) << clamp;
    EXPECT_EQ(sim.position.y(), root.y());  // a clamped simulation sits at the root's height
    // Pulled straight back toward the root: the direction is kept.
    EXPECT_NEAR(sim.position.x() / sim.position.z(), 0.75f, 1e-5f);
  }
}

TEST(RootMotion, StepRootLeavesANearSimulationWhereItIs) {
  SimulationOptions o;
  SimulationState sim;
  sim.position = Vec3(0.1f, 0.0f, 0.0f);
  Vec3 root = Vec3::Zero();
  Quat rot = Quat::Identity();
  step_root(RootMotion{}, o, root, rot, sim);
  EXPECT_EQ(sim.position, Vec3(0.1f, 0.0f, 0.0f));
}

// The loop every controller runs: the root runs away at 3 m/s while the
// simulation is asked to stand; after every step the two stay within the
// configured distance (without the clamp they are 5 m apart after 100 frames).
TEST(RootMotion, TheRootsStayWithinTheDistanceEveryFrame) {
  SimulationOptions o;
  o.clamp_distance_m = 0.3f;
  const float dt = 1.0f / 60.0f;
  SimulationState sim;
  RootVelocityBlend blend;
  Vec3 root = Vec3::Zero();
  Quat rot = Quat::Identity();
  const ControlInput idle;
  float worst = 0.0f;
  for (int f = 0; f < 100; ++f) {
    simulate(sim, idle, o, dt);
    const RootMotion m = blend.step(Vec3(3.0f, 0.0f, 0.0f), Vec3(0.0f, 0.5f, 0.0f), 0.1f, dt);
    step_root(m, o, root, rot, sim);
    worst = std::max(worst, ground_distance(sim.position, root));
  }
  EXPECT_NEAR(root.x(), 5.0f, 1e-3f);
  EXPECT_LE(worst, 0.3f + 1e-5f);
  EXPECT_GT(worst, 0.29f);  // the clamp was what held it
}

TEST(RootMotion, StepRootMovesAndTurnsTheRoot) {
  SimulationOptions o;
  SimulationState sim;
  Vec3 root(1.0f, 0.0f, 2.0f);
  Quat rot = quat_yaw(0.3f);
  const RootMotion m = root_motion_from_delta(Vec3(0.02f, 0.0f, 0.01f), 0.05f, 60.0f);
  step_root(m, o, root, rot, sim);
  EXPECT_NEAR((root - Vec3(1.02f, 0.0f, 2.01f)).norm(), 0.0f, 1e-6f);
  EXPECT_NEAR(yaw_of(rot * Vec3::UnitZ()), 0.35f, 1e-5f);
  EXPECT_NEAR((m.velocity - Vec3(1.2f, 0.0f, 0.6f)).norm(), 0.0f, 1e-5f);
  EXPECT_NEAR(m.angular_velocity.y(), 3.0f, 1e-5f);
}

TEST(RootMotion, VelocityBlendKeepsTheShownVelocityAtATransitionAndDecays) {
  const float dt = 1.0f / 60.0f, halflife = 0.1f;
  RootVelocityBlend blend;
  // Shown: 1 m/s along +X, turning 1 rad/s; the new source: 2 m/s along +Z, no turn.
  blend.transition(Vec3(1.0f, 0.0f, 0.0f), Vec3(0.0f, 0.0f, 2.0f), Vec3(0.0f, 1.0f, 0.0f), Vec3::Zero());
  RootMotion m = blend.step(Vec3(0.0f, 0.0f, 2.0f), Vec3::Zero(), halflife, 0.0f);
  EXPECT_NEAR((m.velocity - Vec3(1.0f, 0.0f, 0.0f)).norm(), 0.0f, 1e-6f);
  EXPECT_NEAR(m.angular_velocity.y(), 1.0f, 1e-6f);
  for (int f = 0; f < 120; ++f) m = blend.step(Vec3(0.0f, 0.0f, 2.0f), Vec3::Zero(), halflife, dt);
  EXPECT_NEAR((m.velocity - Vec3(0.0f, 0.0f, 2.0f)).norm(), 0.0f, 1e-4f);  // 20 half-lives later
  EXPECT_NEAR(m.angular_velocity.y(), 0.0f, 1e-4f);
}

TEST(RootMotion, LinearOnlyBlendPassesTheAngularVelocityThrough) {
  RootVelocityBlend blend{/*angular=*/false};
  blend.transition(Vec3::Zero(), Vec3::Zero(), Vec3(0.0f, 1.0f, 0.0f), Vec3::Zero());
  const RootMotion m = blend.step(Vec3::Zero(), Vec3(0.2f, 0.5f, 0.3f), 0.1f, 1.0f / 60.0f);
  EXPECT_EQ(m.angular_velocity, Vec3(0.0f, 0.5f, 0.0f));  // yaw only, no offset
}

TEST(RootMotion, VerticalVelocityAndTiltAreDropped) {
  RootVelocityBlend blend;
  const RootMotion m = blend.step(Vec3(1.0f, 2.0f, 0.0f), Vec3(0.4f, 0.5f, 0.6f), 0.1f, 0.5f);
  EXPECT_EQ(m.velocity, Vec3(1.0f, 0.0f, 0.0f));
  EXPECT_EQ(m.displacement, Vec3(0.5f, 0.0f, 0.0f));
  EXPECT_EQ(m.angular_velocity, Vec3(0.0f, 0.5f, 0.0f));
}

TEST(RootMotion, ClampDistanceComesFromTheSimulationSection) {
  EXPECT_FLOAT_EQ(SimulationOptions{}.clamp_distance_m, 0.15f);  // today's value
  const YamlMap none = YamlMap::load_string("velocity_halflife_s: 0.3\n", "test.yaml");
  EXPECT_FLOAT_EQ(SimulationOptions::from_yaml(none, {}).clamp_distance_m, 0.15f);
  const YamlMap set = YamlMap::load_string("clamp_distance_m: 0.4\n", "test.yaml");
  EXPECT_FLOAT_EQ(SimulationOptions::from_yaml(set, {}).clamp_distance_m, 0.4f);
  const YamlMap bad = YamlMap::load_string("clamp_distance_m: -1\n", "test.yaml");
  EXPECT_THROW(SimulationOptions::from_yaml(bad, {}), Error);
}

TEST(RootMotion, SimulationRotationClampKeepsTheFacingWithinTheAngle) {
  SimulationState sim;
  sim.rotation = quat_yaw(2.5f);
  clamp_simulation_rotation(sim, Quat::Identity(), 1.0f);
  EXPECT_NEAR(sim.rotation.angularDistance(Quat::Identity()), 1.0f, 1e-5f);
  sim.rotation = quat_yaw(0.5f);
  clamp_simulation_rotation(sim, Quat::Identity(), 1.0f);
  EXPECT_NEAR(sim.rotation.angularDistance(Quat::Identity()), 0.5f, 1e-6f);
}

}  // namespace
}  // namespace trajaug
