#include "eval/responsiveness.h"

#include <algorithm>
#include <cmath>

#include "motion/error.h"
#include "motion/math.h"

namespace trajaug {

namespace {

double wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}

double stick_heading(const ControlInput& in) { return std::atan2(in.stick.x(), in.stick.z()); }
bool stick_live(const ControlInput& in) { return std::hypot(in.stick.x(), in.stick.z()) >= 0.2; }

}  // namespace

void ResponsivenessOptions::validate() const {
  if (!(travel_window_s > 0.0 && travel_window_s <= 2.0)) fail("responsiveness: travel_window_s {} not in (0, 2]", travel_window_s);
  if (!(min_speed_mps >= 0.0 && min_speed_mps < 10.0)) fail("responsiveness: min_speed_mps {} not in [0, 10)", min_speed_mps);
  if (!(max_delay_s > 0.0 && max_delay_s <= 30.0)) fail("responsiveness: max_delay_s {} not in (0, 30]", max_delay_s);
  if (!(apex_after_completion_s >= 0.0 && apex_after_completion_s <= 5.0)) {
    fail("responsiveness: apex_after_completion_s {} not in [0, 5]", apex_after_completion_s);
  }
  if (!(max_gap_s > 0.0 && max_gap_s <= 5.0)) fail("responsiveness: max_gap_s {} not in (0, 5]", max_gap_s);
  if (!(complete_within_deg > 0.0 && complete_within_deg < 180.0)) {
    fail("responsiveness: complete_within_deg {} not in (0, 180)", complete_within_deg);
  }
}

Responsiveness responsiveness(const ControlTrajectory& c, const std::vector<TestTurn>& turns,
                              const std::vector<Vec3>& root, const ResponsivenessOptions& o) {
  o.validate();
  const int n = c.num_frames();
  if (static_cast<int>(root.size()) != n) fail("responsiveness: {} root positions for {} control frames", root.size(), n);
  for (int f = 0; f < n; ++f) {
    if (!root[f].allFinite()) fail("responsiveness: root position of frame {} is not finite", f);
  }
  const double fps = c.fps;
  const int k = std::max(1, static_cast<int>(std::lround(o.travel_window_s * fps / 2.0)));
  // Direction of travel (heading of the displacement f-k -> f+k) where fast enough.
  std::vector<double> travel(n, 0.0);
  std::vector<uint8_t> moving(n, 0);
  for (int f = 0; f < n; ++f) {
    const int a = std::max(0, f - k), b = std::min(n - 1, f + k);
    if (b == a) continue;
    const Vec3 d = root[b] - root[a];
    const double speed = std::hypot(d.x(), d.z()) * fps / (b - a);
    if (speed < o.min_speed_mps) continue;
    travel[f] = std::atan2(d.x(), d.z());
    moving[f] = 1;
  }
  // |angular rate| at frame f (rad/s) of a heading signal defined on some
  // frames: the change since the last defined frame (at most max_gap_s back)
  // over the time between them. A turn made through a near-stop (a reversal
  // that slows under min_speed_mps) keeps its heading change, spread over the gap.
  const int max_gap = std::max(1, static_cast<int>(std::lround(o.max_gap_s * fps)));
  auto rate_series = [&](auto heading, auto live) {
    std::vector<double> r(n, 0.0);
    int prev = -1;
    for (int f = 0; f < n; ++f) {
      if (!live(f)) continue;
      if (prev >= 0 && f - prev <= max_gap) r[f] = std::abs(wrap(heading(f) - heading(prev))) * fps / (f - prev);
      prev = f;
    }
    return r;
  };
  const std::vector<double> stick_rate =
      rate_series([&](int f) { return stick_heading(c.inputs[f]); }, [&](int f) { return stick_live(c.inputs[f]); });
  const std::vector<double> travel_rate = rate_series([&](int f) { return travel[f]; }, [&](int f) { return moving[f] != 0; });

  Responsiveness out;
  const double tolerance = o.complete_within_deg * kPi / 180.0;
  for (size_t i = 0; i < turns.size(); ++i) {
    const TestTurn& t = turns[i];
    if (t.start < 0 || t.end > n || t.end <= t.start) fail("responsiveness: turn {} [{}, {}) outside 0..{}", i, t.start, t.end, n);
    TurnResponse r;
    double best = -1.0;
    for (int f = t.start; f < t.end; ++f) {
      const double w = stick_rate[f];
      if (w > best) best = w, r.stick_apex = f;
    }
    const int last_stick = t.end - 1;
    const double target = stick_heading(c.inputs[last_stick]);
    int stop = std::min(n, r.stick_apex + static_cast<int>(std::lround(o.max_delay_s * fps)) + 1);
    if (i + 1 < turns.size()) stop = std::min(stop, turns[i + 1].start);
    for (int f = r.stick_apex; f < stop; ++f) {
      if (moving[f] && std::abs(wrap(travel[f] - target)) <= tolerance) {
        r.completed_at = f;
        break;
      }
    }
    if (r.completed_at >= 0) {
      // The apex may fall a little after the direction first comes within the
      // tolerance (a 90° turn is within 30° after 60°): search a little past it.
      const int last = std::min(stop - 1, r.completed_at + static_cast<int>(std::lround(o.apex_after_completion_s * fps)));
      double peak = -1.0;
      for (int f = r.stick_apex; f <= last; ++f) {
        const double w = travel_rate[f];
        if (w > peak) peak = w, r.motion_apex = f;
      }
      r.completed = true;
      r.delay_s = (r.motion_apex - r.stick_apex) / fps;
      out.mean_delay_s += r.delay_s;
      ++out.completed;
    } else {
      ++out.not_completed;
    }
    out.per_turn.push_back(r);
  }
  out.turns = static_cast<int>(turns.size());
  if (out.completed > 0) out.mean_delay_s /= out.completed;
  return out;
}

}  // namespace trajaug
