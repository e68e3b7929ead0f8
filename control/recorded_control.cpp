#include "control/recorded_control.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"

namespace trajaug {

namespace {

constexpr int64_t kMaxControlCsvBytes = int64_t{256} << 20;
const char* const kBlockNames[5] = {"positions", "velocities", "accelerations", "rotations", "angular velocities"};
const char* const kCsvHeader = "frame,stick_x,stick_z,gait,facing_x,facing_z";

bool all_finite(const std::vector<Vec3>& v, size_t* bad) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!v[i].allFinite()) {
      *bad = i;
      return false;
    }
  }
  return true;
}

// Radius of Holden's speed ellipse along the unit character-frame direction
// (dx, dz): the speed a full stick gives when the velocity points that way.
float ellipse_radius(float dx, float dz, float side, float forward, float backward) {
  const float f = dz >= 0.0f ? forward : backward;
  const float q = (dx / side) * (dx / side) + (dz / f) * (dz / f);
  return 1.0f / std::sqrt(q);
}

void window_starts_from_classes(ControlTrajectory& t) {
  t.window_starts.clear();
  for (int i = 0; i < t.num_frames(); ++i) {
    if (i == 0 || t.inputs[i].gait_class() != t.inputs[i - 1].gait_class()) t.window_starts.push_back(i);
  }
}

// One line of a text file without its end (LF, CRLF or CR).
struct TextLine {
  int number = 0;
  std::string text;
};

std::vector<TextLine> split_lines(const std::string& text) {
  std::vector<TextLine> out;
  size_t i = 0;
  if (text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0) i = 3;  // UTF-8 BOM
  int number = 1;
  size_t start = i;
  for (; i <= text.size(); ++i) {
    const bool end = i == text.size();
    if (end || text[i] == '\n' || text[i] == '\r') {
      if (!(end && start == i)) out.push_back({number, text.substr(start, i - start)});
      if (!end && text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      ++number;
      start = i + 1;
    }
  }
  return out;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

// from_chars refuses a leading '+'; accept one (not "+-").
std::string_view strip_plus(const std::string& s) {
  std::string_view v(s);
  if (v.size() > 1 && v[0] == '+' && v[1] != '-' && v[1] != '+') v.remove_prefix(1);
  return v;
}

float parse_float(const std::string& cell, const std::string& where, const char* column) {
  const std::string_view v = strip_plus(cell);
  float x = 0.0f;
  const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);  // locale-independent
  if (v.empty() || ec != std::errc() || p != v.data() + v.size() || !std::isfinite(x)) {
    fail("{}: column {}: expected a finite decimal number, found '{}'", where, column, cell);
  }
  return x;
}

long long parse_frame(const std::string& cell, const std::string& where) {
  const std::string_view v = strip_plus(cell);
  long long x = 0;
  const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || ec != std::errc() || p != v.data() + v.size()) {
    fail("{}: column frame: expected an integer frame number, found '{}'", where, cell);
  }
  return x;
}

}  // namespace

void RecordedSimulation::validate() const {
  const size_t n = velocities.size();
  const size_t counts[5] = {positions.size(), velocities.size(), accelerations.size(), rotations.size(),
                            angular_velocities.size()};
  for (int b = 0; b < 5; ++b) {
    if (counts[b] != n) {
      fail("{}: block {} ({}) has {} frames but the velocities have {}; expected every block to have the same count",
           source, b + 1, kBlockNames[b], counts[b], n);
    }
  }
  if (n == 0) fail("{}: no frames; expected at least one", source);
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("{}: rate {} Hz is not positive", source, fps);
  const std::vector<Vec3>* vec_blocks[4] = {&positions, &velocities, &accelerations, &angular_velocities};
  const int vec_block_index[4] = {0, 1, 2, 4};
  for (int k = 0; k < 4; ++k) {
    size_t bad = 0;
    if (!all_finite(*vec_blocks[k], &bad)) {
      fail("{}: block {} ({}) frame {} is not finite", source, vec_block_index[k] + 1, kBlockNames[vec_block_index[k]],
           bad);
    }
  }
  for (size_t i = 0; i < n; ++i) {
    const Quat& q = rotations[i];
    if (!q.coeffs().allFinite()) fail("{}: block 4 (rotations) frame {} is not finite", source, i);
    if (std::abs(q.norm() - 1.0f) > 1e-3f) {
      fail("{}: block 4 (rotations) frame {} has norm {}; expected a unit quaternion (within 1e-3)", source, i,
           q.norm());
    }
  }
}

