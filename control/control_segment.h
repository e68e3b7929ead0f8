#pragma once
// One control segment (paper §3.2 "Control Segments Using Splines", Eq. (1)):
// three points on the ground plane, x1 at the origin, x2 at angle theta1 and
// radius r1, x3 at angle theta2 and radius r2, and a cubic spline through them.
//
// The spline is a natural cubic spline (second derivative zero at x1 and x3,
// C2 at x2) parameterised by chord length: u runs over [0, h0 + h1] with
// h0 = |x2 - x1|, h1 = |x3 - x2|, u = 0 at x1, u = h0 at x2, u = h0 + h1 at x3.
// When x1-x2-x3 fold back (x3 lies behind x2 as seen from x1) the curve has to
// reverse near x2 and makes a sharp turn there; when they open out it is a long
// smooth bend, which is the mix of turning rates the paper asks for. The end
// tangents never vanish (|x'(0)|, |x'(h0 + h1)| >= 1 with chord-length
// parameters), so stitching by tangent is always defined; inside the segment
// x'(u) may come close to zero at a fold-back (a cusp-like turn).
//
// Units: metres in a 2-D ground frame (x, y); ControlPath maps y to world z.

#include <cstdint>
#include <random>

#include <Eigen/Core>

#include "motion/random.h"

namespace trajaug {

using Vec2d = Eigen::Vector2d;

// Eq. (2) in metres (already multiplied by the scale w).
struct SegmentRadii {
  double r1_min_m = 1.0, r1_max_m = 3.0;
  double r2_min_m = 0.2, r2_max_m = 5.0;
};

struct ControlSegment {
  // Eq. (1): the draws, kept for plots and tests.
  double theta1_rad = 0.0, r1_m = 1.0;
  double theta2_rad = 0.0, r2_m = 1.0;
  Vec2d x1 = Vec2d::Zero(), x2 = Vec2d::Zero(), x3 = Vec2d::Zero();
  // Chord lengths and the natural spline's second derivative at x2 (per axis).
  double h0_m = 0.0, h1_m = 0.0;
  Vec2d m1 = Vec2d::Zero();

  // Builds x1..x3 and the spline coefficients from the four draws. The points
  // must be distinct (h0, h1 > 0); the sampler guarantees it.
  static ControlSegment from_polar(double theta1_rad, double r1_m, double theta2_rad, double r2_m);

  double length_param() const { return h0_m + h1_m; }  // the end of u
  // Position and first derivative at u, clamped to [0, length_param()].
  Vec2d position(double u) const;
  Vec2d derivative(double u) const;
  Vec2d start_tangent() const { return derivative(0.0).normalized(); }
  Vec2d end_tangent() const { return derivative(length_param()).normalized(); }
};

// Draws one segment: theta_i ~ U[0, 2pi), r_i ~ U[r_i_min, r_i_max] (Eq. (1)),
// four draws in the order theta1, r1, theta2, r2. In the measure-zero case that
// x3 falls within 1e-6 m of x2 the pair (theta2, r2) is drawn again.
ControlSegment sample_control_segment(const SegmentRadii& radii, Random& rng);

}  // namespace trajaug
