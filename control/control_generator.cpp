#include "control/control_generator.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include <fmt/format.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"
#include "motion/spring_exact.h"
#include "motion/yaml_config.h"

namespace trajaug {

namespace {

constexpr const char* kClassNames[kNumControlClasses] = {"idle_forward", "idle_strafe", "walk_forward",
                                                         "walk_strafe",  "run_forward", "run_strafe"};
constexpr int kMaxTotalFrames = 100'000'000;

struct Problem {
  std::string key;
  std::string message;
};

// The first inconsistent option, with the key to blame. from_yaml() and
// validate() share it so a config error names the file and line of that key.
std::optional<Problem> find_problem(const ControlOptions& o) {
  auto range = [](const char* key, double v, double lo, double hi) -> std::optional<Problem> {
    if (!std::isfinite(v) || v < lo || v > hi) return Problem{key, fmt::format("value {} is out of range [{}, {}]", v, lo, hi)};
    return std::nullopt;
  };
  auto ordered = [](const char* min_key, double lo, const char* max_key, double hi) -> std::optional<Problem> {
    if (lo > hi) return Problem{min_key, fmt::format("{} must not exceed {} ({})", lo, max_key, hi)};
    return std::nullopt;
  };
  std::optional<Problem> p;
  if ((p = range("w", o.w, 1e-3, 1e3))) return p;
  if ((p = range("r1_min_w", o.r1_min_w, 1e-3, 1e3))) return p;
  if ((p = range("r1_max_w", o.r1_max_w, 1e-3, 1e3))) return p;
  if ((p = ordered("r1_min_w", o.r1_min_w, "r1_max_w", o.r1_max_w))) return p;
  if ((p = range("r2_min_w", o.r2_min_w, 0.0, 1e3))) return p;
  if ((p = range("r2_max_w", o.r2_max_w, 0.0, 1e3))) return p;
  if ((p = ordered("r2_min_w", o.r2_min_w, "r2_max_w", o.r2_max_w))) return p;
  if (o.segments < 1 || o.segments > 100000) return Problem{"segments", fmt::format("value {} is out of range [1, 100000]", o.segments)};
  if (o.window_min_frames < 1 || o.window_min_frames > kMaxTotalFrames) {
    return Problem{"window_min_frames", fmt::format("value {} is out of range [1, {}]", o.window_min_frames, kMaxTotalFrames)};
  }
  if (o.window_max_frames < 1 || o.window_max_frames > kMaxTotalFrames) {
    return Problem{"window_max_frames", fmt::format("value {} is out of range [1, {}]", o.window_max_frames, kMaxTotalFrames)};
  }
  if ((p = ordered("window_min_frames", o.window_min_frames, "window_max_frames", o.window_max_frames))) return p;
  double weight_sum = 0.0;
  for (int c = 0; c < kNumControlClasses; ++c) {
    if (!std::isfinite(o.class_weights[c]) || o.class_weights[c] < 0.0 || o.class_weights[c] > 1e6) {
      return Problem{std::string("class_weights.") + kClassNames[c],
                     fmt::format("value {} is out of range [0, 1000000]", o.class_weights[c])};
    }
    weight_sum += o.class_weights[c];
  }
  if (!(weight_sum > 0.0)) return Problem{"class_weights", "all six weights are zero; give at least one class a positive weight"};
  if ((p = range("walk_speed_min_w", o.walk_speed_min_w, 0.0, 100.0))) return p;
  if ((p = range("walk_speed_max_w", o.walk_speed_max_w, 0.0, 100.0))) return p;
  if ((p = ordered("walk_speed_min_w", o.walk_speed_min_w, "walk_speed_max_w", o.walk_speed_max_w))) return p;
  if ((p = range("run_speed_min_w", o.run_speed_min_w, 0.0, 100.0))) return p;
  if ((p = range("run_speed_max_w", o.run_speed_max_w, 0.0, 100.0))) return p;
  if ((p = ordered("run_speed_min_w", o.run_speed_min_w, "run_speed_max_w", o.run_speed_max_w))) return p;
  if ((p = range("walk_magnitude_min", o.walk_magnitude_min, 0.0, 1.0))) return p;
  if ((p = range("walk_magnitude_max", o.walk_magnitude_max, 0.0, 1.0))) return p;
  if ((p = ordered("walk_magnitude_min", o.walk_magnitude_min, "walk_magnitude_max", o.walk_magnitude_max))) return p;
  if ((p = range("run_magnitude", o.run_magnitude, 0.0, 1.0))) return p;
  if ((p = range("speed_halflife_s", o.speed_halflife_s, 1e-3, 60.0))) return p;
  if ((p = range("fps", o.fps, 1.0, 1000.0))) return p;
  if (o.total_frames < 1 || o.total_frames > kMaxTotalFrames) {
    return Problem{"total_frames", fmt::format("value {} is out of range [1, {}]", o.total_frames, kMaxTotalFrames)};
  }
  if ((p = range("path_sample_step_w", o.path_sample_step_w, 1e-4, 1.0))) return p;
  if (!o.cell_weights.empty()) {
    if (o.direction_bins < 1 || o.direction_bins > 360) {
      return Problem{"direction_bins", fmt::format("value {} is out of range [1, 360]", o.direction_bins)};
    }
    if (o.cell_weights.size() != static_cast<size_t>(1 + 2 * o.direction_bins)) {
      return Problem{"cell_weights", fmt::format("{} weights for {} direction bins; expected {}", o.cell_weights.size(),
                                                 o.direction_bins, 1 + 2 * o.direction_bins)};
    }
    double sum = 0.0;
    for (double w : o.cell_weights) {
      if (!std::isfinite(w) || w < 0.0) return Problem{"cell_weights", fmt::format("weight {} is not >= 0", w)};
      sum += w;
    }
    if (!(sum > 0.0)) return Problem{"cell_weights", "all weights are zero"};
  }
  return std::nullopt;
}

// The generators' spring (motion/spring_exact.h), snapping onto a zero goal
// once within 1e-4 so idle really is zero.
void spring(double& x, double& v, double goal, double halflife_s, double dt) {
  spring_damper_exact(x, v, goal, halflife_s, dt);
  if (goal == 0.0 && std::abs(x) < 1e-4 && std::abs(v) < 1e-4) x = v = 0.0;
}

// Index drawn from non-negative weights (the last positive one catches rounding at the top).
int draw_weighted(const double* weights, int n, Random& rng) {
  double sum = 0.0;
  for (int k = 0; k < n; ++k) sum += weights[k];
  const double pick = rng.uniform() * sum;
  double acc = 0.0;
  int chosen = -1;
  for (int k = 0; k < n; ++k) {
    if (weights[k] <= 0.0) continue;
    acc += weights[k];
    chosen = k;
    if (pick < acc) break;
  }
  return chosen;
}

void draw_speed(const ControlOptions& o, ControlGait gait, double q, ControlWindow& win) {
  if (gait == ControlGait::kWalk) {
    win.speed_mps = o.w * (o.walk_speed_min_w + (o.walk_speed_max_w - o.walk_speed_min_w) * q);
    win.magnitude = o.walk_magnitude_min + (o.walk_magnitude_max - o.walk_magnitude_min) *
                                               (o.walk_speed_max_w > o.walk_speed_min_w ? q : 1.0);
  } else if (gait == ControlGait::kRun) {
    win.speed_mps = o.w * (o.run_speed_min_w + (o.run_speed_max_w - o.run_speed_min_w) * q);
    win.magnitude = o.run_magnitude;
  }
}

ControlWindow draw_cell_window(const ControlOptions& o, Random& rng, int start) {
  ControlWindow win;
  win.start_frame = start;
  win.num_frames = o.window_min_frames + rng.index(o.window_max_frames - o.window_min_frames + 1);
  win.cell = draw_weighted(o.cell_weights.data(), static_cast<int>(o.cell_weights.size()), rng);
  const int gait = win.cell == 0 ? 0 : 1 + (win.cell - 1) / o.direction_bins;
  const int sector = win.cell == 0 ? 0 : (win.cell - 1) % o.direction_bins;
  draw_speed(o, static_cast<ControlGait>(gait), rng.uniform(), win);
  const double width = kTwoPi / o.direction_bins;
  win.direction_rad = width * sector + width * (rng.uniform() - 0.5);
  const bool strafe = gait != 0 && sector != 0;
  win.gait_class = gait * 2 + (strafe ? 1 : 0);
  return win;
}

ControlWindow draw_window(const ControlOptions& o, Random& rng, int start) {
  if (!o.cell_weights.empty()) return draw_cell_window(o, rng, start);
  ControlWindow win;
  win.start_frame = start;
  win.num_frames = o.window_min_frames + rng.index(o.window_max_frames - o.window_min_frames + 1);
  win.gait_class = draw_weighted(o.class_weights, kNumControlClasses, rng);
  draw_speed(o, static_cast<ControlGait>(win.gait_class / 2), rng.uniform(), win);
  win.facing_rad = rng.uniform(0.0, kTwoPi);
  return win;
}

Vec3 to_world(const Vec2d& p) { return Vec3(static_cast<float>(p.x()), 0.0f, static_cast<float>(p.y())); }

// Fixed 6-decimal text; values that print as zero print as "0.000000", never "-0.000000".
void put(std::string& out, double v) {
  if (std::abs(v) < 5e-7) v = 0.0;
  fmt::format_to(std::back_inserter(out), ",{:.6f}", v);
}

}  // namespace

const char* control_class_name(int gait_class) {
  return gait_class >= 0 && gait_class < kNumControlClasses ? kClassNames[gait_class] : "?";
}

ControlOptions ControlOptions::from_yaml(const YamlMap& m, ControlOptions d) {
  m.expect_keys({"seed", "w", "r1_min_w", "r1_max_w", "r2_min_w", "r2_max_w", "segments", "window_min_frames",
                 "window_max_frames", "class_weights", "walk_speed_min_w", "walk_speed_max_w", "run_speed_min_w",
                 "run_speed_max_w", "walk_magnitude_min", "walk_magnitude_max", "run_magnitude", "speed_halflife_s",
                 "strafe_facing", "fps", "total_frames", "path_sample_step_w"});
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  d.w = m.number("w", d.w, 1e-3, 1e3);
  d.r1_min_w = m.number("r1_min_w", d.r1_min_w, 1e-3, 1e3);
  d.r1_max_w = m.number("r1_max_w", d.r1_max_w, 1e-3, 1e3);
  d.r2_min_w = m.number("r2_min_w", d.r2_min_w, 0.0, 1e3);
  d.r2_max_w = m.number("r2_max_w", d.r2_max_w, 0.0, 1e3);
  d.segments = m.integer("segments", d.segments, 1, 100000);
  d.window_min_frames = m.integer("window_min_frames", d.window_min_frames, 1, kMaxTotalFrames);
  d.window_max_frames = m.integer("window_max_frames", d.window_max_frames, 1, kMaxTotalFrames);
  if (m.has("class_weights")) {
    const YamlMap wm = m.map("class_weights");
    wm.expect_keys({kClassNames[0], kClassNames[1], kClassNames[2], kClassNames[3], kClassNames[4], kClassNames[5]});
    for (int c = 0; c < kNumControlClasses; ++c) d.class_weights[c] = wm.number(kClassNames[c], d.class_weights[c], 0.0, 1e6);
  }
  d.walk_speed_min_w = m.number("walk_speed_min_w", d.walk_speed_min_w, 0.0, 100.0);
  d.walk_speed_max_w = m.number("walk_speed_max_w", d.walk_speed_max_w, 0.0, 100.0);
  d.run_speed_min_w = m.number("run_speed_min_w", d.run_speed_min_w, 0.0, 100.0);
  d.run_speed_max_w = m.number("run_speed_max_w", d.run_speed_max_w, 0.0, 100.0);
  d.walk_magnitude_min = m.number("walk_magnitude_min", d.walk_magnitude_min, 0.0, 1.0);
  d.walk_magnitude_max = m.number("walk_magnitude_max", d.walk_magnitude_max, 0.0, 1.0);
  d.run_magnitude = m.number("run_magnitude", d.run_magnitude, 0.0, 1.0);
  d.speed_halflife_s = m.number("speed_halflife_s", d.speed_halflife_s, 1e-3, 60.0);
  if (m.has("strafe_facing")) {
    const std::string f = m.string("strafe_facing", "random");
    if (f == "random") {
      d.strafe_facing = StrafeFacing::kRandom;
    } else if (f == "path_tangent") {
      d.strafe_facing = StrafeFacing::kPathTangent;
    } else {
      fail("{}: expected 'random' or 'path_tangent', found '{}'", m.where("strafe_facing"), f);
    }
  }
  d.fps = m.number("fps", d.fps, 1.0, 1000.0);
  d.total_frames = m.integer("total_frames", d.total_frames, 1, kMaxTotalFrames);
  d.path_sample_step_w = m.number("path_sample_step_w", d.path_sample_step_w, 1e-4, 1.0);
  if (const auto p = find_problem(d)) fail("{}: {}", m.where(p->key), p->message);
  return d;
}

void ControlOptions::validate() const {
  if (const auto p = find_problem(*this)) fail("controls: key '{}': {}", p->key, p->message);
}

GeneratedControls generate_controls_detailed(const ControlOptions& o) {
  o.validate();
  GeneratedControls g;
  g.radii = {o.r1_min_w * o.w, o.r1_max_w * o.w, o.r2_min_w * o.w, o.r2_max_w * o.w};
  g.path = ControlPath(o.path_sample_step_w * o.w);
  Random segment_rng(mix_seed(o.seed, 0));
  Random window_rng(mix_seed(o.seed, 1));
  auto grow = [&] {
    for (int k = 0; k < o.segments; ++k) {
      g.segments.push_back(sample_control_segment(g.radii, segment_rng));
      g.path.append(g.segments.back());
    }
  };
  grow();

  ControlTrajectory& t = g.trajectory;
  t.fps = static_cast<float>(o.fps);
  t.source = fmt::format("generated seed {}", o.seed);
  const auto n = static_cast<size_t>(o.total_frames);
  t.inputs.resize(n);
  t.path.resize(n);
  g.s_m.resize(n);
  g.speed_mps.resize(n);
  g.target_speed_mps.resize(n);

  const double dt = 1.0 / o.fps;
  double s = 0.0, speed = 0.0, speed_rate = 0.0, mag = 0.0, mag_rate = 0.0;
  Vec2d facing = g.path.tangent(0.0);
  Vec2d held = facing;
  int window_end = 0;
  for (int i = 0; i < o.total_frames; ++i) {
    if (i == window_end) {
      g.windows.push_back(draw_window(o, window_rng, i));
      const ControlWindow& win = g.windows.back();
      t.window_starts.push_back(i);
      window_end = i + win.num_frames;
      held = o.strafe_facing == StrafeFacing::kRandom ? Vec2d(std::cos(win.facing_rad), std::sin(win.facing_rad))
                                                      : g.path.tangent(s);
    }
    const ControlWindow& win = g.windows.back();
    spring(speed, speed_rate, win.speed_mps, o.speed_halflife_s, dt);
    spring(mag, mag_rate, win.magnitude, o.speed_halflife_s, dt);
    // s_{i+1} = s_i + v_i (paper §3.2), v in path metres per second here.
    const double step = std::max(speed, 0.0) * dt;
    while (s + step >= g.path.length_m()) grow();
    const Vec2d p0 = g.path.position(s);
    const Vec2d d = g.path.position(s + step) - p0;
    const bool moving = step > 1e-9 && d.norm() > 1e-12;
    const Vec2d dir = moving ? Vec2d(d / d.norm()) : Vec2d::Zero();

    ControlInput& c = t.inputs[static_cast<size_t>(i)];
    c.gait = static_cast<ControlGait>(win.gait_class / 2);
    c.style = static_cast<ControlStyle>(win.gait_class % 2);
    const double magnitude = std::clamp(mag, 0.0, 1.0);
    c.stick = to_world(dir * magnitude);
    if (c.style == ControlStyle::kStrafe && win.cell >= 0) {
      // Travel at direction_rad to the facing: the facing is the stick direction turned by -direction.
      if (moving && magnitude > 0.0) {
        const double cs = std::cos(win.direction_rad), sn = std::sin(win.direction_rad);
        facing = Vec2d(cs * dir.x() - sn * dir.y(), sn * dir.x() + cs * dir.y());
      }
    } else if (c.style == ControlStyle::kStrafe) {
      facing = held;
    } else if (moving && magnitude > 0.0) {
      facing = dir;
    }
    c.facing = to_world(facing);
    t.path[static_cast<size_t>(i)] = to_world(p0);
    g.s_m[static_cast<size_t>(i)] = s;
    g.speed_mps[static_cast<size_t>(i)] = speed;
    g.target_speed_mps[static_cast<size_t>(i)] = win.speed_mps;
    s += step;
  }
  t.validate();
  return g;
}

ControlTrajectory generate_controls(const ControlOptions& options) {
  return std::move(generate_controls_detailed(options).trajectory);
}

std::string controls_csv_header() {
  std::string out = "frame,path_x,path_z,stick_x,stick_z,magnitude";
  for (const char* name : kClassNames) out += fmt::format(",{}", name);
  out += ",facing_x,facing_z\n";
  return out;
}

std::string controls_csv(const ControlTrajectory& t) {
  std::string out = controls_csv_header();
  append_controls_csv_rows(out, t, 0);
  return out;
}

void append_controls_csv_rows(std::string& out, const ControlTrajectory& t, int64_t first_frame) {
  for (int i = 0; i < t.num_frames(); ++i) {
    const ControlInput& c = t.inputs[static_cast<size_t>(i)];
    out += fmt::format("{}", first_frame + i);
    const Vec3 p = t.path.empty() ? Vec3::Zero() : t.path[static_cast<size_t>(i)];
    put(out, p.x());
    put(out, p.z());
    put(out, c.stick.x());
    put(out, c.stick.z());
    put(out, c.stick.norm());
    for (int k = 0; k < kNumControlClasses; ++k) out += c.gait_class() == k ? ",1" : ",0";
    put(out, c.facing.x());
    put(out, c.facing.z());
    out += '\n';
  }
}

void write_controls_csv(const std::string& path, const ControlTrajectory& trajectory) {
  const std::string text = controls_csv(trajectory);
  write_file_atomic(path, text);
}

std::string control_segments_csv(const GeneratedControls& g, int count, double step_m) {
  std::string out = fmt::format("# r1_m {:.6f} {:.6f} r2_m {:.6f} {:.6f}\nsegment,kind,x,z\n", g.radii.r1_min_m,
                                g.radii.r1_max_m, g.radii.r2_min_m, g.radii.r2_max_m);
  const int n = count < 0 ? static_cast<int>(g.segments.size()) : std::min(count, static_cast<int>(g.segments.size()));
  for (int k = 0; k < n; ++k) {
    const ControlSegment& c = g.segments[static_cast<size_t>(k)];
    const int steps = std::max(8, static_cast<int>(std::ceil(c.length_param() / step_m)));
    for (int j = 0; j <= steps; ++j) {
      const Vec2d p = c.position(c.length_param() * j / steps);
      out += fmt::format("{},0", k);
      put(out, p.x());
      put(out, p.y());
      out += '\n';
    }
    const Vec2d pts[3] = {c.x1, c.x2, c.x3};
    for (int j = 0; j < 3; ++j) {
      out += fmt::format("{},{}", k, j + 1);
      put(out, pts[j].x());
      put(out, pts[j].y());
      out += '\n';
    }
  }
  return out;
}

std::string control_path_csv(const ControlPath& path, double step_m) {
  std::string out = "s,x,z,segment\n";
  const int steps = static_cast<int>(std::ceil(path.length_m() / step_m));
  for (int j = 0; j <= steps; ++j) {
    const double s = std::min(path.length_m(), j * step_m);
    const Vec2d p = path.position(s);
    out += fmt::format("{:.6f}", s);
    put(out, p.x());
    put(out, p.y());
    out += fmt::format(",{}\n", path.segment_at(s));
  }
  return out;
}

void write_control_plot_files(const std::string& prefix, const GeneratedControls& g, int segment_count) {
  const std::string controls = controls_csv(g.trajectory);
  const std::string segments = control_segments_csv(g, segment_count);
  const std::string path = control_path_csv(g.path);
  write_file_atomic(prefix + ".csv", controls);
  write_file_atomic(prefix + ".segments.csv", segments);
  write_file_atomic(prefix + ".path.csv", path);
}

}  // namespace trajaug
