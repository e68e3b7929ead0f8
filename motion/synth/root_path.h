#pragma once
// The actor's root motion for one take: a schedule of segments (idle, forward,
// sideways, backward; speeds and turning from gentle to sharp), then a
// fine-step simulation in which critically damped springs take the body-frame
// velocity and the yaw rate toward each segment's goal.

#include <vector>

#include "motion/database.h"
#include "motion/math.h"
#include "motion/random.h"

namespace trajaug::synth {

enum class Mode { kIdle, kForward, kLeft, kRight, kBackward };

struct Segment {
  Mode mode = Mode::kIdle;
  double duration_s = 1.0;
  double speed_mps = 0.0;
  // Direction of travel relative to the facing, radians: 0 forward, +pi/2 to
  // the left, pi backward. Sideways and backward segments draw it from a range,
  // so the capture holds diagonal steps as a real session does.
  double angle_rad = 0.0;
  // Yaw-rate program: (start time within the segment, goal rate rad/s) steps.
  std::vector<std::pair<double, double>> turns;
};

enum class TakeKind { kWalk, kRun, kStand };

struct ScheduleOptions {
  TakeKind kind = TakeKind::kWalk;
  double duration_s = 60.0;
  double forward = 0.85, sideways = 0.08, backward = 0.07;  // of moving time
  double idle = 0.06;  // of the take
};

std::vector<Segment> make_schedule(const ScheduleOptions& options, Random& rng);

// Root state sampled every dt_s. Velocities are in the body (heading) frame:
// x = to the left, z = forward.
struct RootPath {
  double dt_s = 1.0 / 120.0;
  std::vector<Vec3> position;      // ground plane, y = 0
  std::vector<double> yaw;         // heading, radians (0 = +Z)
  std::vector<Vec3> velocity;      // world, m/s
  std::vector<Vec3> velocity_body; // body frame
  std::vector<double> yaw_rate;    // rad/s
  std::vector<double> accel_forward;  // body-frame forward acceleration, m/s^2
  std::vector<Mode> mode;          // the segment in force
  std::vector<double> run_blend;   // 0 = walking mechanics, 1 = running
  int size() const { return static_cast<int>(position.size()); }
};

RootPath simulate_root(const std::vector<Segment>& schedule, TakeKind kind, double dt_s);

GaitSpeed gait_speed_of(Mode mode, TakeKind kind);
GaitDirection gait_direction_of(Mode mode);

}  // namespace trajaug::synth
