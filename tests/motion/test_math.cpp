#include <gtest/gtest.h>

#include <random>

#include "motion/math.h"

namespace trajaug {
namespace {

Quat random_quat(std::mt19937& rng) {
  std::normal_distribution<float> n(0.0f, 1.0f);
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

float angle_between(const Quat& a, const Quat& b) { return a.angularDistance(b); }

TEST(Math, EulerRoundTripAllOrders) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  for (const char* name : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const EulerOrder order = EulerOrder::parse(name);
    EXPECT_EQ(order.name(), name);
    for (int i = 0; i < 200; ++i) {
      const Quat q = random_quat(rng);
      const Quat back = quat_from_euler(quat_to_euler(q, order), order);
      EXPECT_LT(angle_between(q, back), 1e-4f) << name;
    }
  }
}

TEST(Math, EulerMatchesAxisProductInListedOrder) {
  // ZYX means Rz(a0) * Ry(a1) * Rx(a2), as BVH channels "Zrotation Yrotation Xrotation".
  const Vec3 a(0.3f, -0.7f, 1.1f);
  const Quat expect = Quat(Eigen::AngleAxisf(a[0], Vec3::UnitZ())) * Quat(Eigen::AngleAxisf(a[1], Vec3::UnitY())) *
                      Quat(Eigen::AngleAxisf(a[2], Vec3::UnitX()));
  EXPECT_LT(angle_between(quat_from_euler(a, EulerOrder::parse("ZYX")), expect), 1e-6f);
  const Vec3 e = quat_to_euler(expect, EulerOrder::parse("ZYX"));
  EXPECT_NEAR(e[0], a[0], 1e-5f);
  EXPECT_NEAR(e[1], a[1], 1e-5f);
  EXPECT_NEAR(e[2], a[2], 1e-5f);
}

TEST(Math, EulerGimbalLockStillReproducesRotation) {
  const EulerOrder order = EulerOrder::parse("ZYX");
  const Quat q = quat_from_euler(Vec3(0.4f, 1.5707963f, -0.2f), order);
  EXPECT_LT(angle_between(quat_from_euler(quat_to_euler(q, order), order), q), 1e-3f);
}

TEST(Math, EulerOrderRejectsBadText) {
  EXPECT_THROW(EulerOrder::parse("ZZX"), std::exception);
  EXPECT_THROW(EulerOrder::parse("AB"), std::exception);
}

TEST(Math, SixDRoundTripAndOrthonormalisation) {
  std::mt19937 rng(2);
  for (int i = 0; i < 100; ++i) {
    const Quat q = random_quat(rng);
    EXPECT_LT(angle_between(quat_from_6d(quat_to_6d(q)), q), 1e-5f);
  }
  Mat32 m = quat_to_6d(Quat::Identity());
  m.col(1) += Vec3(0.3f, 0.0f, 0.0f);  // not orthogonal: Gram-Schmidt must recover identity
  m.col(0) *= 2.0f;
  EXPECT_LT(angle_between(quat_from_6d(m), Quat::Identity()), 1e-6f);
}

TEST(Math, ScaledAngleAxisRoundTripAndValue) {
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Quat q = quat_abs(random_quat(rng));
    EXPECT_LT(angle_between(quat_from_scaled_angle_axis(quat_to_scaled_angle_axis(q)), q), 1e-5f);
  }
  const Vec3 v = quat_to_scaled_angle_axis(Quat(Eigen::AngleAxisf(0.5f, Vec3::UnitY())));
  EXPECT_NEAR(v.y(), 0.5f, 1e-6f);
  EXPECT_NEAR(v.x(), 0.0f, 1e-6f);
  EXPECT_TRUE(quat_to_scaled_angle_axis(Quat::Identity()).isZero(1e-9f));
}

TEST(Math, SlerpTakesTheShortPath) {
  const Quat a = Quat(Eigen::AngleAxisf(0.2f, Vec3::UnitY()));
  Quat b = Quat(Eigen::AngleAxisf(0.6f, Vec3::UnitY()));
  b.coeffs() *= -1.0f;  // same rotation, other hemisphere
  const Quat mid = quat_slerp(a, b, 0.5f);
  EXPECT_LT(angle_between(mid, Quat(Eigen::AngleAxisf(0.4f, Vec3::UnitY()))), 1e-5f);
}

TEST(Math, BetweenAndYaw) {
  const Vec3 from = Vec3(1, 2, 3).normalized(), to = Vec3(-2, 0.5f, 1).normalized();
  EXPECT_LT((quat_between(from, to) * from - to).norm(), 1e-5f);
  EXPECT_LT((quat_yaw(0.5f * 3.14159265f) * Vec3::UnitZ() - Vec3::UnitX()).norm(), 1e-6f);
  EXPECT_NEAR(yaw_of(Vec3(1, 0, 0)), 0.5f * 3.14159265f, 1e-6f);
}

TEST(Math, FromAxesMapsAxisExactly) {
  const Vec3 la = Vec3(1, 0.1f, 0).normalized(), lh(0, 1, 0);
  const Vec3 wa = Vec3(0.2f, -1, 0.3f).normalized(), wh(0, 0, 1);
  const Quat q = quat_from_axes(la, lh, wa, wh);
  EXPECT_LT((q * la - wa).norm(), 1e-6f);
  EXPECT_GT((q * lh).dot(wh), 0.9f);
}

TEST(Math, ForwardKinematicsVelocityMatchesFiniteDifference) {
  // A 3-bone chain with time-varying local transforms: FK velocities must equal
  // the finite difference of FK positions.
  const std::vector<int> parents = {-1, 0, 1};
  auto pose = [](float t, Vec3* p, Quat* r) {
    p[0] = Vec3(t, 1.0f, 0.5f * t);
    r[0] = Quat(Eigen::AngleAxisf(0.7f * t, Vec3::UnitY()));
    p[1] = Vec3(0.0f, 0.5f, 0.0f);
    r[1] = Quat(Eigen::AngleAxisf(1.3f * t, Vec3::UnitX()));
    p[2] = Vec3(0.3f + 0.1f * t, 0.0f, 0.0f);
    r[2] = Quat(Eigen::AngleAxisf(-0.4f * t, Vec3::UnitZ()));
  };
  const float t = 0.3f, h = 1e-3f;
  Vec3 p[3], pa[3], pb[3];
  Quat r[3], ra[3], rb[3];
  pose(t, p, r);
  pose(t - h, pa, ra);
  pose(t + h, pb, rb);
  Vec3 lv[3], la[3];
  for (int j = 0; j < 3; ++j) {
    lv[j] = (pb[j] - pa[j]) / (2 * h);
    la[j] = quat_to_scaled_angle_axis(rb[j] * ra[j].conjugate()) / (2 * h);
  }
  Vec3 wp[3], wv[3], wav[3], wpa[3], wpb[3];
  Quat wr[3], wra[3], wrb[3];
  forward_kinematics_velocity(parents, p, r, lv, la, wp, wr, wv, wav);
  forward_kinematics(parents, pa, ra, wpa, wra);
  forward_kinematics(parents, pb, rb, wpb, wrb);
  for (int j = 0; j < 3; ++j) {
    EXPECT_LT((wv[j] - (wpb[j] - wpa[j]) / (2 * h)).norm(), 2e-2f) << j;
    EXPECT_LT((wav[j] - quat_to_scaled_angle_axis(wrb[j] * wra[j].conjugate()) / (2 * h)).norm(), 2e-2f) << j;
  }
  Vec3 lp[3];
  Quat lr[3];
  inverse_kinematics(parents, wp, wr, lp, lr);
  for (int j = 0; j < 3; ++j) {
    EXPECT_LT((lp[j] - p[j]).norm(), 1e-5f);
    EXPECT_LT(angle_between(lr[j], r[j]), 1e-4f);
  }
}

}  // namespace
}  // namespace trajaug
