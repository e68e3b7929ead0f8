#include "eval/test_sets.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Vec3 heading_dir(double h) { return Vec3(static_cast<float>(std::sin(h)), 0.0f, static_cast<float>(std::cos(h))); }
Quat yaw(double h) { return Quat(Eigen::AngleAxisf(static_cast<float>(h), Vec3::UnitY())); }

// Writes a scripted set frame by frame. Heading h: the stick points along
// (sin h, 0, cos h), so h = 0 is +Z and positive h turns toward +X, the
// character's left when it faces +Z.
class Script {
 public:
  Script(std::string name, float fps, const SimulationOptions& speeds) : speeds_(speeds) {
    set_.name = std::move(name);
    set_.controls.fps = fps;
    set_.controls.source = "test set " + set_.name;
  }
  void idle(double s) { run(s, ControlGait::kIdle, ControlStyle::kForward, [](double) { return 0.0; }); }
  void hold(double s, ControlGait g, ControlStyle st) { run(s, g, st, [](double) { return 0.0; }); }
  // A long smooth curve: the heading turns at a constant rate (not a marked turn).
  void curve(double s, double rate_deg_s, ControlGait g, ControlStyle st) {
    run(s, g, st, [&](double t) { return rate_deg_s * kDeg * t; });
  }
  // A marked turn: the heading changes by `deg` along a smoothstep over `s`
  // seconds, so its angular rate peaks mid-turn.
  void turn(double deg, double s, ControlGait g, ControlStyle st, const std::string& what) {
    TestTurn t;
    t.start = frame();
    const double h0 = heading_;
    run(s, g, st, [&](double u) {
      const double x = std::clamp(u / s, 0.0, 1.0);
      return deg * kDeg * x * x * (3.0 - 2.0 * x);
    });
    heading_ = h0 + deg * kDeg;
    t.end = frame();
    t.label = fmt::format("{} {:g} {}", what, std::abs(deg), deg > 0 ? "left" : "right");
    set_.turns.push_back(t);
  }
  TestSet finish() {
    set_.validate();
    return std::move(set_);
  }

 private:
  int frame() const { return set_.controls.num_frames(); }
  template <class HeadingOffset>
  void run(double s, ControlGait g, ControlStyle st, HeadingOffset offset) {
    ControlTrajectory& c = set_.controls;
    const int n = static_cast<int>(std::lround(s * c.fps));
    const double h0 = heading_;
    const float dt = 1.0f / c.fps;
    for (int k = 0; k < n; ++k) {
      const double h = h0 + offset((k + 1) / static_cast<double>(c.fps));
      ControlInput in;
      in.gait = g;
      in.style = g == ControlGait::kIdle ? ControlStyle::kForward : st;
      in.stick = g == ControlGait::kIdle ? Vec3::Zero() : heading_dir(h);
      in.facing = in.style == ControlStyle::kStrafe ? Vec3::UnitZ() : heading_dir(h);
      const int cls = in.gait_class();
      if (c.inputs.empty() || cls != last_class_) c.window_starts.push_back(c.num_frames());
      last_class_ = cls;
      const Quat facing = in.style == ControlStyle::kStrafe ? Quat::Identity() : yaw(h);
      pos_ += desired_velocity(in, facing, speeds_) * dt;
      c.inputs.push_back(in);
      c.path.push_back(pos_);
      heading_ = h;
    }
  }

  SimulationOptions speeds_;
  TestSet set_;
  double heading_ = 0.0;
  Vec3 pos_ = Vec3::Zero();
  int last_class_ = -1;
};

TestSet walk_set(const SimulationOptions& sp, float fps) {
  const ControlGait w = ControlGait::kWalk;
  const ControlStyle f = ControlStyle::kForward;
  Script s("walk", fps, sp);
  s.idle(1.5);
  s.hold(3.0, w, f);
  s.curve(6.0, 25.0, w, f);   // a long left curve (150°)
  s.hold(2.0, w, f);
  s.curve(6.0, -25.0, w, f);  // and back
  // The five-pointed star: five legs joined by 144° turns (it closes).
  for (int k = 0; k < 5; ++k) {
    s.hold(4.0, w, f);
    s.turn(144.0, 0.2, w, f, "star");
  }
  s.hold(4.0, w, f);
  s.turn(180.0, 0.3, w, f, "reversal");
  s.hold(4.0, w, f);
  s.turn(-180.0, 0.3, w, f, "reversal");
  s.hold(3.0, w, f);
  s.idle(2.0);
  return s.finish();
}

TestSet strafe_set(const SimulationOptions& sp, float fps) {
  const ControlStyle st = ControlStyle::kStrafe;
  Script s("strafe", fps, sp);
  s.idle(1.5);
  for (ControlGait g : {ControlGait::kWalk, ControlGait::kRun}) {
    const double leg = g == ControlGait::kWalk ? 3.0 : 2.5;
    s.hold(leg, g, st);                  // forward
    s.turn(90.0, 0.2, g, st, "flick");   // sideways, left
    s.hold(leg, g, st);
    s.turn(90.0, 0.2, g, st, "flick");   // backward
    s.hold(leg, g, st);
    s.turn(90.0, 0.2, g, st, "flick");   // sideways, right
    s.hold(leg, g, st);
    s.turn(180.0, 0.2, g, st, "flick");  // sideways, left
    s.hold(leg, g, st);
    s.turn(-90.0, 0.2, g, st, "flick");  // forward again
    s.hold(leg, g, st);
    s.curve(6.0, 60.0, g, st);           // a smooth sweep of the stick around the facing (360°)
    s.hold(leg, g, st);
    s.turn(180.0, 0.3, g, st, "reversal");  // backward
    s.hold(leg, g, st);
    s.turn(-180.0, 0.3, g, st, "reversal");  // forward
  }
  s.hold(2.0, ControlGait::kWalk, st);
  s.idle(2.0);
  return s.finish();
}