RecordedSimulation read_recorded_simulation(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxRecordedFileBytes);
  BinaryReader r(bytes.data(), bytes.size(), path);
  RecordedSimulation sim;
  sim.source = path;
  uint32_t first_count = 0;
  std::vector<float> raw;
  for (int b = 0; b < 5; ++b) {
    const std::string what = fmt::format("block {} ({}) frame count", b + 1, kBlockNames[b]);
    const uint32_t count = r.get<uint32_t>(what.c_str());
    if (count > kMaxRecordedFrames) {
      fail("{}: corrupt: block {} ({}) declares {} frames, above the cap of {}", path, b + 1, kBlockNames[b], count,
           kMaxRecordedFrames);
    }
    if (b == 0) {
      first_count = count;
    } else if (count != first_count) {
      fail("{}: block {} ({}) has {} frames but block 1 (positions) has {}; expected every block to have the same "
           "count",
           path, b + 1, kBlockNames[b], count, first_count);
    }
    const int dim = b == 3 ? 4 : 3;
    const std::string data_what = fmt::format("block {} ({}) data", b + 1, kBlockNames[b]);
    r.get_array(raw, static_cast<size_t>(count) * dim, data_what.c_str());
    if (b == 3) {
      sim.rotations.resize(count);
      for (uint32_t i = 0; i < count; ++i) {
        sim.rotations[i] = Quat(raw[4 * i], raw[4 * i + 1], raw[4 * i + 2], raw[4 * i + 3]);  // w, x, y, z
      }
    } else {
      std::vector<Vec3>& out = b == 0   ? sim.positions
                               : b == 1 ? sim.velocities
                               : b == 2 ? sim.accelerations
                                        : sim.angular_velocities;
      out.resize(count);
      for (uint32_t i = 0; i < count; ++i) out[i] = Vec3(raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]);
    }
  }
  if (r.remaining() != 0) {
    fail("{}: {} trailing bytes after block 5 (angular velocities); expected the file to end at byte {}", path,
         r.remaining(), r.pos());
  }
  sim.validate();
  return sim;
}

void write_recorded_simulation(const std::string& path, const RecordedSimulation& sim) {
  sim.validate();
  BinaryWriter w;
  const uint32_t n = static_cast<uint32_t>(sim.num_frames());
  auto put_vec3 = [&](const std::vector<Vec3>& v) {
    w.put<uint32_t>(n);
    for (const Vec3& x : v) {
      w.put<float>(x.x());
      w.put<float>(x.y());
      w.put<float>(x.z());
    }
  };
  put_vec3(sim.positions);
  put_vec3(sim.velocities);
  put_vec3(sim.accelerations);
  w.put<uint32_t>(n);
  for (const Quat& q : sim.rotations) {
    w.put<float>(q.w());
    w.put<float>(q.x());
    w.put<float>(q.y());
    w.put<float>(q.z());
  }
  put_vec3(sim.angular_velocities);
  write_file_atomic(path, w.bytes().data(), w.bytes().size());
}

RecordedControlOptions RecordedControlOptions::for_simulation(const SimulationOptions& sim) {
  RecordedControlOptions o;
  o.walk_forward_mps = sim.walk_forward_mps;
  o.walk_side_mps = sim.walk_side_mps;
  o.walk_backward_mps = sim.walk_back_mps;
  o.run_forward_mps = sim.run_forward_mps;
  o.run_side_mps = sim.run_side_mps;
  o.run_backward_mps = sim.run_back_mps;
  return o;
}

