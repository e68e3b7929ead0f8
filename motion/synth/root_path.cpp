#include "motion/synth/root_path.h"

#include <algorithm>
#include <cmath>

#include "motion/math.h"
#include "motion/spring_exact.h"

namespace trajaug::synth {

namespace {

void shuffle(std::vector<Segment>& s, Random& rng) {
  for (int i = static_cast<int>(s.size()) - 1; i > 0; --i) std::swap(s[i], s[rng.index(i + 1)]);
}

// Fills `budget_s` with segments of `mode` whose lengths are drawn from [lo, hi].
void fill(std::vector<Segment>& out, Mode mode, double budget_s, double lo, double hi, Random& rng,
          double speed_lo, double speed_hi) {
  double left = budget_s;
  while (left > 0.25) {
    double d = rng.uniform(lo, hi);
    if (left - d < lo) d = left;
    Segment s;
    s.mode = mode;
    s.duration_s = d;
    s.speed_mps = rng.uniform(speed_lo, speed_hi);
    out.push_back(s);
    left -= d;
  }
}

// Turning program for a forward segment: straight stretches, gentle curves and
// sharp turns of 90-180 degrees.
void add_forward_turns(Segment& s, Random& rng, bool running) {
  double t = 0.0;
  while (t < s.duration_s) {
    const double r = rng.uniform();
    const double sign = rng.chance(0.5) ? 1.0 : -1.0;
    if (r < 0.35) {
      s.turns.emplace_back(t, rng.uniform(-0.1, 0.1));
      t += rng.uniform(1.0, 3.0);
    } else if (r < 0.8) {
      s.turns.emplace_back(t, sign * rng.uniform(0.2, running ? 0.6 : 0.9));
      t += rng.uniform(1.0, 3.0);
    } else {
      const double rate = running ? rng.uniform(1.2, 2.0) : rng.uniform(1.6, 3.0);
      const double angle = rng.uniform(0.5 * kPi, kPi);
      s.turns.emplace_back(t, sign * rate);
      t += angle / rate;
      s.turns.emplace_back(t, rng.uniform(-0.1, 0.1));
      t += rng.uniform(0.8, 1.5);
    }
  }
}

}  // namespace

std::vector<Segment> make_schedule(const ScheduleOptions& o, Random& rng) {
  std::vector<Segment> out;
  if (o.kind == TakeKind::kStand) {
    // Standing with weight shifts, now and then a turn on the spot.
    double t = 0.0;
    while (t < o.duration_s) {
      Segment s;
      s.mode = Mode::kIdle;
      s.duration_s = std::min(rng.uniform(2.0, 5.0), o.duration_s - t);
      if (t > 1.0 && rng.chance(0.35)) {
        s.turns.emplace_back(0.0, (rng.chance(0.5) ? 1.0 : -1.0) * rng.uniform(0.5, 0.9));
        s.turns.emplace_back(rng.uniform(0.8, 1.6), 0.0);
      }
      out.push_back(s);
      t += s.duration_s;
    }
    return out;
  }
  const bool run = o.kind == TakeKind::kRun;
  const double edge_idle = 1.5;
  const double idle_total = std::max(2.0 * edge_idle, o.idle * o.duration_s);
  const double moving = std::max(0.0, o.duration_s - idle_total);
  std::vector<Segment> mv;
  fill(mv, Mode::kForward, moving * o.forward, 4.0, 10.0, rng, run ? 2.9 : 0.9, run ? 4.6 : 1.9);
  std::vector<Segment> side;
  fill(side, Mode::kLeft, moving * o.sideways, 2.0, 4.5, rng, run ? 2.7 : 0.6, run ? 3.2 : 1.2);
  for (size_t i = 0; i < side.size(); ++i) side[i].mode = (i % 2 == 0) ? Mode::kLeft : Mode::kRight;
  mv.insert(mv.end(), side.begin(), side.end());
  fill(mv, Mode::kBackward, moving * o.backward, 2.0, 4.5, rng, run ? 2.7 : 0.6, run ? 3.0 : 1.3);
  shuffle(mv, rng);
  for (Segment& s : mv) {
    if (s.mode == Mode::kForward) {
      add_forward_turns(s, rng, run);
    } else {
      // Sideways within 45 degrees of straight left or right, backward within
      // 45 degrees of straight back: the diagonals a person steps through.
      const double spread = rng.uniform(-0.25 * kPi, 0.25 * kPi);
      s.angle_rad = (s.mode == Mode::kLeft ? 0.5 * kPi : s.mode == Mode::kRight ? -0.5 * kPi : kPi) + spread;
      s.turns.emplace_back(0.0, rng.uniform(-0.15, 0.15));
    }
  }
  // Pauses (starts and stops) between moving segments.
  std::vector<Segment> pauses;
  fill(pauses, Mode::kIdle, idle_total - 2.0 * edge_idle, 1.5, 3.5, rng, 0.0, 0.0);
  Segment edge;
  edge.mode = Mode::kIdle;
  edge.duration_s = edge_idle;
  out.push_back(edge);
  const size_t n = mv.size();
  size_t next_pause = 0;
  for (size_t i = 0; i < n; ++i) {
    out.push_back(mv[i]);
    // Spread the pauses evenly over the take.
    while (next_pause < pauses.size() && (next_pause + 1) * n <= (i + 1) * pauses.size()) out.push_back(pauses[next_pause++]);
  }
  while (next_pause < pauses.size()) out.push_back(pauses[next_pause++]);
  out.push_back(edge);
  return out;
}

RootPath simulate_root(const std::vector<Segment>& schedule, TakeKind kind, double dt) {
  double total = 0.0;
  for (const auto& s : schedule) total += s.duration_s;
  const int steps = static_cast<int>(std::floor(total / dt)) + 1;
  RootPath p;
  p.dt_s = dt;
  const bool run = kind == TakeKind::kRun;
  const double v_halflife = run ? 0.4 : 0.32;
  const double w_halflife = 0.18;
  const double lateral_accel_max = run ? 7.0 : 5.0;
  double vx = 0.0, vz = 0.0, ax = 0.0, az = 0.0;  // body-frame velocity and its rate
  double w = 0.0, dw = 0.0;
  double yaw = 0.0;
  Vec3 pos = Vec3::Zero();
  size_t seg = 0;
  double seg_start = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double t = i * dt;
    while (seg + 1 < schedule.size() && t >= seg_start + schedule[seg].duration_s) {
      seg_start += schedule[seg].duration_s;
      ++seg;
    }
    const Segment& s = schedule[seg];
    double gx = 0.0, gz = 0.0;
    if (s.mode == Mode::kForward) {
      gz = s.speed_mps;
    } else if (s.mode != Mode::kIdle) {
      gx = s.speed_mps * std::sin(s.angle_rad);
      gz = s.speed_mps * std::cos(s.angle_rad);
    }
    double w_goal = 0.0;
    for (const auto& [start, rate] : s.turns) {
      if (t - seg_start >= start) w_goal = rate;
    }
    const double speed = std::hypot(vx, vz);
    if (s.mode != Mode::kIdle) {
      const double limit = lateral_accel_max / std::max(speed, 0.5);
      w_goal = std::clamp(w_goal, -limit, limit);
    }
    const double yaw_d = yaw;
    const Vec3 fwd(static_cast<float>(std::sin(yaw_d)), 0.0f, static_cast<float>(std::cos(yaw_d)));
    const Vec3 left(static_cast<float>(std::cos(yaw_d)), 0.0f, static_cast<float>(-std::sin(yaw_d)));
    const Vec3 vel = left * static_cast<float>(vx) + fwd * static_cast<float>(vz);
    p.position.push_back(pos);
    p.yaw.push_back(yaw);
    p.velocity.push_back(vel);
    p.velocity_body.push_back(Vec3(static_cast<float>(vx), 0.0f, static_cast<float>(vz)));
    p.yaw_rate.push_back(w);
    p.accel_forward.push_back(az);
    p.mode.push_back(s.mode);
    double blend = 0.0;
    if (run) {
      const double x = std::clamp((speed - 1.8) / 0.8, 0.0, 1.0);
      blend = x * x * (3.0 - 2.0 * x);
    }
    p.run_blend.push_back(blend);
    // Integrate to the next step.
    spring_damper_exact(vx, ax, gx, v_halflife, dt);
    spring_damper_exact(vz, az, gz, v_halflife, dt);
    spring_damper_exact(w, dw, w_goal, w_halflife, dt);
    yaw += w * dt;
    pos += vel * static_cast<float>(dt);
  }
  return p;
}

GaitSpeed gait_speed_of(Mode mode, TakeKind kind) {
  if (mode == Mode::kIdle || kind == TakeKind::kStand) return GaitSpeed::kIdle;
  return kind == TakeKind::kRun ? GaitSpeed::kRun : GaitSpeed::kWalk;
}

GaitDirection gait_direction_of(Mode mode) {
  switch (mode) {
    case Mode::kLeft:
    case Mode::kRight: return GaitDirection::kSideways;
    case Mode::kBackward: return GaitDirection::kBackward;
    default: return GaitDirection::kForward;
  }
}

}  // namespace trajaug::synth
