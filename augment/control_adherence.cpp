#include "augment/control_adherence.h"

#include <algorithm>
#include <cmath>

#include "motion/error.h"
#include "motion/math.h"

namespace trajaug {

ControlAdherence control_adherence(const MotionDatabase& db, const ControlTrajectory& controls,
                                   const SimulationOptions& sim, const ControlAdherenceOptions& o) {
  if (controls.num_frames() != db.num_frames) {
    fail("control adherence: {} control frames for {} database frames", controls.num_frames(), db.num_frames);
  }
  const int k = std::max(1, static_cast<int>(std::lround(o.window_s * db.fps)));
  const int anchor = std::max(1, static_cast<int>(std::lround(o.anchor_s * db.fps)));
  const float dt = 1.0f / db.fps;
  auto root_velocity = [&](int f) {
    Vec3 v = (db.bone_positions[db.index(f + k, 0)] - db.bone_positions[db.index(f - k, 0)]) * (db.fps / (2.0f * k));
    v.y() = 0.0f;
    return v;
  };
  double speed[3] = {0, 0, 0}, angle[3] = {0, 0, 0};
  ControlAdherence out;
  for (const ClipRange& r : db.ranges) {
    SimulationState state;
    for (int f = r.start + k; f + k < r.stop; ++f) {
      if ((f - r.start - k) % anchor == 0) {  // restart from the root
        state = SimulationState{};
        state.position = db.bone_positions[db.index(f, 0)];
        state.position.y() = 0.0f;
        state.rotation = quat_yaw(yaw_of(db.bone_rotations[db.index(f, 0)] * Vec3::UnitZ()));
        state.velocity = root_velocity(f);
      } else {
        simulate(state, controls.inputs[static_cast<size_t>(f)], sim, dt);
      }
      Vec3 w = state.velocity;
      w.y() = 0.0f;
      if (w.norm() < o.min_speed_mps) continue;
      const Vec3 v = root_velocity(f);
      const int g = static_cast<int>(controls.inputs[static_cast<size_t>(f)].gait);
      const double cosine =
          v.norm() > 1e-6f ? std::clamp(static_cast<double>(v.dot(w) / (v.norm() * w.norm())), -1.0, 1.0) : -1.0;
      speed[g] += std::abs(v.norm() - w.norm()) / w.norm();
      angle[g] += std::acos(cosine) * 180.0 / kPi;
      ++out.gait[g].frames;
    }
  }
  for (int g = 0; g < 3; ++g) {
    if (out.gait[g].frames == 0) continue;
    out.gait[g].mean_speed_error = speed[g] / out.gait[g].frames;
    out.gait[g].mean_direction_error_deg = angle[g] / out.gait[g].frames;
  }
  return out;
}

}  // namespace trajaug