void RecordedControlOptions::validate() const {
  auto positive = [](float v, const char* name) {
    if (!(v > 0.0f) || !std::isfinite(v)) fail("recorded control option {}: expected a positive number, found {}", name, v);
  };
  if (!(idle_below_mps >= 0.0f) || !std::isfinite(idle_below_mps)) {
    fail("recorded control option idle_below_mps: expected >= 0, found {}", idle_below_mps);
  }
  if (!(run_fraction > 0.0f && run_fraction < 1.0f)) {
    fail("recorded control option run_fraction: expected a value in (0, 1), found {}", run_fraction);
  }
  if (!(strafe_beyond_deg > 0.0f && strafe_beyond_deg < 180.0f)) {
    fail("recorded control option strafe_beyond_deg: expected a value in (0, 180), found {}", strafe_beyond_deg);
  }
  if (min_strafe_frames < 0) fail("recorded control option min_strafe_frames: expected >= 0, found {}", min_strafe_frames);
  positive(walk_forward_mps, "walk_forward_mps");
  positive(walk_side_mps, "walk_side_mps");
  positive(walk_backward_mps, "walk_backward_mps");
  positive(run_forward_mps, "run_forward_mps");
  positive(run_side_mps, "run_side_mps");
  positive(run_backward_mps, "run_backward_mps");
  if (run_forward_mps <= walk_forward_mps || run_side_mps <= walk_side_mps || run_backward_mps <= walk_backward_mps) {
    fail("recorded control options: every run speed must exceed the walk speed of the same direction (found walk "
         "{}/{}/{}, run {}/{}/{} m/s forward/side/backward)",
         walk_forward_mps, walk_side_mps, walk_backward_mps, run_forward_mps, run_side_mps, run_backward_mps);
  }
  if (!std::isfinite(position_lead_velocity_s) || !std::isfinite(position_lead_acceleration_s2)) {
    fail("recorded control options: the position lead coefficients must be finite");
  }
}