TestSet run_set(const SimulationOptions& sp, float fps) {
  const ControlGait r = ControlGait::kRun;
  const ControlStyle f = ControlStyle::kForward;
  Script s("run", fps, sp);
  s.idle(1.5);
  s.hold(3.0, r, f);
  s.curve(5.0, 30.0, r, f);
  s.hold(2.0, r, f);
  s.turn(90.0, 0.2, r, f, "tight");
  s.hold(3.0, r, f);
  s.turn(-135.0, 0.2, r, f, "tight");
  s.hold(3.0, r, f);
  s.turn(180.0, 0.3, r, f, "reversal");
  s.hold(3.0, r, f);
  s.curve(5.0, -30.0, r, f);
  s.turn(90.0, 0.2, r, f, "tight");
  s.hold(3.0, r, f);
  s.turn(-90.0, 0.2, r, f, "tight");
  s.hold(3.0, r, f);
  s.idle(2.0);
  return s.finish();
}

}  // namespace

void TestSet::validate() const {
  try {
    controls.validate();
  } catch (const Error& e) {
    fail("test set '{}': {}", name, e.what());
  }
  int last_end = 0;
  for (size_t k = 0; k < turns.size(); ++k) {
    const TestTurn& t = turns[k];
    if (t.start < 0 || t.end > controls.num_frames() || t.end <= t.start) {
      fail("test set '{}': turn {} spans frames [{}, {}); expected a non-empty window inside 0..{}", name, k, t.start,
           t.end, controls.num_frames());
    }
    if (t.start < last_end) fail("test set '{}': turn {} starts at frame {}, before the previous turn ends ({})", name, k, t.start, last_end);
    last_end = t.end;
  }
}

const std::vector<std::string>& scripted_test_set_names() {
  static const std::vector<std::string> names = {"walk", "strafe", "run"};
  return names;
}

const std::vector<std::string>& recorded_test_set_names() {
  static const std::vector<std::string> names = {"recorded-walk", "recorded-run"};
  return names;
}

TestSet scripted_test_set(const std::string& name, const SimulationOptions& speeds, float fps) {
  if (!(fps >= 10.0f && fps <= 1000.0f)) fail("test set '{}': rate {} Hz; expected 10..1000", name, fps);
  if (name == "walk") return walk_set(speeds, fps);
  if (name == "strafe") return strafe_set(speeds, fps);
  if (name == "run") return run_set(speeds, fps);
  fail("unknown test set '{}'; expected one of walk, strafe, run, recorded-walk, recorded-run", name);
}

std::vector<TestTurn> detect_turns(const ControlTrajectory& c, double min_angle_deg, double window_s) {
  const int n = c.num_frames();
  const int half = std::max(1, static_cast<int>(std::lround(window_s * c.fps / 2.0)));
  // Unwrapped stick heading; frames with a short stick keep the last heading.
  std::vector<double> h(n, 0.0);
  std::vector<uint8_t> live(n, 0);
  double last = 0.0;
  bool have = false;
  for (int f = 0; f < n; ++f) {
    const Vec3& s = c.inputs[f].stick;
    if (std::hypot(s.x(), s.z()) >= 0.2) {
      double a = std::atan2(s.x(), s.z());
      if (have) {
        while (a - last > kPi) a -= 2 * kPi;
        while (a - last < -kPi) a += 2 * kPi;
      }
      last = a;
      have = true;
      live[f] = 1;
    }
    h[f] = last;
  }
  std::vector<TestTurn> turns;
  for (int f = half; f + half < n; ++f) {
    if (!live[f - half] || !live[f + half]) continue;
    if (std::abs(h[f + half] - h[f - half]) < min_angle_deg * kDeg) continue;
    const int a = f - half, b = f + half + 1;
    if (!turns.empty() && a <= turns.back().end) {
      turns.back().end = std::max(turns.back().end, b);
    } else {
      turns.push_back({a, b, ""});
    }
  }
  for (TestTurn& t : turns) {
    const double d = (h[t.end - 1] - h[t.start]) / kDeg;
    t.label = fmt::format("recorded {:.0f} {}", std::abs(d), d > 0 ? "left" : "right");
  }
  return turns;
}

TestSet recorded_test_set(const std::string& name, const std::string& recording, const RecordedControlOptions& options) {
  const auto& names = recorded_test_set_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    fail("unknown recorded test set '{}'; expected recorded-walk or recorded-run", name);
  }
  TestSet set;
  set.name = name;
  set.controls = split_recorded(load_recorded_control(recording, options), kRecordedTrainFraction).second;
  // The nominal path starts where every evaluated character does: the origin.
  if (!set.controls.path.empty()) {
    const Vec3 origin = set.controls.path.front();
    for (Vec3& p : set.controls.path) p -= origin;
  }
  set.turns = detect_turns(set.controls);
  set.validate();
  return set;
}

void write_test_turns_csv(const std::string& path, const TestSet& set) {
  std::ostringstream out;
  out << "turn,start,end,label\n";
  for (size_t k = 0; k < set.turns.size(); ++k) {
    out << k << ',' << set.turns[k].start << ',' << set.turns[k].end << ',' << set.turns[k].label << '\n';
  }
  const std::string s = out.str();
  write_file_atomic(path, s.data(), s.size());
}

}  // namespace trajaug
