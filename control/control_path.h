#pragma once
// The control path x(s) (paper §3.2 "Control Path", Figure 2b): control
// segments stitched end to start, each rigidly rotated and translated so that
// its start point is the previous segment's end point and its start tangent
// the previous end tangent (C1 at every joint), then parameterised by arc
// length s in metres.
//
// The arc-length table samples every segment densely in its spline parameter u
// (steps of at most `sample_step_m`) and integrates |x'(u)| over each step
// (3-point Gauss-Legendre), so s(u) is accurate to ~1e-9 m per step. x(s) finds
// the step by binary search, interpolates u linearly inside it and evaluates
// the spline exactly, so positions lie on the curve and |x(s + ds) - x(s)|
// equals ds up to the chord/arc difference.
//
// A class because the table is an invariant (ascending s, one row per sample,
// consecutive rows of one segment); append() keeps it. Not thread-safe to
// append while reading; reading from several threads is fine.

#include <vector>

#include "control/control_segment.h"

namespace trajaug {

class ControlPath {
 public:
  // A segment as placed in the path: world(p) = R(rotation_rad) * p + offset.
  struct Placed {
    ControlSegment segment;  // the raw segment, x1 at the origin
    double rotation_rad = 0.0;
    double cos_r = 1.0, sin_r = 0.0;
    Vec2d offset_m = Vec2d::Zero();
    double s_start_m = 0.0, s_end_m = 0.0;  // arc length at its start and end

    Vec2d to_world(const Vec2d& p) const {
      return Vec2d(cos_r * p.x() - sin_r * p.y(), sin_r * p.x() + cos_r * p.y()) + offset_m;
    }
    Vec2d rotate(const Vec2d& v) const { return Vec2d(cos_r * v.x() - sin_r * v.y(), sin_r * v.x() + cos_r * v.y()); }
    Vec2d start_m() const { return to_world(segment.position(0.0)); }
    Vec2d end_m() const { return to_world(segment.position(segment.length_param())); }
    Vec2d start_tangent() const { return rotate(segment.start_tangent()); }
    Vec2d end_tangent() const { return rotate(segment.end_tangent()); }
  };

  // sample_step_m > 0: the largest step in u between table rows.
  explicit ControlPath(double sample_step_m = 0.01);

  // Stitches `raw` to the end of the path. The first segment is placed as it
  // is (start at the origin, its own start tangent).
  void append(const ControlSegment& raw);

  int num_segments() const { return static_cast<int>(placed_.size()); }
  const Placed& placed(int k) const { return placed_[static_cast<size_t>(k)]; }
  const std::vector<Placed>& segments() const { return placed_; }
  double length_m() const { return table_s_.empty() ? 0.0 : table_s_.back(); }
  size_t table_size() const { return table_s_.size(); }

  // x(s) and the unit tangent at s; s is clamped to [0, length_m()]. The path
  // must hold a segment. Where x'(u) vanishes (a cusp) the tangent is the
  // direction of the table step that holds s.
  Vec2d position(double s_m) const;
  Vec2d tangent(double s_m) const;
  // Which segment holds s (the later one at a joint).
  int segment_at(double s_m) const;

 private:
  struct Locus {
    int segment;
    double u;
    size_t row;  // the table step [row, row + 1] that holds s
  };
  Locus locate(double s_m) const;

  double sample_step_m_;
  std::vector<Placed> placed_;
  // One row per sample: arc length, spline parameter and segment.
  std::vector<double> table_s_;
  std::vector<double> table_u_;
  std::vector<int> table_segment_;
};

}  // namespace trajaug
