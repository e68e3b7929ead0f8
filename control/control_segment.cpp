#include "control/control_segment.h"

#include <algorithm>
#include <cmath>

#include "motion/math.h"

namespace trajaug {

ControlSegment ControlSegment::from_polar(double theta1_rad, double r1_m, double theta2_rad, double r2_m) {
  ControlSegment c;
  c.theta1_rad = theta1_rad;
  c.r1_m = r1_m;
  c.theta2_rad = theta2_rad;
  c.r2_m = r2_m;
  // Eq. (1).
  c.x1 = Vec2d::Zero();
  c.x2 = Vec2d(std::cos(theta1_rad) * r1_m, std::sin(theta1_rad) * r1_m);
  c.x3 = Vec2d(std::cos(theta2_rad) * r2_m, std::sin(theta2_rad) * r2_m);
  c.h0_m = (c.x2 - c.x1).norm();
  c.h1_m = (c.x3 - c.x2).norm();
  // Natural end conditions (M0 = M2 = 0) leave one equation for M1:
  // 2 (h0 + h1) M1 = 6 ((x3 - x2) / h1 - (x2 - x1) / h0).
  c.m1 = 3.0 / (c.h0_m + c.h1_m) * ((c.x3 - c.x2) / c.h1_m - (c.x2 - c.x1) / c.h0_m);
  return c;
}

Vec2d ControlSegment::position(double u) const {
  u = std::clamp(u, 0.0, length_param());
  if (u <= h0_m) {
    const double t = u, h = h0_m;
    return m1 * (t * t * t / (6.0 * h)) + x1 * ((h - t) / h) + (x2 / h - m1 * (h / 6.0)) * t;
  }
  const double t = u - h0_m, h = h1_m, a = h - t;
  return m1 * (a * a * a / (6.0 * h)) + (x2 / h - m1 * (h / 6.0)) * a + x3 * (t / h);
}

Vec2d ControlSegment::derivative(double u) const {
  u = std::clamp(u, 0.0, length_param());
  if (u <= h0_m) {
    const double t = u, h = h0_m;
    return m1 * (t * t / (2.0 * h)) - x1 / h + (x2 / h - m1 * (h / 6.0));
  }
  const double t = u - h0_m, h = h1_m, a = h - t;
  return -m1 * (a * a / (2.0 * h)) - (x2 / h - m1 * (h / 6.0)) + x3 / h;
}

ControlSegment sample_control_segment(const SegmentRadii& radii, Random& rng) {
  const double theta1 = rng.uniform(0.0, kTwoPi);
  const double r1 = rng.uniform(radii.r1_min_m, radii.r1_max_m);
  const Vec2d x2(std::cos(theta1) * r1, std::sin(theta1) * r1);
  for (;;) {
    const double theta2 = rng.uniform(0.0, kTwoPi);
    const double r2 = rng.uniform(radii.r2_min_m, radii.r2_max_m);
    const Vec2d x3(std::cos(theta2) * r2, std::sin(theta2) * r2);
    if ((x3 - x2).norm() > 1e-6) return ControlSegment::from_polar(theta1, r1, theta2, r2);
  }
}

}  // namespace trajaug
