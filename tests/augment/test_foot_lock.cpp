#include <gtest/gtest.h>

#include "control/foot_lock.h"
#include "motion/error.h"

namespace trajaug {
namespace {

TEST(TwoBoneIk, ReachesAReachableTargetKeepingBoneLengths) {
  // Hip at 1 m, knee 0.45 below and slightly forward, ankle 0.45 below it.
  const Vec3 a(0, 1.0f, 0), b(0, 0.55f, 0.05f), c(0, 0.1f, 0.0f);
  const Quat ar = Quat::Identity(), br = Quat::Identity();
  for (const Vec3& t : {Vec3(0.2f, 0.15f, 0.1f), Vec3(-0.1f, 0.3f, 0.3f), Vec3(0.0f, 0.2f, -0.2f)}) {
    Quat an, bn;
    two_bone_ik(a, b, c, t, ar, br, Vec3::UnitX(), &an, &bn);
    // Re-run FK of the chain with the new rotations (offsets in the old frames).
    const Vec3 knee = a + an * (ar.conjugate() * (b - a));
    const Vec3 ankle = knee + bn * (br.conjugate() * (c - b));
    EXPECT_LT((ankle - t).norm(), 1e-4f) << t.transpose();
    EXPECT_NEAR((knee - a).norm(), (b - a).norm(), 1e-5f);
    EXPECT_NEAR((ankle - knee).norm(), (c - b).norm(), 1e-5f);
  }
  // Out of reach: the leg straightens toward it.
  Quat an, bn;
  const Vec3 far(0.0f, -2.0f, 0.0f);
  two_bone_ik(a, b, c, far, ar, br, Vec3::UnitX(), &an, &bn);
  const Vec3 knee = a + an * (b - a);
  const Vec3 ankle = knee + bn * (c - b);
  EXPECT_NEAR((ankle - a).norm(), (b - a).norm() + (c - b).norm(), 2e-3f);
}

// A four-bone leg whose animation slides the toe while it is in contact.
TEST(FootLocker, HoldsAPlantedToeAndReleasesSmoothly) {
  Skeleton s;
  s.names = {"Root", "Hip", "Knee", "Ankle", "Toe"};
  s.parents = {-1, 0, 1, 2, 3};
  // The knee bent forward, so the slid-away hip stays within reach.
  s.offsets = {Vec3::Zero(), Vec3(0, 0.95f, 0), Vec3(0, -0.42f, 0.12f), Vec3(0, -0.40f, -0.12f), Vec3(0, -0.05f, 0.15f)};
  FootLocker lock(s, {4});
  FootLockOptions o;
  o.enabled = true;
  Pose p;
  p.positions = s.offsets;
  p.rotations.assign(5, Quat::Identity());
  p.velocities.assign(5, Vec3::Zero());
  p.angular_velocities.assign(5, Vec3::Zero());
  p.contacts = {1};
  auto toe_of = [&](const Pose& q) {
    std::vector<Vec3> wp(5);
    std::vector<Quat> wr(5);
    forward_kinematics(s.parents, q.positions.data(), q.rotations.data(), wp.data(), wr.data());
    return wp[4];
  };
  Vec3 first = Vec3::Zero();
  const float dt = 1.0f / 60.0f;
  for (int k = 0; k < 30; ++k) {
    Pose q = p;
    q.positions[0] = Vec3(0.002f * k, 0, 0);  // the animation slides 12 cm/s
    lock.apply(q, o, dt);
    if (k == 0) first = toe_of(q);
    EXPECT_LT((toe_of(q) - first).norm(), 1e-3f) << k;  // held in place
  }
  // Contact ends: the correction fades, no jump.
  Vec3 prev = first;
  for (int k = 30; k < 90; ++k) {
    Pose q = p;
    q.positions[0] = Vec3(0.002f * k, 0, 0);
    q.contacts = {0};
    lock.apply(q, o, dt);
    const Vec3 t = toe_of(q);
    EXPECT_LT((t - prev).norm(), 0.02f) << k;
    prev = t;
    if (k == 89) {
      EXPECT_NEAR(t.x(), 0.002f * k + toe_of(p).x(), 0.01f);  // back on the animation
    }
  }
  EXPECT_THROW(FootLocker(s, {1}), Error);  // no hip-knee-ankle chain above bone 1
}

}  // namespace
}  // namespace trajaug
