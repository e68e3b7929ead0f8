#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "control/recorded_control.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "tests/error_of.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::error_of;

const std::string kWalk = test_fixture::recording("simulation_walk.bin");
const std::string kRun = test_fixture::recording("simulation_run.bin");

// Scratch files live in one folder per process, removed when the suite exits.
struct ScratchDir {
  std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("trajaug_recorded_" + std::to_string(::getpid()));
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

std::string temp_path(const std::string& name) {
  static ScratchDir scratch;
  std::filesystem::create_directories(scratch.dir);
  return (scratch.dir / name).string();
}

void write_bytes(const std::string& path, const std::vector<uint8_t>& b) { write_file_atomic(path, b.data(), b.size()); }
void write_text(const std::string& path, const std::string& s) { write_file_atomic(path, s); }

const RecordedSimulation& walk_sim() {
  static const RecordedSimulation s = read_recorded_simulation(kWalk);
  return s;
}
const RecordedSimulation& run_sim() {
  static const RecordedSimulation s = read_recorded_simulation(kRun);
  return s;
}

int count_gait(const ControlTrajectory& t, ControlGait g) {
  int n = 0;
  for (const auto& c : t.inputs) n += c.gait == g;
  return n;
}
int count_style(const ControlTrajectory& t, ControlStyle s) {
  int n = 0;
  for (const auto& c : t.inputs) n += c.style == s && c.gait != ControlGait::kIdle;
  return n;
}

// A constant-velocity recording facing +Z.
RecordedSimulation constant(const Vec3& velocity, int frames) {
  RecordedSimulation s;
  s.source = "constant";
  for (int i = 0; i < frames; ++i) {
    s.positions.push_back(velocity * (i / 60.0f));
    s.velocities.push_back(velocity);
    s.accelerations.push_back(Vec3::Zero());
    s.rotations.push_back(Quat::Identity());
    s.angular_velocities.push_back(Vec3::Zero());
  }
  return s;
}

TEST(RecordedControl, BothShippedRecordingsLoad) {
  EXPECT_EQ(walk_sim().num_frames(), 9147);
  EXPECT_EQ(run_sim().num_frames(), 6264);
  EXPECT_EQ(walk_sim().source, kWalk);
  EXPECT_FLOAT_EQ(walk_sim().fps, 60.0f);
}

TEST(RecordedControl, DerivedStickIsFiniteBoundedAndHasTheRecordedGaits) {
  const ControlTrajectory walk = recorded_to_control(walk_sim());
  const ControlTrajectory run = recorded_to_control(run_sim());
  for (const ControlTrajectory* t : {&walk, &run}) {
    ASSERT_EQ(t->path.size(), t->inputs.size());
    EXPECT_NO_THROW(t->validate());
    EXPECT_FLOAT_EQ(t->fps, 60.0f);
    for (const auto& c : t->inputs) {
      ASSERT_TRUE(c.stick.allFinite());
      ASSERT_LE(c.stick.norm(), 1.0f + 1e-5f);
      ASSERT_EQ(c.stick.y(), 0.0f);
      if (c.gait == ControlGait::kIdle) {
        ASSERT_EQ(c.stick.norm(), 0.0f);
      }
    }
    // The person stood, and strafed for about a third of the moving frames.
    EXPECT_GT(count_gait(*t, ControlGait::kIdle), 0);
    const int moving = t->num_frames() - count_gait(*t, ControlGait::kIdle);
    const double strafe = static_cast<double>(count_style(*t, ControlStyle::kStrafe)) / moving;
    EXPECT_GT(strafe, 0.15);
    EXPECT_LT(strafe, 0.45);
    EXPECT_EQ(t->window_starts.front(), 0);
  }
  // The walk recording walks (nothing reaches the run ellipses); the run recording runs most of the time.
  EXPECT_GT(count_gait(walk, ControlGait::kWalk), walk.num_frames() * 9 / 10);
  EXPECT_EQ(count_gait(walk, ControlGait::kRun), 0);
  EXPECT_GT(count_gait(run, ControlGait::kRun), run.num_frames() / 2);
  EXPECT_GT(count_gait(run, ControlGait::kWalk), 0);  // accelerating from and slowing to a stop
}

TEST(RecordedControl, PathIsTheIntegratedVelocityAndMatchesTheLeadCorrectedPositions) {
  const RecordedControlOptions o;
  for (const RecordedSimulation* s : {&walk_sim(), &run_sim()}) {
    const ControlTrajectory t = recorded_to_control(*s, o);
    double length = 0.0, speed_sum = 0.0, worst = 0.0;
    for (int i = 0; i < t.num_frames(); ++i) {
      if (i > 0) length += (t.path[i] - t.path[i - 1]).norm();
      Vec3 v = s->velocities[i];
      v.y() = 0.0f;
      speed_sum += v.norm();
      const Vec3 sim_pos = s->positions[i] - o.position_lead_velocity_s * s->velocities[i] -
                           o.position_lead_acceleration_s2 * s->accelerations[i];
      worst = std::max(worst, static_cast<double>((t.path[i] - sim_pos).norm()));
    }
    const double mean_speed = speed_sum / t.num_frames();
    const double duration = (t.num_frames() - 1) / 60.0;
    EXPECT_NEAR(length / (mean_speed * duration), 1.0, 0.01) << s->source;
    EXPECT_GT(length, 100.0) << s->source;  // minutes of walking, not a few metres
    // The position block is the path shifted ahead by the README's lead.
    EXPECT_LT(worst, 0.01) << s->source;
    EXPECT_EQ(t.path[0], Vec3::Zero());
  }
}

TEST(RecordedControl, StickMappingInvertsTheGaitSpeedEllipse) {
  const RecordedControlOptions o;
  // Backward at 1 m/s: walk, strafe, stick 1 / 1.25 backwards.
  ControlTrajectory t = recorded_to_control(constant(Vec3(0.0f, 0.0f, -1.0f), 30), o);
  EXPECT_EQ(t.inputs[5].gait, ControlGait::kWalk);
  EXPECT_EQ(t.inputs[5].style, ControlStyle::kStrafe);
  EXPECT_NEAR(t.inputs[5].stick.z(), -0.8f, 1e-5f);
  EXPECT_NEAR(t.inputs[5].facing.z(), 1.0f, 1e-6f);
  // Sideways at 2.7 m/s: above the side threshold (1.5 + 0.5 * 1.5 = 2.25): run, stick 2.7 / 3.
  t = recorded_to_control(constant(Vec3(2.7f, 0.0f, 0.0f), 30), o);
  EXPECT_EQ(t.inputs[5].gait, ControlGait::kRun);
  EXPECT_EQ(t.inputs[5].style, ControlStyle::kStrafe);
  EXPECT_NEAR(t.inputs[5].stick.x(), 0.9f, 1e-5f);
  // Forward at 2.0 m/s: walk (threshold 2.875), faster than the walk speed: clamped to 1.
  t = recorded_to_control(constant(Vec3(0.0f, 0.0f, 2.0f), 30), o);
  EXPECT_EQ(t.inputs[5].gait, ControlGait::kWalk);
  EXPECT_EQ(t.inputs[5].style, ControlStyle::kForward);
  EXPECT_NEAR(t.inputs[5].stick.norm(), 1.0f, 1e-6f);
  // Forward at 3.2 m/s: run at 0.8.
  t = recorded_to_control(constant(Vec3(0.0f, 0.0f, 3.2f), 30), o);
  EXPECT_EQ(t.inputs[5].gait, ControlGait::kRun);
  EXPECT_NEAR(t.inputs[5].stick.z(), 0.8f, 1e-5f);
  // Under the idle speed: idle, zero stick.
  t = recorded_to_control(constant(Vec3(0.2f, 0.0f, 0.0f), 30), o);
  EXPECT_EQ(t.inputs[5].gait, ControlGait::kIdle);
  EXPECT_EQ(t.inputs[5].stick, Vec3::Zero());
  EXPECT_EQ(t.window_starts, std::vector<int>{0});
}

TEST(RecordedControl, ShortStrafeRunsAreForwardTurns) {
  RecordedSimulation s = constant(Vec3(0.0f, 0.0f, 1.5f), 60);
  for (int i = 20; i < 25; ++i) s.velocities[i] = Vec3(1.5f, 0.0f, 0.0f);  // 5 frames sideways
  for (int i = 40; i < 60; ++i) s.velocities[i] = Vec3(1.5f, 0.0f, 0.0f);  // 20 frames sideways
  RecordedControlOptions o;
  ControlTrajectory t = recorded_to_control(s, o);
  EXPECT_EQ(t.inputs[22].style, ControlStyle::kForward);
  EXPECT_EQ(t.inputs[45].style, ControlStyle::kStrafe);
  EXPECT_EQ(t.window_starts, (std::vector<int>{0, 40}));
  o.min_strafe_frames = 0;
  t = recorded_to_control(s, o);
  EXPECT_EQ(t.inputs[22].style, ControlStyle::kStrafe);
  EXPECT_EQ(t.window_starts, (std::vector<int>{0, 20, 25, 40}));
}

TEST(RecordedControl, OptionsAreValidated) {
  RecordedControlOptions o;
  o.run_fraction = 1.0f;
  EXPECT_NE(error_of([&] { o.validate(); }).find("run_fraction"), std::string::npos);
  o = {};
  o.run_side_mps = 1.0f;  // below walking sideways
  EXPECT_NE(error_of([&] { o.validate(); }).find("run speed"), std::string::npos);
  o = {};
  o.strafe_beyond_deg = 0.0f;
  EXPECT_THROW(o.validate(), Error);
  o = {};
  o.min_strafe_frames = -1;
  EXPECT_THROW(o.validate(), Error);
}

TEST(RecordedControl, SimulationFileRoundTrips) {
  const std::string p = temp_path("round.bin");
  write_recorded_simulation(p, walk_sim());
  EXPECT_EQ(read_binary_file(p, 1 << 30), read_binary_file(kWalk, 1 << 30));  // byte-identical
  const RecordedSimulation back = read_recorded_simulation(p);
  ASSERT_EQ(back.num_frames(), walk_sim().num_frames());
  EXPECT_EQ(back.rotations[100].coeffs(), walk_sim().rotations[100].coeffs());
  EXPECT_EQ(back.positions[9000], walk_sim().positions[9000]);
}

TEST(RecordedControl, TruncatedFileIsRefusedWithTheFileNamed) {
  std::vector<uint8_t> b = read_binary_file(kRun, 1 << 30);
  for (size_t keep : {size_t{0}, size_t{2}, size_t{4 + 12 * 100}, b.size() - 1}) {
    const std::string p = temp_path("truncated.bin");
    write_bytes(p, std::vector<uint8_t>(b.begin(), b.begin() + keep));
    const std::string e = error_of([&] { read_recorded_simulation(p); });
    EXPECT_NE(e.find(p), std::string::npos) << keep << ": " << e;
    EXPECT_NE(e.find("truncated"), std::string::npos) << keep << ": " << e;
  }
}

TEST(RecordedControl, MismatchedCountsAreRefused) {
  std::vector<uint8_t> b = read_binary_file(kRun, 1 << 30);
  const uint32_t n = 6264;
  // The velocity block's count sits after the position block.
  const size_t at = 4 + size_t{n} * 12;
  const uint32_t fewer = n - 1;
  std::memcpy(b.data() + at, &fewer, 4);
  const std::string p = temp_path("mismatch.bin");
  write_bytes(p, b);
  const std::string e = error_of([&] { read_recorded_simulation(p); });
  EXPECT_NE(e.find(p), std::string::npos) << e;
  EXPECT_NE(e.find("block 2 (velocities) has 6263 frames"), std::string::npos) << e;
}

TEST(RecordedControl, HugeCountIsRefusedBeforeAllocating) {
  std::vector<uint8_t> b = read_binary_file(kRun, 1 << 30);
  const uint32_t huge = 0xFFFFFFF0u;
  std::memcpy(b.data(), &huge, 4);
  const std::string p = temp_path("huge.bin");
  write_bytes(p, b);
  const std::string e = error_of([&] { read_recorded_simulation(p); });
  EXPECT_NE(e.find(p), std::string::npos) << e;
  EXPECT_NE(e.find("cap"), std::string::npos) << e;
}

TEST(RecordedControl, TrailingBytesAreRefused) {
  std::vector<uint8_t> b = read_binary_file(kRun, 1 << 30);
  b.push_back(0);
  b.push_back(0);
  const std::string p = temp_path("trailing.bin");
  write_bytes(p, b);
  const std::string e = error_of([&] { read_recorded_simulation(p); });
  EXPECT_NE(e.find(p), std::string::npos) << e;
  EXPECT_NE(e.find("2 trailing bytes"), std::string::npos) << e;
}

TEST(RecordedControl, NonFiniteValueIsRefused) {
  std::vector<uint8_t> b = read_binary_file(kRun, 1 << 30);
  const uint32_t n = 6264;
  const float nan = std::nanf("");
  // Acceleration of frame 7, z component.
  std::memcpy(b.data() + 4 + n * 12 + 4 + n * 12 + 4 + 7 * 12 + 8, &nan, 4);
  const std::string p = temp_path("nan.bin");
  write_bytes(p, b);
  const std::string e = error_of([&] { read_recorded_simulation(p); });
  EXPECT_NE(e.find(p), std::string::npos) << e;
  EXPECT_NE(e.find("block 3 (accelerations) frame 7 is not finite"), std::string::npos) << e;
}

TEST(RecordedControl, NonUnitRotationIsRefused) {
  std::vector<uint8_t> b = read_binary_file(kRun, 1 << 30);
  const uint32_t n = 6264;
  const size_t rot = 3 * (4 + size_t{n} * 12) + 4;
  const float w = 0.5f;  // frame 11's w
  std::memcpy(b.data() + rot + 11 * 16, &w, 4);
  const std::string p = temp_path("nonunit.bin");
  write_bytes(p, b);
  const std::string e = error_of([&] { read_recorded_simulation(p); });
  EXPECT_NE(e.find(p), std::string::npos) << e;
  EXPECT_NE(e.find("rotations) frame 11"), std::string::npos) << e;
  EXPECT_NE(e.find("unit quaternion"), std::string::npos) << e;
}

TEST(RecordedControl, MissingFileIsRefusedWithItsName) {
  const std::string e = error_of([] { read_recorded_simulation("/nonexistent/simulation_x.bin"); });
  EXPECT_NE(e.find("/nonexistent/simulation_x.bin"), std::string::npos) << e;
}

TEST(RecordedControl, SplitGivesTwoThirdsAndOneThird) {
  const ControlTrajectory t = load_recorded_control(kWalk);
  const auto [train, test] = split_recorded(t, kRecordedTrainFraction);
  EXPECT_EQ(train.num_frames(), 6098);  // round(9147 * 2 / 3)
  EXPECT_EQ(test.num_frames(), 3049);
  EXPECT_EQ(train.path.size(), 6098u);
  EXPECT_EQ(test.path.size(), 3049u);
  EXPECT_EQ(test.path[0], t.path[6098]);
  EXPECT_EQ(test.inputs.back().stick, t.inputs.back().stick);
  EXPECT_NO_THROW(train.validate());
  EXPECT_NO_THROW(test.validate());
  EXPECT_EQ(test.window_starts.front(), 0);
  EXPECT_NE(train.source.find("[frames 0-6098)"), std::string::npos);
  EXPECT_NE(test.source.find("[frames 6098-9147)"), std::string::npos);
  EXPECT_EQ(split_recorded(t, 0.5).first.num_frames(), 4574);
  EXPECT_THROW(split_recorded(t, 0.0), Error);
  EXPECT_THROW(split_recorded(t, 1.0), Error);
  ControlTrajectory one;
  one.inputs.resize(1);
  EXPECT_THROW(split_recorded(one, 0.5), Error);
}

TEST(RecordedControl, CsvRoundTripIsExact) {
  const ControlTrajectory t = load_recorded_control(kRun);
  const std::string p = temp_path("round.csv");
  write_control_csv(p, t);
  const ControlTrajectory back = read_control_csv(p);
  ASSERT_EQ(back.num_frames(), t.num_frames());
  for (int i = 0; i < t.num_frames(); ++i) {
    ASSERT_EQ(back.inputs[i].stick, t.inputs[i].stick) << i;
    ASSERT_EQ(back.inputs[i].facing, t.inputs[i].facing) << i;
    ASSERT_EQ(back.inputs[i].gait_class(), t.inputs[i].gait_class()) << i;
  }
  EXPECT_EQ(back.window_starts, t.window_starts);
  EXPECT_TRUE(back.path.empty());
  EXPECT_EQ(back.source, p);
  // Written again, the bytes are the same.
  const std::string p2 = temp_path("round2.csv");
  write_control_csv(p2, back);
  EXPECT_EQ(read_text_file(p, 1 << 30), read_text_file(p2, 1 << 30));
}

TEST(RecordedControl, CsvAcceptsBomCrlfCrTabsAndPlus) {
  const std::string p = temp_path("loose.csv");
  write_text(p,
             "\xEF\xBB\xBF"
             "frame, stick_x,stick_z ,gait,facing_x,facing_z\r\n"
             "0,\t0.5,0,walk,0,1\r\n"
             "\r\n"
             "1,+0.25,-0.5,run_strafe,1,0\r"
             "2,0,0,idle_strafe,-1,0");
  const ControlTrajectory t = read_control_csv(p, 30.0f);
  ASSERT_EQ(t.num_frames(), 3);
  EXPECT_FLOAT_EQ(t.fps, 30.0f);
  EXPECT_FLOAT_EQ(t.inputs[0].stick.x(), 0.5f);
  EXPECT_EQ(t.inputs[1].gait, ControlGait::kRun);
  EXPECT_EQ(t.inputs[1].style, ControlStyle::kStrafe);
  EXPECT_FLOAT_EQ(t.inputs[1].stick.z(), -0.5f);
  EXPECT_EQ(t.inputs[2].gait, ControlGait::kIdle);
  EXPECT_EQ(t.inputs[2].style, ControlStyle::kStrafe);
  EXPECT_EQ(t.window_starts, (std::vector<int>{0, 1, 2}));
}

// Each malformed line is refused, naming FILE:LINE and the fault.
void expect_csv_error(const std::string& body, int line, const std::string& fault) {
  const std::string p = temp_path("bad.csv");
  write_text(p, "frame,stick_x,stick_z,gait,facing_x,facing_z\n0,0,1,walk,0,1\n" + body);
  const std::string e = error_of([&] { read_control_csv(p); });
  EXPECT_NE(e.find(p + ":" + std::to_string(line) + ":"), std::string::npos) << body << " -> " << e;
  EXPECT_NE(e.find(fault), std::string::npos) << body << " -> " << e;
}

TEST(RecordedControl, CsvBadNumberIsRefused) {
  expect_csv_error("1,0.5x,0,walk,0,1\n", 3, "column stick_x: expected a finite decimal number, found '0.5x'");
  expect_csv_error("1,0,,walk,0,1\n", 3, "column stick_z");
  expect_csv_error("1,0,0,walk,nan,1\n", 3, "column facing_x");
  expect_csv_error("1,0,0,walk,0,1e999\n", 3, "column facing_z");
  expect_csv_error("1,0,0,walk,0,1,5\n", 3, "expected 6 columns");
}

TEST(RecordedControl, CsvUnknownGaitIsRefused) {
  expect_csv_error("1,0,1,jog,0,1\n", 3, "expected one of idle, walk, run, idle_strafe, walk_strafe, run_strafe, found 'jog'");
}

TEST(RecordedControl, CsvMissingColumnIsRefused) {
  expect_csv_error("1,0,1,walk,0\n", 3, "expected 6 columns");
}

TEST(RecordedControl, CsvNonConsecutiveFrameIsRefused) {
  expect_csv_error("2,0,1,walk,0,1\n", 3, "expected frame 1");
  expect_csv_error("1,0,1,walk,0,1\n1,0,1,walk,0,1\n", 4, "expected frame 2");
  expect_csv_error("x,0,1,walk,0,1\n", 3, "expected an integer frame number");
}

TEST(RecordedControl, CsvOutOfRangeValuesAreRefused) {
  expect_csv_error("1,1,1,walk,0,1\n", 3, "stick magnitude of at most 1");
  expect_csv_error("1,0,1,walk,0,0.5\n", 3, "unit facing");
}

TEST(RecordedControl, CsvHeaderAndEmptyFilesAreRefused) {
  const std::string p = temp_path("header.csv");
  write_text(p, "frame,x,z,gait,fx,fz\n0,0,1,walk,0,1\n");
  std::string e = error_of([&] { read_control_csv(p); });
  EXPECT_NE(e.find(p + ":1: expected the header 'frame,stick_x,stick_z,gait,facing_x,facing_z'"), std::string::npos)
      << e;
  write_text(p, "0,0,1,walk,0,1\n");  // no header at all
  EXPECT_NE(error_of([&] { read_control_csv(p); }).find(p + ":1:"), std::string::npos);
  write_text(p, "");
  EXPECT_NE(error_of([&] { read_control_csv(p); }).find("empty file"), std::string::npos);
  write_text(p, "frame,stick_x,stick_z,gait,facing_x,facing_z\n\n");
  EXPECT_NE(error_of([&] { read_control_csv(p); }).find("no frames"), std::string::npos);
}

}  // namespace
}  // namespace trajaug
