#include "control/control_path.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "motion/error.h"

namespace trajaug {

namespace {

// Arc length of the raw segment over [a, b] by 3-point Gauss-Legendre on |x'(u)|.
double arc_length(const ControlSegment& c, double a, double b) {
  const double half = 0.5 * (b - a), mid = 0.5 * (a + b);
  const double k = 0.7745966692414833770359 * half;  // sqrt(3/5)
  return half * (5.0 / 9.0 * c.derivative(mid - k).norm() + 8.0 / 9.0 * c.derivative(mid).norm() +
                 5.0 / 9.0 * c.derivative(mid + k).norm());
}

}  // namespace

ControlPath::ControlPath(double sample_step_m) : sample_step_m_(sample_step_m) {
  if (!(sample_step_m > 0.0) || !std::isfinite(sample_step_m)) {
    fail("control path: sample step {} m must be a positive number", sample_step_m);
  }
}

void ControlPath::append(const ControlSegment& raw) {
  Placed p;
  p.segment = raw;
  if (!placed_.empty()) {
    // Rigid motion that puts the raw start (the origin) on the previous end and
    // turns the raw start tangent onto the previous end tangent.
    const Placed& prev = placed_.back();
    const Vec2d t_prev = prev.end_tangent();
    const Vec2d t_raw = raw.start_tangent();
    p.rotation_rad = std::atan2(t_prev.y(), t_prev.x()) - std::atan2(t_raw.y(), t_raw.x());
    p.cos_r = std::cos(p.rotation_rad);
    p.sin_r = std::sin(p.rotation_rad);
    p.offset_m = prev.end_m() - p.rotate(raw.x1);
  }
  p.s_start_m = length_m();
  const int k = num_segments();

  // Rows: u = 0, then each spline piece cut into equal steps of at most sample_step_m.
  double s = p.s_start_m;
  table_s_.push_back(s);
  table_u_.push_back(0.0);
  table_segment_.push_back(k);
  const double piece_start[2] = {0.0, raw.h0_m};
  const double piece_len[2] = {raw.h0_m, raw.h1_m};
  for (int piece = 0; piece < 2; ++piece) {
    const int n = std::max(8, static_cast<int>(std::ceil(piece_len[piece] / sample_step_m_)));
    double u_prev = piece_start[piece];
    for (int j = 1; j <= n; ++j) {
      const double u = (j == n) ? piece_start[piece] + piece_len[piece] : piece_start[piece] + piece_len[piece] * j / n;
      s += arc_length(raw, u_prev, u);
      table_s_.push_back(s);
      table_u_.push_back(u);
      table_segment_.push_back(k);
      u_prev = u;
    }
  }
  p.s_end_m = s;
  placed_.push_back(p);
}

ControlPath::Locus ControlPath::locate(double s_m) const {
  assert(table_s_.size() >= 2);
  const double s = std::clamp(s_m, 0.0, length_m());
  // The step [row, row + 1] with table_s_[row] <= s < table_s_[row + 1]; the
  // zero-length step between two segments' rows is never chosen.
  size_t row = static_cast<size_t>(std::upper_bound(table_s_.begin(), table_s_.end(), s) - table_s_.begin());
  row = std::min(row == 0 ? 0 : row - 1, table_s_.size() - 2);
  const int k = table_segment_[row + 1];
  const ControlSegment& c = placed_[static_cast<size_t>(k)].segment;
  const double s0 = table_s_[row], s1 = table_s_[row + 1];
  const double u0 = table_segment_[row] == k ? table_u_[row] : 0.0;
  const double u1 = table_u_[row + 1];
  double u = s1 > s0 ? u0 + (u1 - u0) * (s - s0) / (s1 - s0) : u0;
  // Two Newton steps on  s0 + arc(u0, u) = s  make u exact (the linear guess is
  // off where |x'| varies inside the step).
  for (int it = 0; it < 2; ++it) {
    const double speed = c.derivative(u).norm();
    if (speed < 1e-9) break;
    u = std::clamp(u - (s0 + arc_length(c, u0, u) - s) / speed, u0, u1);
  }
  return {k, u, row};
}

Vec2d ControlPath::position(double s_m) const {
  const Locus l = locate(s_m);
  const Placed& p = placed_[static_cast<size_t>(l.segment)];
  return p.to_world(p.segment.position(l.u));
}

Vec2d ControlPath::tangent(double s_m) const {
  const Locus l = locate(s_m);
  const Placed& p = placed_[static_cast<size_t>(l.segment)];
  const Vec2d d = p.rotate(p.segment.derivative(l.u));
  if (d.norm() > 1e-9) return d.normalized();
  const Vec2d a = p.segment.position(table_segment_[l.row] == l.segment ? table_u_[l.row] : 0.0);
  const Vec2d b = p.segment.position(table_u_[l.row + 1]);
  return p.rotate(b - a).normalized();
}

int ControlPath::segment_at(double s_m) const { return locate(s_m).segment; }

}  // namespace trajaug
