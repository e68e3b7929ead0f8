#include "eval/test_sets.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"

namespace trajaug {

namespace {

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
    run(s, g, st, [&](double t) { return rate_deg_s * kDegToRad * t; });
  }
  // A marked turn: the heading changes by `deg` along a smoothstep over `s`
  // seconds, so its angular rate peaks mid-turn.
  void turn(double deg, double s, ControlGait g, ControlStyle st, const std::string& what) {
    TestTurn t;
    t.start = frame();
    const double h0 = heading_;
    run(s, g, st, [&](double u) {
      const double x = std::clamp(u / s, 0.0, 1.0);
      return deg * kDegToRad * x * x * (3.0 - 2.0 * x);
    });
    heading_ = h0 + deg * kDegToRad;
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
    if (std::abs(h[f + half] - h[f - half]) < min_angle_deg * kDegToRad) continue;
    const int a = f - half, b = f + half + 1;
    if (!turns.empty() && a <= turns.back().end) {
      turns.back().end = std::max(turns.back().end, b);
    } else {
      turns.push_back({a, b, ""});
    }
  }
  for (TestTurn& t : turns) {
    const double d = (h[t.end - 1] - h[t.start]) / kDegToRad;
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
  write_file_atomic(path, s);
}

namespace {

constexpr int64_t kMaxUserCsvBytes = int64_t{256} << 20;  // the gamepad reader's cap
constexpr const char* kTurnsHeader = "turn,start,end,label";
constexpr const char* kGamepadHeader = "frame,stick_x,stick_z,gait,facing_x,facing_z";
constexpr const char* kControlsHeader =
    "frame,path_x,path_z,stick_x,stick_z,magnitude,idle_forward,idle_strafe,walk_forward,walk_strafe,run_forward,"
    "run_strafe,facing_x,facing_z";

struct CsvLine {
  int number = 0;
  std::string text;
};

// Lines without their ends (LF, CRLF or CR), a UTF-8 BOM dropped, blank lines skipped.
std::vector<CsvLine> csv_lines(const std::string& text) {
  std::vector<CsvLine> out;
  size_t i = text.size() >= 3 && std::memcmp(text.data(), "\xEF\xBB\xBF", 3) == 0 ? 3 : 0;
  int number = 1;
  size_t start = i;
  for (; i <= text.size(); ++i) {
    const bool end = i == text.size();
    if (end || text[i] == '\n' || text[i] == '\r') {
      const std::string line = text.substr(start, i - start);
      if (line.find_first_not_of(" \t") != std::string::npos) out.push_back({number, line});
      if (!end && text[i] == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      ++number;
      start = i + 1;
    }
  }
  return out;
}

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

std::vector<std::string> csv_cells(const std::string& line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(trimmed(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

std::string joined(const std::vector<std::string>& cells) {
  std::string out;
  for (size_t k = 0; k < cells.size(); ++k) out += (k ? "," : "") + cells[k];
  return out;
}

long long parse_int_cell(const std::string& cell, const std::string& where, const char* column) {
  std::string_view v(cell);
  if (v.size() > 1 && v[0] == '+' && v[1] != '-') v.remove_prefix(1);
  long long x = 0;
  const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);  // locale-independent
  if (v.empty() || ec != std::errc() || p != v.data() + v.size()) {
    fail("{}: column {}: expected an integer, found '{}'", where, column, cell);
  }
  return x;
}

float parse_float_cell(const std::string& cell, const std::string& where, const char* column) {
  std::string_view v(cell);
  if (v.size() > 1 && v[0] == '+' && v[1] != '-') v.remove_prefix(1);
  float x = 0.0f;
  const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
  if (v.empty() || ec != std::errc() || p != v.data() + v.size() || !std::isfinite(x)) {
    fail("{}: column {}: expected a finite decimal number, found '{}'", where, column, cell);
  }
  return x;
}

// The CSV `trajaug controls` writes (controls_csv): its path and magnitude
// columns are checked but not used (the path is the generator's control path,
// not the nominal path of the stick; the magnitude is |stick|).
ControlTrajectory read_generated_controls_csv(const std::string& path, const std::vector<CsvLine>& lines, float fps) {
  static const char* const kOneHot[kNumControlClasses] = {"idle_forward", "idle_strafe", "walk_forward",
                                                          "walk_strafe",  "run_forward", "run_strafe"};
  ControlTrajectory t;
  t.fps = fps;
  t.source = path;
  for (size_t k = 1; k < lines.size(); ++k) {
    const std::string where = fmt::format("{}:{}", path, lines[k].number);
    const std::vector<std::string> cells = csv_cells(lines[k].text);
    if (cells.size() != 14) fail("{}: expected 14 columns ({}), found {}", where, kControlsHeader, cells.size());
    const long long frame = parse_int_cell(cells[0], where, "frame");
    if (frame != t.num_frames()) {
      fail("{}: column frame: expected frame {} (frames count up from 0 by 1), found {}", where, t.num_frames(), frame);
    }
    parse_float_cell(cells[1], where, "path_x");  // checked, not used
    parse_float_cell(cells[2], where, "path_z");
    ControlInput c;
    c.stick = Vec3(parse_float_cell(cells[3], where, "stick_x"), 0.0f, parse_float_cell(cells[4], where, "stick_z"));
    parse_float_cell(cells[5], where, "magnitude");
    int cls = -1;
    for (int j = 0; j < kNumControlClasses; ++j) {
      const std::string& cell = cells[6 + j];
      if (cell != "0" && cell != "1") fail("{}: column {}: expected 0 or 1, found '{}'", where, kOneHot[j], cell);
      if (cell == "1") {
        if (cls >= 0) fail("{}: columns {} and {} are both 1; expected exactly one gait class", where, kOneHot[cls], kOneHot[j]);
        cls = j;
      }
    }
    if (cls < 0) fail("{}: no gait class column is 1; expected exactly one of {}", where, joined({kOneHot, kOneHot + 6}));
    c.gait = static_cast<ControlGait>(cls / 2);
    c.style = static_cast<ControlStyle>(cls % 2);
    c.facing = Vec3(parse_float_cell(cells[12], where, "facing_x"), 0.0f, parse_float_cell(cells[13], where, "facing_z"));
    if (c.stick.norm() > 1.0f + 1e-4f) {
      fail("{}: expected a stick magnitude of at most 1, found {} ({}, {})", where, c.stick.norm(), cells[3], cells[4]);
    }
    if (std::abs(c.facing.norm() - 1.0f) > 1e-3f) {
      fail("{}: expected a unit facing (length within 1e-3 of 1), found length {} ({}, {})", where, c.facing.norm(),
           cells[12], cells[13]);
    }
    if (t.inputs.size() >= static_cast<size_t>(kMaxRecordedFrames)) fail("{}: more than {} frames", where, kMaxRecordedFrames);
    if (t.inputs.empty() || c.gait_class() != t.inputs.back().gait_class()) t.window_starts.push_back(t.num_frames());
    t.inputs.push_back(c);
  }
  if (t.inputs.empty()) fail("{}: no frames after the header; expected at least one", path);
  t.validate();
  return t;
}

}  // namespace

std::vector<TestTurn> read_test_turns_csv(const std::string& path, int frames) {
  if (!std::filesystem::exists(path)) fail("{}: no such turns file", path);
  const std::vector<CsvLine> lines = csv_lines(read_text_file(path, kMaxUserCsvBytes));
  if (lines.empty()) fail("{}: empty file; expected the header '{}'", path, kTurnsHeader);
  const std::vector<std::string> header = csv_cells(lines[0].text);
  if (joined(header) != kTurnsHeader) {
    fail("{}:{}: expected the header '{}', found '{}'", path, lines[0].number, kTurnsHeader, lines[0].text);
  }
  std::vector<TestTurn> turns;
  for (size_t k = 1; k < lines.size(); ++k) {
    const std::string where = fmt::format("{}:{}", path, lines[k].number);
    const std::vector<std::string> cells = csv_cells(lines[k].text);
    if (cells.size() < 4) fail("{}: expected 4 columns ({}), found {}", where, kTurnsHeader, cells.size());
    const long long index = parse_int_cell(cells[0], where, "turn");
    if (index != static_cast<long long>(turns.size())) {
      fail("{}: column turn: expected turn {} (turns count up from 0 by 1), found {}", where, turns.size(), index);
    }
    const long long start = parse_int_cell(cells[1], where, "start");
    const long long end = parse_int_cell(cells[2], where, "end");
    if (start < 0 || end > frames || end <= start) {
      fail("{}: turn {} spans frames [{}, {}); expected a non-empty window inside the set's {} frames (0 <= start < "
           "end <= {})",
           where, index, start, end, frames, frames);
    }
    if (!turns.empty() && start < turns.back().end) {
      fail("{}: turn {} starts at frame {}, before the previous turn ends ({}); expected turns in order, not "
           "overlapping",
           where, index, start, turns.back().end);
    }
    TestTurn t;
    t.start = static_cast<int>(start);
    t.end = static_cast<int>(end);
    t.label = joined({cells.begin() + 3, cells.end()});
    turns.push_back(t);
  }
  return turns;
}

bool is_test_set_file(const std::string& s) {
  if (s.size() < 4) return false;
  std::string ext = s.substr(s.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".csv";
}

std::string test_set_display_name(const std::string& s) {
  return is_test_set_file(s) ? std::filesystem::path(s).stem().string() : s;
}

std::string test_turns_path(const std::string& csv_path) {
  const std::string stem = is_test_set_file(csv_path) ? csv_path.substr(0, csv_path.size() - 4) : csv_path;
  return stem + ".turns.csv";
}

std::vector<Vec3> nominal_path(const ControlTrajectory& c, const SimulationOptions& speeds) {
  std::vector<Vec3> path;
  path.reserve(c.inputs.size());
  Vec3 pos = Vec3::Zero();
  Quat heading = Quat::Identity();  // a forward gait's facing: the last stick direction
  const float dt = 1.0f / c.fps;
  for (const ControlInput& in : c.inputs) {
    if (in.stick.norm() > 1e-6f) heading = quat_yaw(yaw_of(in.stick));
    const Quat facing = in.style == ControlStyle::kStrafe ? quat_yaw(yaw_of(in.facing)) : heading;
    pos += desired_velocity(in, facing, speeds) * dt;
    path.push_back(pos);
  }
  return path;
}

TestSet user_test_set(const std::string& csv_path, const SimulationOptions& speeds, float fps, float file_fps) {
  if (!(fps >= 10.0f && fps <= 1000.0f)) fail("{}: rate {} Hz; expected 10..1000", csv_path, fps);
  if (!is_test_set_file(csv_path)) fail("test set '{}': expected a controls file ending in .csv", csv_path);
  if (!std::filesystem::is_regular_file(csv_path)) {
    fail("{}: no such test set file; expected a gamepad CSV ({}) or a `trajaug controls` CSV", csv_path, kGamepadHeader);
  }
  if (file_fps > 0.0f && std::abs(file_fps - fps) > 1e-3f) {
    fail("{}: recorded at {:g} Hz, but the database runs at {:g} Hz; expected the same rate (a set played at another "
         "rate steers faster or slower than it was recorded: resample the log, or use a database at {:g} Hz)",
         csv_path, file_fps, fps, file_fps);
  }
  TestSet set;
  set.name = test_set_display_name(csv_path);
  const std::vector<CsvLine> lines = csv_lines(read_text_file(csv_path, kMaxUserCsvBytes));
  const std::string header = lines.empty() ? std::string() : joined(csv_cells(lines[0].text));
  if (header == kControlsHeader) {
    set.controls = read_generated_controls_csv(csv_path, lines, fps);
  } else if (header == kGamepadHeader || lines.empty()) {
    set.controls = read_control_csv(csv_path, fps);  // names FILE:LINE for every fault
  } else {
    fail("{}:{}: expected the header '{}' (a gamepad log) or '{}' (written by trajaug controls), found '{}'", csv_path,
         lines[0].number, kGamepadHeader, kControlsHeader, lines[0].text);
  }
  set.controls.source = csv_path;
  set.controls.path = nominal_path(set.controls, speeds);
  const std::string turns = test_turns_path(csv_path);
  set.turns = std::filesystem::exists(turns) ? read_test_turns_csv(turns, set.controls.num_frames())
                                             : detect_turns(set.controls);
  set.validate();
  return set;
}

}  // namespace trajaug
