#include "motion/synth/footsteps.h"

#include <algorithm>
#include <cmath>

namespace trajaug::synth {

namespace {
constexpr double kFar = 1e9;

double lerp(double a, double b, double t) { return a + (b - a) * t; }
double wrap_angle(double a) {
  a = std::fmod(a + kPi, kTwoPi);
  if (a < 0) a += kTwoPi;
  return a - kPi;
}

Vec3 sample(const std::vector<Vec3>& v, double t, double dt) {
  const double x = std::clamp(t / dt, 0.0, static_cast<double>(v.size() - 1));
  const size_t i = std::min(static_cast<size_t>(x), v.size() - 2);
  const float f = static_cast<float>(x - i);
  return v[i] * (1.0f - f) + v[i + 1] * f;
}
double sample(const std::vector<double>& v, double t, double dt) {
  const double x = std::clamp(t / dt, 0.0, static_cast<double>(v.size() - 1));
  const size_t i = std::min(static_cast<size_t>(x), v.size() - 2);
  return lerp(v[i], v[i + 1], x - i);
}

struct Stance {
  double td, lo;
};
}  // namespace

double step_frequency_hz(double speed, double run_blend) {
  const double walk = std::clamp(1.0 + 0.65 * speed, 1.5, 2.3);
  const double run = std::clamp(2.45 + 0.11 * speed, 2.6, 3.0);
  return lerp(walk, run, run_blend);
}

double stance_fraction(double speed, double run_blend) {
  const double walk = std::clamp(0.66 - 0.03 * speed, 0.58, 0.66);
  const double run = std::clamp(0.40 - 0.02 * (speed - 3.0), 0.32, 0.42);
  return lerp(walk, run, run_blend);
}

Footsteps plan_footsteps(const RootPath& root) {
  Footsteps out;
  const int n = root.size();
  const double dt = root.dt_s;
  const double t_last = (n - 1) * dt;
  out.phase.resize(n);
  out.step_hz.resize(n);
  out.stance.resize(n);
  double phase = 0.0;
  for (int i = 0; i < n; ++i) {
    const double speed = root.velocity[i].norm();
    out.step_hz[i] = step_frequency_hz(speed, root.run_blend[i]);
    out.stance[i] = stance_fraction(speed, root.run_blend[i]);
    out.phase[i] = phase;
    phase += 0.5 * out.step_hz[i] * dt;  // a cycle is two steps
  }
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? 1.0 : -1.0;  // left foot on +left
    // 1. Raw stance intervals from the phase.
    std::vector<Stance> raw;
    auto cyc = [&](int i) {
      const double c = out.phase[i] + 0.5 * side;
      return c - std::floor(c);
    };
    bool in_stance = cyc(0) < out.stance[0];
    double td = in_stance ? -kFar : 0.0;
    for (int i = 1; i < n; ++i) {
      const double c0 = cyc(i - 1), c1 = cyc(i);
      const bool now = c1 < out.stance[i];
      if (now && !in_stance) {
        const double span = (c1 < c0) ? c1 + 1.0 - c0 : c1 - c0;
        const double to_zero = (c1 < c0) ? 1.0 - c0 : 0.0;
        td = (i - 1) * dt + dt * (span > 0 ? to_zero / span : 0.0);
      } else if (!now && in_stance) {
        const double beta = out.stance[i];
        const double frac = (c1 > c0) ? std::clamp((beta - c0) / (c1 - c0), 0.0, 1.0) : 0.0;
        raw.push_back({td, (i - 1) * dt + dt * frac});
      }
      in_stance = now;
    }
    if (in_stance) raw.push_back({td, kFar});

    // 2. Footholds, merging stances whose foothold barely moves.
    auto foothold = [&](const Stance& s, Vec3* ground, double* yaw) {
      const double tm = std::clamp(0.5 * (std::max(s.td, 0.0) + std::min(s.lo, t_last)), 0.0, t_last);
      const Vec3 p = sample(root.position, tm, dt);
      const double y = sample(root.yaw, tm, dt);
      const double blend = sample(root.run_blend, tm, dt);
      const Vec3 fwd(static_cast<float>(std::sin(y)), 0.0f, static_cast<float>(std::cos(y)));
      const Vec3 left(static_cast<float>(std::cos(y)), 0.0f, static_cast<float>(-std::sin(y)));
      const double half_width = lerp(0.105, 0.075, blend);
      *ground = p + left * static_cast<float>(sign * half_width) - fwd * 0.03f;
      *yaw = y + sign * 0.07;
    };
    // Forwardness of the body velocity at time t: scales heel-toe roll.
    auto forwardness = [&](double t) {
      const Vec3 vb = sample(root.velocity_body, std::clamp(t, 0.0, t_last), dt);
      const double speed = vb.norm();
      if (speed < 0.3) return 0.0;
      return std::clamp(vb.z() / speed, 0.0, 1.0) * std::clamp(speed / 1.0, 0.0, 1.0);
    };
    std::vector<Support>& sup = out.supports[side];
    Support cur;
    double first_len = 0.0;
    for (size_t k = 0; k < raw.size(); ++k) {
      Vec3 gnd;
      double yaw;
      foothold(raw[k], &gnd, &yaw);
      if (k > 0 && (gnd - cur.ground).norm() < 0.04f && std::abs(wrap_angle(yaw - cur.yaw)) < 0.2) {
        cur.t_end = raw[k].lo;  // the swing in between is skipped
        continue;
      }
      if (k > 0) sup.push_back(cur);
      cur = Support{};
      cur.t_start = raw[k].td;
      cur.t_end = raw[k].lo;
      cur.ground = gnd;
      cur.yaw = yaw;
      first_len = raw[k].lo - raw[k].td;
      const double blend = sample(root.run_blend, std::clamp(raw[k].td, 0.0, t_last), dt);
      cur.heel_strike_rad = raw[k].td <= -kFar / 2 ? 0.0 : forwardness(raw[k].td) * lerp(0.30, 0.10, blend);
      cur.toe_down = cur.t_start + (cur.heel_strike_rad > 0.0 ? lerp(0.15, 0.08, blend) * first_len : 0.0);
    }
    if (!raw.empty()) sup.push_back(cur);
    // 3. Toe-off roll at every real liftoff.
    for (size_t k = 0; k < sup.size(); ++k) {
      Support& s = sup[k];
      if (s.t_end >= kFar / 2) {
        s.heel_up = s.t_end;
        continue;
      }
      const double blend = sample(root.run_blend, std::clamp(s.t_end, 0.0, t_last), dt);
      s.toe_off_rad = forwardness(s.t_end) * lerp(0.52, 0.60, blend);
      // The last stance of this support lasted about stance/step_hz*2 seconds.
      const double hz = sample(out.step_hz, std::clamp(s.t_end, 0.0, t_last), dt);
      const double beta = sample(out.stance, std::clamp(s.t_end, 0.0, t_last), dt);
      const double stance_s = 2.0 * beta / hz;
      s.heel_up = s.toe_off_rad > 0.0 ? s.t_end - lerp(0.45, 0.5, blend) * stance_s : s.t_end;
      s.heel_up = std::max(s.heel_up, s.toe_down);
    }
  }
  return out;
}

}  // namespace trajaug::synth
