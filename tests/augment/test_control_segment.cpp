#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "control/control_segment.h"
#include "motion/math.h"

namespace trajaug {
namespace {

// Chi-square critical value at p = 0.001 for 11 degrees of freedom (12 bins).
constexpr double kChi2Df11P001 = 31.264;

double chi_square(const std::vector<int>& counts, double expected) {
  double x = 0.0;
  for (int c : counts) x += (c - expected) * (c - expected) / expected;
  return x;
}

std::vector<ControlSegment> draw(int n, uint64_t seed, const SegmentRadii& radii = {}) {
  Random rng(seed);
  std::vector<ControlSegment> out;
  for (int i = 0; i < n; ++i) out.push_back(sample_control_segment(radii, rng));
  return out;
}

// Curvature |x' x x''| / |x'|^3 with x'' by central differences.
double curvature(const ControlSegment& c, double u) {
  const double h = 1e-5;
  const Vec2d d1 = c.derivative(u);
  const Vec2d d2 = (c.derivative(u + h) - c.derivative(u - h)) / (2.0 * h);
  return std::abs(d1.x() * d2.y() - d1.y() * d2.x()) / std::pow(d1.norm(), 3.0);
}

TEST(ControlSegment, RadiiStayInsideTheirRanges) {
  const SegmentRadii radii{1.0, 3.0, 0.2, 5.0};
  double r1_lo = 1e9, r1_hi = -1e9, r2_lo = 1e9, r2_hi = -1e9;
  for (const ControlSegment& c : draw(5000, 11, radii)) {
    ASSERT_GE(c.r1_m, radii.r1_min_m);
    ASSERT_LE(c.r1_m, radii.r1_max_m);
    ASSERT_GE(c.r2_m, radii.r2_min_m);
    ASSERT_LE(c.r2_m, radii.r2_max_m);
    ASSERT_NEAR(c.x2.norm(), c.r1_m, 1e-12);
    ASSERT_NEAR(c.x3.norm(), c.r2_m, 1e-12);
    ASSERT_EQ(c.x1, Vec2d::Zero());
    r1_lo = std::min(r1_lo, c.r1_m), r1_hi = std::max(r1_hi, c.r1_m);
    r2_lo = std::min(r2_lo, c.r2_m), r2_hi = std::max(r2_hi, c.r2_m);
  }
  // The draws fill the bands, not a corner of them.
  EXPECT_LT(r1_lo, 1.01);
  EXPECT_GT(r1_hi, 2.99);
  EXPECT_LT(r2_lo, 0.21);
  EXPECT_GT(r2_hi, 4.99);
}

TEST(ControlSegment, ScaledRadiiFollowW) {
  const double w = 2.5;
  const SegmentRadii radii{1.0 * w, 3.0 * w, 0.2 * w, 5.0 * w};
  for (const ControlSegment& c : draw(1000, 5, radii)) {
    ASSERT_GE(c.r1_m, 2.5);
    ASSERT_LE(c.r1_m, 7.5);
    ASSERT_GE(c.r2_m, 0.5);
    ASSERT_LE(c.r2_m, 12.5);
  }
}

TEST(ControlSegment, AnglesAndRadiiAreUniform) {
  const int n = 5000, bins = 12;
  std::vector<int> t1(bins), t2(bins), r1(bins), r2(bins);
  for (const ControlSegment& c : draw(n, 3)) {
    ASSERT_GE(c.theta1_rad, 0.0);
    ASSERT_LT(c.theta1_rad, kTwoPi);
    ASSERT_GE(c.theta2_rad, 0.0);
    ASSERT_LT(c.theta2_rad, kTwoPi);
    ++t1[std::min(bins - 1, static_cast<int>(c.theta1_rad / kTwoPi * bins))];
    ++t2[std::min(bins - 1, static_cast<int>(c.theta2_rad / kTwoPi * bins))];
    ++r1[std::min(bins - 1, static_cast<int>((c.r1_m - 1.0) / 2.0 * bins))];
    ++r2[std::min(bins - 1, static_cast<int>((c.r2_m - 0.2) / 4.8 * bins))];
    // The polar draws are where the points are.
    ASSERT_NEAR(std::atan2(c.x2.y(), c.x2.x()), std::remainder(c.theta1_rad, kTwoPi), 1e-9);
  }
  const double expected = static_cast<double>(n) / bins;
  EXPECT_LT(chi_square(t1, expected), kChi2Df11P001);
  EXPECT_LT(chi_square(t2, expected), kChi2Df11P001);
  EXPECT_LT(chi_square(r1, expected), kChi2Df11P001);
  EXPECT_LT(chi_square(r2, expected), kChi2Df11P001);
}

// Chi-square critical value at p = 0.001 for 15 degrees of freedom (16 cells).
constexpr double kChi2Df15P001 = 37.697;

// The two polar draws are independent (the paper draws x2 and x3 on their own
// circles): the joint histogram of (theta1, theta2) over 4 x 4 quadrant cells
// is uniform. Uniform marginals alone (the test above) would pass a sampler
// that derived theta2 from theta1.
TEST(ControlSegment, TheTwoAnglesAreDrawnIndependently) {
  const int n = 8000, bins = 4;
  std::vector<int> joint(bins * bins);
  for (const ControlSegment& c : draw(n, 17)) {
    const int a = std::min(bins - 1, static_cast<int>(c.theta1_rad / kTwoPi * bins));
    const int b = std::min(bins - 1, static_cast<int>(c.theta2_rad / kTwoPi * bins));
    ++joint[a * bins + b];
  }
  EXPECT_LT(chi_square(joint, static_cast<double>(n) / (bins * bins)), kChi2Df15P001);
}

TEST(ControlSegment, SplinePassesThroughThePointsC2AndNatural) {
  for (const ControlSegment& c : draw(200, 9)) {
    ASSERT_LT((c.position(0.0) - c.x1).norm(), 1e-12);
    ASSERT_LT((c.position(c.h0_m) - c.x2).norm(), 1e-12);
    ASSERT_LT((c.position(c.length_param()) - c.x3).norm(), 1e-12);
    const double e = 1e-7;
    // C1 and C2 at x2.
    ASSERT_LT((c.derivative(c.h0_m - e) - c.derivative(c.h0_m + e)).norm(), 1e-5);
    const double h = 1e-4;
    const Vec2d left = (c.derivative(c.h0_m - h) - c.derivative(c.h0_m - 2 * h)) / h;
    const Vec2d right = (c.derivative(c.h0_m + 2 * h) - c.derivative(c.h0_m + h)) / h;
    ASSERT_LT((left - right).norm(), 1e-2 * (1.0 + c.m1.norm()));
    // Natural ends: x'' = 0 at x1 and x3.
    ASSERT_LT(((c.derivative(h) - c.derivative(0.0)) / h).norm(), 1e-2 * (1.0 + c.m1.norm()));
    const double L = c.length_param();
    ASSERT_LT(((c.derivative(L) - c.derivative(L - h)) / h).norm(), 1e-2 * (1.0 + c.m1.norm()));
    // The derivative is the derivative of the position.
    const double u = 0.37 * L;
    ASSERT_LT(((c.position(u + 1e-6) - c.position(u - 1e-6)) / 2e-6 - c.derivative(u)).norm(), 1e-5);
    // End tangents never vanish with chord-length parameters.
    ASSERT_GE(c.derivative(0.0).norm(), 1.0 - 1e-12);
    ASSERT_GE(c.derivative(L).norm(), 1.0 - 1e-12);
  }
}

TEST(ControlSegment, FoldBackGivesASharpTurnNearX2) {
  // x3 behind x2 (as seen from x1): the curve must reverse near x2.
  const ControlSegment fold = ControlSegment::from_polar(0.0, 2.0, 0.15, 1.0);
  // x3 ahead and to the side: a gentle bend.
  const ControlSegment open = ControlSegment::from_polar(0.0, 2.0, 0.35, 4.5);
  auto peak = [](const ControlSegment& c, double* where_u) {
    double best = 0.0;
    for (int j = 1; j < 2000; ++j) {
      const double u = c.length_param() * j / 2000.0;
      const double k = curvature(c, u);
      if (k > best) best = k, *where_u = u;
    }
    return best;
  };
  double u_fold = 0.0, u_open = 0.0;
  const double k_fold = peak(fold, &u_fold);
  const double k_open = peak(open, &u_open);
  EXPECT_GT(k_fold, 10.0 * k_open);
  EXPECT_LT((fold.position(u_fold) - fold.x2).norm(), 0.5);
}

TEST(ControlSegment, SameSeedSameSegments) {
  const auto a = draw(50, 42), b = draw(50, 42), c = draw(50, 43);
  bool differ = false;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].x2, b[i].x2);
    ASSERT_EQ(a[i].x3, b[i].x3);
    differ = differ || a[i].x2 != c[i].x2;
  }
  EXPECT_TRUE(differ);
  EXPECT_NE(mix_seed(1, 0), mix_seed(1, 1));
}

}  // namespace
}  // namespace trajaug
