#pragma once
// The eval tests' smallest character: a root and a "toe" contact joint 0.9 m
// below it with a 3 cm threshold, and its pose with the toe 2 cm above the
// ground (in contact); a controller that stands still.

#include "control/controller.h"
#include "motion/skeleton.h"

namespace trajaug::test_fixture {

inline Skeleton toe_skeleton() {
  Skeleton s;
  s.names = {"Root", "Toe"};
  s.parents = {-1, 0};
  s.offsets = {Vec3::Zero(), Vec3(0.0f, -0.9f, 0.0f)};
  s.roles.contacts = {{1, 0.03f, true}};
  return s;
}

inline Pose toe_pose() {
  Pose p;
  p.positions = {Vec3(0.0f, 0.92f, 0.0f), Vec3(0.0f, -0.9f, 0.0f)};
  p.rotations = {Quat::Identity(), Quat::Identity()};
  p.velocities = p.angular_velocities = {Vec3::Zero(), Vec3::Zero()};
  p.contacts = {1};
  return p;
}

// A controller that holds its start pose: it never moves.
class Still : public Controller {
 public:
  void reset(const Pose& p) override { p_ = p; }
  const Pose& step(const ControlInput&) override { return p_; }
  float fps() const override { return 60.0f; }
  Pose p_;
};

}  // namespace trajaug::test_fixture
