#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "control/control_path.h"
#include "motion/error.h"

namespace trajaug {
namespace {

ControlPath make_path(int k, uint64_t seed, double step = 0.01) {
  Random rng(seed);
  ControlPath p(step);
  for (int i = 0; i < k; ++i) p.append(sample_control_segment(SegmentRadii{}, rng));
  return p;
}

TEST(ControlPath, StitchedContinuousInPositionAndTangentAtEveryJoint) {
  const ControlPath p = make_path(200, 7);
  ASSERT_EQ(p.num_segments(), 200);
  EXPECT_EQ(p.placed(0).start_m(), Vec2d::Zero());
  for (int k = 0; k + 1 < p.num_segments(); ++k) {
    const auto& a = p.placed(k);
    const auto& b = p.placed(k + 1);
    ASSERT_LT((a.end_m() - b.start_m()).norm(), 1e-4) << "joint " << k;
    ASSERT_LT((a.end_tangent() - b.start_tangent()).norm(), 1e-4) << "joint " << k;
    ASSERT_NEAR(a.s_end_m, b.s_start_m, 1e-12);
    // The same through x(s) and its tangent on either side of the joint.
    const double s = a.s_end_m;
    ASSERT_LT((p.position(s - 1e-9) - p.position(s + 1e-9)).norm(), 1e-4);
    ASSERT_LT((p.tangent(s - 1e-7) - p.tangent(s + 1e-7)).norm(), 1e-4) << "joint " << k;
  }
}

// Stitching moves each raw segment rigidly (a rotation and a translation, no
// scale, no mirror): through the path, each placed segment keeps its raw
// chord, arc length and signed turn; the first is placed as it is.
TEST(ControlPath, EachSegmentIsPlacedByARigidMotion) {
  const ControlPath p = make_path(50, 7);
  auto cross = [](const Vec2d& a, const Vec2d& b) { return a.x() * b.y() - a.y() * b.x(); };
  EXPECT_LT((p.position(p.placed(0).s_end_m) - p.placed(0).segment.x3).norm(), 1e-6);
  int moved = 0;
  for (int k = 0; k < p.num_segments(); ++k) {
    const auto& pl = p.placed(k);
    const ControlSegment& raw = pl.segment;
    const double s0 = pl.s_start_m, s1 = pl.s_end_m;
    // The chord from start to end, and the arc length (a brute-force polyline of the raw segment).
    ASSERT_NEAR((p.position(s1) - p.position(s0)).norm(), (raw.x3 - raw.x1).norm(), 1e-6) << "segment " << k;
    double arc = 0.0;
    const int n = 20000;
    for (int j = 1; j <= n; ++j) {
      arc += (raw.position(raw.length_param() * j / n) - raw.position(raw.length_param() * (j - 1) / n)).norm();
    }
    ASSERT_NEAR(s1 - s0, arc, 1e-5 * arc) << "segment " << k;
    // The signed turn from the start to the end tangent (a mirror flips its sign).
    const Vec2d t0 = p.tangent(s0 + 1e-6), t1 = p.tangent(s1 - 1e-6);
    const double turn = std::atan2(cross(t0, t1), t0.dot(t1));
    const double raw_turn = std::atan2(cross(raw.start_tangent(), raw.end_tangent()), raw.start_tangent().dot(raw.end_tangent()));
    ASSERT_NEAR(std::remainder(turn - raw_turn, 6.283185307179586), 0.0, 1e-3) << "segment " << k;
    moved += k > 0 && (pl.start_m() - raw.x1).norm() > 1e-3;
  }
  EXPECT_GE(moved, 45);  // the segments really were moved off the origin
}

TEST(ControlPath, ArcLengthParameterisation) {
  const ControlPath p = make_path(40, 3);
  const double ds = 1e-3;
  Random rng(99);
  int worse = 0;
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    const double s = rng.uniform(0.0, p.length_m() - ds);
    const double chord = (p.position(s + ds) - p.position(s)).norm();
    ASSERT_LE(chord, ds * (1.0 + 1e-6));          // a chord is never longer than its arc
    worse += chord < ds * (1.0 - 1e-4);           // only at the tightest turns
    ASSERT_GT(chord, ds * 0.5);
  }
  EXPECT_LT(worse, n / 100);
  // A coarser step: the sum of chords approaches the arc length.
  double sum = 0.0;
  const int steps = static_cast<int>(p.length_m() / 0.01);
  for (int j = 0; j < steps; ++j) sum += (p.position((j + 1) * 0.01) - p.position(j * 0.01)).norm();
  EXPECT_NEAR(sum, steps * 0.01, 1e-3 * steps * 0.01);
}

TEST(ControlPath, TotalLengthMatchesABruteForcePolyline) {
  const ControlPath p = make_path(20, 5);
  double oracle = 0.0;
  for (int k = 0; k < p.num_segments(); ++k) {
    const ControlSegment& c = p.placed(k).segment;
    const int n = 200000;
    Vec2d prev = c.position(0.0);
    for (int j = 1; j <= n; ++j) {
      const Vec2d q = c.position(c.length_param() * j / n);
      oracle += (q - prev).norm();
      prev = q;
    }
  }
  EXPECT_NEAR(p.length_m(), oracle, 1e-6 * oracle);
}

TEST(ControlPath, PositionsLieOnTheSegmentsAndTangentsFollowThem) {
  const ControlPath p = make_path(30, 11);
  for (int k = 0; k < p.num_segments(); ++k) {
    const auto& pl = p.placed(k);
    ASSERT_LT((p.position(pl.s_start_m) - pl.start_m()).norm(), 1e-9);
    ASSERT_EQ(p.segment_at(0.5 * (pl.s_start_m + pl.s_end_m)), k);
  }
  Random rng(1);
  int agree = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double s = rng.uniform(1e-3, p.length_m() - 1e-3);
    const Vec2d fd = (p.position(s + 1e-5) - p.position(s - 1e-5)).normalized();
    ASSERT_NEAR(p.tangent(s).norm(), 1.0, 1e-9);
    agree += p.tangent(s).dot(fd) > 0.9999;
  }
  EXPECT_GT(agree, n * 99 / 100);
}

TEST(ControlPath, ClampsOutsideItsLength) {
  const ControlPath p = make_path(3, 2);
  EXPECT_EQ(p.position(-5.0), p.position(0.0));
  EXPECT_EQ(p.position(p.length_m() + 5.0), p.position(p.length_m()));
  EXPECT_LT((p.position(p.length_m()) - p.placed(2).end_m()).norm(), 1e-9);
}

TEST(ControlPath, RefusesABadSampleStep) {
  EXPECT_THROW(ControlPath(0.0), Error);
  EXPECT_THROW(ControlPath(-1.0), Error);
}

}  // namespace
}  // namespace trajaug