ControlTrajectory recorded_to_control(const RecordedSimulation& sim, const RecordedControlOptions& o) {
  sim.validate();
  o.validate();
  const int n = sim.num_frames();
  const float dt = 1.0f / sim.fps;
  ControlTrajectory t;
  t.fps = sim.fps;
  t.source = sim.source;
  t.inputs.resize(n);
  t.path.resize(n);

  for (int i = 0; i < n; ++i) {
    ControlInput& c = t.inputs[i];
    Vec3 f = sim.rotations[i] * Vec3::UnitZ();
    f.y() = 0.0f;
    if (f.norm() < 1e-4f) fail("{}: frame {}: the facing (rotation * +Z) is vertical; expected a yaw rotation", sim.source, i);
    f.normalize();
    c.facing = f;
    const Vec3 v(sim.velocities[i].x(), 0.0f, sim.velocities[i].z());
    const float speed = v.norm();
    if (speed < o.idle_below_mps || speed == 0.0f) {
      c.gait = ControlGait::kIdle;
      c.style = ControlStyle::kForward;
      c.stick = Vec3::Zero();
      continue;
    }
    const Vec3 u = v / speed;
    // The velocity's direction in the facing frame: +Z = f, +X = f's left (f.z, 0, -f.x).
    const float ux = u.x() * f.z() - u.z() * f.x();
    const float uz = u.dot(f);
    const float r_walk = ellipse_radius(ux, uz, o.walk_side_mps, o.walk_forward_mps, o.walk_backward_mps);
    const float r_run = ellipse_radius(ux, uz, o.run_side_mps, o.run_forward_mps, o.run_backward_mps);
    const bool run = speed > r_walk + o.run_fraction * (r_run - r_walk);
    c.gait = run ? ControlGait::kRun : ControlGait::kWalk;
    c.stick = u * std::min(1.0f, speed / (run ? r_run : r_walk));
    c.stick.y() = 0.0f;
    const float angle_deg = std::atan2(std::abs(ux), uz) * kRadToDegF;
    c.style = angle_deg > o.strafe_beyond_deg ? ControlStyle::kStrafe : ControlStyle::kForward;
  }

  // Short strafe runs are forward turns (the velocity swings ahead of the facing).
  if (o.min_strafe_frames > 0) {
    for (int i = 0; i < n;) {
      if (t.inputs[i].style != ControlStyle::kStrafe) {
        ++i;
        continue;
      }
      int j = i;
      while (j < n && t.inputs[j].style == ControlStyle::kStrafe) ++j;
      if (j - i < o.min_strafe_frames) {
        for (int k = i; k < j; ++k) t.inputs[k].style = ControlStyle::kForward;
      }
      i = j;
    }
  }

  // The path: the simulated position (the block's lead removed), integrated with
  // the trapezoid rule in double so 10^4 frames accumulate no float drift.
  const Vec3 p0 = sim.positions[0] - o.position_lead_velocity_s * sim.velocities[0] -
                  o.position_lead_acceleration_s2 * sim.accelerations[0];
  double px = p0.x(), pz = p0.z();
  t.path[0] = Vec3(static_cast<float>(px), 0.0f, static_cast<float>(pz));
  for (int i = 1; i < n; ++i) {
    px += 0.5 * (static_cast<double>(sim.velocities[i - 1].x()) + sim.velocities[i].x()) * dt;
    pz += 0.5 * (static_cast<double>(sim.velocities[i - 1].z()) + sim.velocities[i].z()) * dt;
    t.path[i] = Vec3(static_cast<float>(px), 0.0f, static_cast<float>(pz));
  }
  window_starts_from_classes(t);
  t.validate();
  return t;
}

ControlTrajectory load_recorded_control(const std::string& path, const RecordedControlOptions& options) {
  return recorded_to_control(read_recorded_simulation(path), options);
}

std::pair<ControlTrajectory, ControlTrajectory> split_recorded(const ControlTrajectory& t, double train_fraction) {
  if (!(train_fraction > 0.0 && train_fraction < 1.0)) {
    fail("control trajectory '{}': split fraction {} is outside (0, 1)", t.source, train_fraction);
  }
  const int n = t.num_frames();
  const int cut = static_cast<int>(std::llround(train_fraction * n));
  if (cut <= 0 || cut >= n) {
    fail("control trajectory '{}': splitting {} frames at {} leaves an empty part; expected at least one frame on "
         "each side",
         t.source, n, train_fraction);
  }
  std::pair<ControlTrajectory, ControlTrajectory> out;
  ControlTrajectory* parts[2] = {&out.first, &out.second};
  const int begin[2] = {0, cut}, end[2] = {cut, n};
  for (int k = 0; k < 2; ++k) {
    ControlTrajectory& p = *parts[k];
    p.fps = t.fps;
    p.source = fmt::format("{} [frames {}-{})", t.source, begin[k], end[k]);
    p.inputs.assign(t.inputs.begin() + begin[k], t.inputs.begin() + end[k]);
    if (!t.path.empty()) p.path.assign(t.path.begin() + begin[k], t.path.begin() + end[k]);
    for (int s : t.window_starts) {
      if (s >= begin[k] && s < end[k]) p.window_starts.push_back(s - begin[k]);
    }
    if (!t.window_starts.empty() && (p.window_starts.empty() || p.window_starts[0] != 0)) {
      p.window_starts.insert(p.window_starts.begin(), 0);
    }
  }
  return out;
}

void parse_gamepad_gait(const std::string& cell, const std::string& where, ControlGait* gait, ControlStyle* style) {
  static const char* const kNames[kNumControlClasses] = {"idle", "idle_strafe", "walk", "walk_strafe", "run",
                                                         "run_strafe"};
  for (int k = 0; k < kNumControlClasses; ++k) {
    if (cell == kNames[k]) {
      *gait = static_cast<ControlGait>(k / 2);
      *style = static_cast<ControlStyle>(k % 2);
      return;
    }
  }
  fail("{}: column gait: expected one of idle, walk, run, idle_strafe, walk_strafe, run_strafe, found '{}'", where,
       cell);
}

std::string gamepad_gait_name(const ControlInput& c) {
  std::string s = control_gait_name(c.gait);
  if (c.style == ControlStyle::kStrafe) s += "_strafe";
  return s;
}

ControlTrajectory read_control_csv(const std::string& path, float fps) {
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("{}: rate {} Hz is not positive", path, fps);
  const std::string text = read_text_file(path, kMaxControlCsvBytes);
  ControlTrajectory t;
  t.fps = fps;
  t.source = path;
  bool header = false;
  for (const TextLine& line : split_lines(text)) {
    if (trim(line.text).empty()) continue;
    const std::string where = fmt::format("{}:{}", path, line.number);
    const std::vector<std::string> cells = split_cells(line.text);
    if (!header) {
      std::string found;
      for (size_t k = 0; k < cells.size(); ++k) found += (k ? "," : "") + cells[k];
      if (found != kCsvHeader) fail("{}: expected the header '{}', found '{}'", where, kCsvHeader, line.text);
      header = true;
      continue;
    }
    if (cells.size() != 6) {
      fail("{}: expected 6 columns ({}), found {}", where, kCsvHeader, cells.size());
    }
    const long long frame = parse_frame(cells[0], where);
    if (frame != t.num_frames()) {
      fail("{}: column frame: expected frame {} (frames count up from 0 by 1), found {}", where, t.num_frames(), frame);
    }
    ControlInput c;
    c.stick = Vec3(parse_float(cells[1], where, "stick_x"), 0.0f, parse_float(cells[2], where, "stick_z"));
    parse_gamepad_gait(cells[3], where, &c.gait, &c.style);
    c.facing = Vec3(parse_float(cells[4], where, "facing_x"), 0.0f, parse_float(cells[5], where, "facing_z"));
    if (c.stick.norm() > 1.0f + 1e-4f) {
      fail("{}: expected a stick magnitude of at most 1, found {} ({}, {})", where, c.stick.norm(), cells[1], cells[2]);
    }
    if (std::abs(c.facing.norm() - 1.0f) > 1e-3f) {
      fail("{}: expected a unit facing (length within 1e-3 of 1), found length {} ({}, {})", where, c.facing.norm(),
           cells[4], cells[5]);
    }
    if (t.inputs.size() >= static_cast<size_t>(kMaxRecordedFrames)) {
      fail("{}: more than {} frames; the cap is {}", where, kMaxRecordedFrames, kMaxRecordedFrames);
    }
    t.inputs.push_back(c);
  }
  if (!header) fail("{}: empty file; expected the header '{}' and at least one frame", path, kCsvHeader);
  if (t.inputs.empty()) fail("{}: no frames after the header; expected at least one", path);
  window_starts_from_classes(t);
  t.validate();
  return t;
}

void write_control_csv(const std::string& path, const ControlTrajectory& t) {
  t.validate();
  std::string out = std::string(kCsvHeader) + "\n";
  out.reserve(out.size() + t.inputs.size() * 64);
  for (int i = 0; i < t.num_frames(); ++i) {
    const ControlInput& c = t.inputs[i];
    // fmt's "{}" is the shortest round-trip form and ignores the locale.
    fmt::format_to(std::back_inserter(out), "{},{},{},{},{},{}\n", i, c.stick.x(), c.stick.z(), gamepad_gait_name(c),
                   c.facing.x(), c.facing.z());
  }
  write_file_atomic(path, out);
}

}  // namespace trajaug
