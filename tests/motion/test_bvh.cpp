// BVH reader/writer: one test per validation rule (each checks the
// "SOURCE:LINE: ..." prefix and a key phrase), line-end and whitespace
// variants, text round trips, clip conversion round trips and the real Xia
// captures in shared/reference/xia-bvh.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include "motion/bvh.h"
#include "motion/clip.h"
#include "motion/error.h"
#include "motion/math.h"
#include "motion/skeleton.h"
#include "tests/fixtures.h"

// ---------------------------------------------------------------------------
// Allocation probe. The test binary replaces the global operator new/delete
// with plain malloc/free (what the default ones do) so one test can record the
// largest single request made while the flag is set: a hostile `Frames:` count
// must be refused before the frame buffer is allocated, and that is only
// observable here. Every form that a runtime (or ASan) could otherwise pair
// with these is replaced, so new/delete pairs always match.
namespace {
std::atomic<bool> g_track_alloc{false};
std::atomic<size_t> g_largest_alloc{0};

void* probe_alloc(std::size_t size) noexcept {
  if (g_track_alloc.load(std::memory_order_relaxed)) {
    size_t prev = g_largest_alloc.load(std::memory_order_relaxed);
    while (size > prev && !g_largest_alloc.compare_exchange_weak(prev, size, std::memory_order_relaxed)) {
    }
  }
  return std::malloc(size == 0 ? 1 : size);
}
}  // namespace

void* operator new(std::size_t size) {
  if (void* p = probe_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = probe_alloc(size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return probe_alloc(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return probe_alloc(size); }
// GCC flags free() of memory from operator new; here both are ours (malloc).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

namespace trajaug {
namespace {

constexpr const char* kSource = "case.bvh";

// A small valid file: 3 joints, an unusual 6-channel order on the root, two
// different 3-channel orders, two End Sites, 12 channels, 3 frames.
std::vector<std::string> base_lines() {
  return {
      "HIERARCHY",                                                             // 1
      "ROOT Hips",                                                             // 2
      "{",                                                                     // 3
      "  OFFSET 0.000000 90.000000 0.000000",                                 // 4
      "  CHANNELS 6 Zposition Xposition Yposition Yrotation Xrotation Zrotation",  // 5
      "  JOINT Spine",                                                         // 6
      "  {",                                                                   // 7
      "    OFFSET 0.000000 10.000000 1.500000",                               // 8
      "    CHANNELS 3 Zrotation Xrotation Yrotation",                          // 9
      "    End Site",                                                          // 10
      "    {",                                                                 // 11
      "      OFFSET 0.000000 12.000000 0.000000",                             // 12
      "    }",                                                                 // 13
      "  }",                                                                   // 14
      "  JOINT LeftLeg",                                                       // 15
      "  {",                                                                   // 16
      "    OFFSET 9.000000 -40.000000 0.250000",                              // 17
      "    CHANNELS 3 Xrotation Yrotation Zrotation",                          // 18
      "    End Site",                                                          // 19
      "    {",                                                                 // 20
      "      OFFSET 0.000000 -42.000000 3.000000",                            // 21
      "    }",                                                                 // 22
      "  }",                                                                   // 23
      "}",                                                                     // 24
      "MOTION",                                                                // 25
      "Frames: 3",                                                             // 26
      "Frame Time: 0.033333",                                                  // 27
      "3.0 1.0 2.0 10.0 20.0 30.0 -5.0 6.5 7.25 0.0 0.0 0.0",                  // 28
      "3.5 1.5 2.5 11.0 21.0 31.0 -4.0 7.5 8.25 1.0 -2.0 3.0",                 // 29
      "4.0 2.0 3.0 12.0 22.0 32.0 -3.0 8.5 9.25 -170.0 85.0 179.5",            // 30
  };
}

std::string join(const std::vector<std::string>& lines, const std::string& eol = "\n") {
  std::string out;
  for (const auto& l : lines) out += l + eol;
  return out;
}

// 1-based number of the first line that starts (after indentation) with `prefix`.
int line_of(const std::vector<std::string>& lines, const std::string& prefix, int nth = 0) {
  for (size_t i = 0; i < lines.size(); ++i) {
    const auto b = lines[i].find_first_not_of(" \t");
    if (b != std::string::npos && lines[i].compare(b, prefix.size(), prefix) == 0 && nth-- == 0) {
      return static_cast<int>(i) + 1;
    }
  }
  ADD_FAILURE() << "no line starts with " << prefix;
  return -1;
}

int line_of_exact(const std::vector<std::string>& lines, const std::string& text) {
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i] == text) return static_cast<int>(i) + 1;
  }
  ADD_FAILURE() << "no line equals " << text;
  return -1;
}

// parse_bvh must throw Error starting with "case.bvh:LINE: " and containing `phrase`.
void expect_bvh_error(const std::string& text, int line, const std::string& phrase) {
  try {
    parse_bvh(text, kSource);
    ADD_FAILURE() << "parse_bvh accepted the input; expected an error at line " << line << " with '" << phrase
                  << "'";
  } catch (const Error& e) {
    const std::string msg = e.what();
    const std::string prefix = std::string(kSource) + ":" + std::to_string(line) + ": ";
    EXPECT_EQ(msg.rfind(prefix, 0), 0u) << "expected prefix '" << prefix << "', message: " << msg;
    EXPECT_NE(msg.find(phrase), std::string::npos) << "expected '" << phrase << "' in: " << msg;
  }
}

void expect_same_bvh(const BvhFile& a, const BvhFile& b, float tol) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (size_t j = 0; j < a.joints.size(); ++j) {
    const BvhJoint& x = a.joints[j];
    const BvhJoint& y = b.joints[j];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent) << x.name;
    EXPECT_EQ(x.channels, y.channels) << x.name;
    EXPECT_EQ(x.has_end_site, y.has_end_site) << x.name;
    EXPECT_LE((x.offset - y.offset).cwiseAbs().maxCoeff(), tol) << x.name;
    EXPECT_LE((x.end_site - y.end_site).cwiseAbs().maxCoeff(), tol) << x.name;
  }
  EXPECT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.num_channels, b.num_channels);
  EXPECT_NEAR(a.frame_time_s, b.frame_time_s, 1e-9);
  ASSERT_EQ(a.values.size(), b.values.size());
  float worst = 0.0f;
  size_t worst_i = 0;
  for (size_t i = 0; i < a.values.size(); ++i) {
    const float d = std::abs(a.values[i] - b.values[i]);
    if (d > worst) {
      worst = d;
      worst_i = i;
    }
  }
  EXPECT_LE(worst, tol) << "value " << worst_i << ": " << a.values[worst_i] << " vs " << b.values[worst_i];
}

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("trajaug_test_bvh_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// ---------------------------------------------------------------------------
// The valid file.

TEST(Bvh, ParsesSmallFile) {
  const BvhFile b = parse_bvh(join(base_lines()), kSource);
  ASSERT_EQ(b.joints.size(), 3u);
  EXPECT_EQ(b.joints[0].name, "Hips");
  EXPECT_EQ(b.joints[1].name, "Spine");
  EXPECT_EQ(b.joints[2].name, "LeftLeg");
  EXPECT_EQ(b.joints[0].parent, -1);
  EXPECT_EQ(b.joints[1].parent, 0);
  EXPECT_EQ(b.joints[2].parent, 0);
  const std::vector<BvhChannel> root_ch = {BvhChannel::kZposition, BvhChannel::kXposition, BvhChannel::kYposition,
                                           BvhChannel::kYrotation, BvhChannel::kXrotation, BvhChannel::kZrotation};
  EXPECT_EQ(b.joints[0].channels, root_ch);
  const std::vector<BvhChannel> spine_ch = {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation};
  EXPECT_EQ(b.joints[1].channels, spine_ch);
  EXPECT_FALSE(b.joints[0].has_end_site);
  EXPECT_TRUE(b.joints[1].has_end_site);
  EXPECT_TRUE(b.joints[2].has_end_site);
  EXPECT_EQ(b.joints[1].offset, Vec3(0.0f, 10.0f, 1.5f));
  EXPECT_EQ(b.joints[1].end_site, Vec3(0.0f, 12.0f, 0.0f));
  EXPECT_EQ(b.joints[2].end_site, Vec3(0.0f, -42.0f, 3.0f));
  EXPECT_EQ(b.num_channels, 12);
  EXPECT_EQ(b.num_frames, 3);
  EXPECT_DOUBLE_EQ(b.frame_time_s, 0.033333);
  ASSERT_EQ(b.values.size(), 36u);
  EXPECT_EQ(b.values[0], 3.0f);
  EXPECT_EQ(b.values[12 + 8], 8.25f);
  EXPECT_EQ(b.values[24 + 11], 179.5f);
}

// The channel order of the file decides which column is which axis and the
// composition order of the rotations.
TEST(Bvh, ClipFollowsChannelOrder) {
  std::vector<std::string> lines = base_lines();
  lines[line_of(lines, "Frames:") - 1] = "Frames: 1";
  lines.resize(line_of(lines, "Frame Time:"));
  lines.push_back("3.0 1.0 2.0 30.0 -20.0 10.0 15.0 25.0 35.0 5.0 -6.0 7.0");
  const BvhFile b = parse_bvh(join(lines), kSource);
  const Clip clip = bvh_to_clip(b, 0.01f, "c");
  EXPECT_EQ(clip.num_frames, 1);
  EXPECT_EQ(clip.num_bones, 3);
  EXPECT_NEAR(clip.fps, 1.0f / 0.033333f, 1e-3f);
  // Root position: Zposition=3, Xposition=1, Yposition=2 (file units, cm).
  EXPECT_LT((clip.pos(0, 0) - Vec3(0.01f, 0.02f, 0.03f)).norm(), 1e-6f);
  // Non-root positions are the offsets in metres.
  EXPECT_LT((clip.pos(0, 1) - Vec3(0.0f, 0.1f, 0.015f)).norm(), 1e-6f);
  const float d = 3.14159265358979f / 180.0f;
  auto axis = [](float a, const Vec3& v) { return Quat(Eigen::AngleAxisf(a, v)); };
  const Quat root = axis(30 * d, Vec3::UnitY()) * axis(-20 * d, Vec3::UnitX()) * axis(10 * d, Vec3::UnitZ());
  const Quat spine = axis(15 * d, Vec3::UnitZ()) * axis(25 * d, Vec3::UnitX()) * axis(35 * d, Vec3::UnitY());
  const Quat leg = axis(5 * d, Vec3::UnitX()) * axis(-6 * d, Vec3::UnitY()) * axis(7 * d, Vec3::UnitZ());
  EXPECT_LT(clip.rot(0, 0).angularDistance(root), 1e-5f);
  EXPECT_LT(clip.rot(0, 1).angularDistance(spine), 1e-5f);
  EXPECT_LT(clip.rot(0, 2).angularDistance(leg), 1e-5f);
}

// ---------------------------------------------------------------------------
// Malformed input: one test per rule.

TEST(BvhErrors, EmptyFile) {
  expect_bvh_error("", 1, "empty file");
  expect_bvh_error("   \t ", 1, "empty file");
}

TEST(BvhErrors, MissingHierarchy) {
  std::vector<std::string> lines = base_lines();
  lines.erase(lines.begin());
  expect_bvh_error(join(lines), 1, "expected 'HIERARCHY'");
}

TEST(BvhErrors, MissingRoot) {
  std::vector<std::string> lines = base_lines();
  lines[1] = "JOINT Hips";
  expect_bvh_error(join(lines), 2, "expected 'ROOT'");
}

TEST(BvhErrors, MissingMotion) {
  std::vector<std::string> lines = base_lines();
  lines.erase(lines.begin() + line_of(lines, "MOTION") - 1);
  expect_bvh_error(join(lines), line_of(lines, "Frames:"), "expected 'MOTION'");
}

TEST(BvhErrors, MissingClosingBrace) {
  std::vector<std::string> lines = base_lines();
  lines.erase(lines.begin() + line_of_exact(lines, "}") - 1);  // the root's
  expect_bvh_error(join(lines), line_of(lines, "MOTION"), "unbalanced braces");
}

TEST(BvhErrors, MissingEndSiteBrace) {
  std::vector<std::string> lines = base_lines();
  lines.erase(lines.begin() + line_of_exact(lines, "    }") - 1);  // Spine's End Site
  expect_bvh_error(join(lines), line_of(lines, "MOTION"), "unbalanced braces");
}

TEST(BvhErrors, ExtraClosingBrace) {
  std::vector<std::string> lines = base_lines();
  const int root_close = line_of_exact(lines, "}");
  lines.insert(lines.begin() + root_close, "}");
  expect_bvh_error(join(lines), root_close + 1, "unbalanced braces: an extra '}'");
}

TEST(BvhErrors, UnknownChannelName) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "CHANNELS 3 Zrotation");
  lines[l - 1] = "    CHANNELS 3 Zrotation Wrotation Yrotation";
  expect_bvh_error(join(lines), l, "unknown channel name 'Wrotation'");
}

TEST(BvhErrors, WrongChannelCount) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "CHANNELS 3 Zrotation");
  lines[l - 1] = "    CHANNELS 4 Zrotation Xrotation Yrotation Xposition";
  expect_bvh_error(join(lines), l, "expected 3 or 6 channels");
}

// A channel listed twice would give an Euler order like "XXY": refused at the
// CHANNELS line, naming the joint and the channel.
TEST(BvhErrors, DuplicateChannel) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "CHANNELS 3 Zrotation");
  lines[l - 1] = "    CHANNELS 3 Xrotation Xrotation Yrotation";
  expect_bvh_error(join(lines), l, "Xrotation");
  lines = base_lines();
  const int r = line_of(lines, "CHANNELS 6");
  lines[r - 1] = "  CHANNELS 6 Xposition Xposition Yposition Yrotation Xrotation Zrotation";
  expect_bvh_error(join(lines), r, "Xposition");
}

TEST(BvhErrors, DuplicateJointName) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "JOINT LeftLeg");
  lines[l - 1] = "  JOINT Spine";
  expect_bvh_error(join(lines), l, "duplicate joint name 'Spine'");
}

TEST(BvhErrors, NonFiniteOffset) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "OFFSET 9.0");
  lines[l - 1] = "    OFFSET 9.0 nan 0.25";
  expect_bvh_error(join(lines), l, "not finite");
}

TEST(BvhErrors, FramesNotANumber) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: three";
  expect_bvh_error(join(lines), l, "'Frames:' expects a whole number, found 'three'");
  lines[l - 1] = "Frames: 2.5";
  expect_bvh_error(join(lines), l, "'Frames:' expects a whole number");
}

TEST(BvhErrors, FramesNegative) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: -3";
  expect_bvh_error(join(lines), l, "'Frames:' must be positive, found -3");
}

TEST(BvhErrors, FramesZero) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: 0";
  expect_bvh_error(join(lines), l, "'Frames:' must be positive, found 0");
}

TEST(BvhErrors, FramesMissingValue) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames:";
  expect_bvh_error(join(lines), l, "'Frames:' expects a whole number");
}

TEST(BvhErrors, FramesKeywordMissing) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines.erase(lines.begin() + l - 1);
  expect_bvh_error(join(lines), l, "expected 'Frames:'");
}

TEST(BvhErrors, FramesAboveCap) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: 60000000";
  expect_bvh_error(join(lines), l, "exceeds the cap");
}

// A tiny file that declares 40 million frames (under the cap) must be refused
// from its size alone, before the 40M x 12 float frame buffer is allocated.
TEST(BvhErrors, HugeFrameCountRefusedWithoutAllocating) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: 40000000";
  const std::string text = join(lines);
  g_largest_alloc = 0;
  g_track_alloc = true;
  std::string msg;
  try {
    parse_bvh(text, kSource);
  } catch (const Error& e) {
    msg = e.what();
  }
  g_track_alloc = false;
  EXPECT_EQ(msg.rfind(std::string(kSource) + ":" + std::to_string(l) + ": ", 0), 0u) << msg;
  EXPECT_NE(msg.find("more than the file can hold"), std::string::npos) << msg;
  EXPECT_LT(g_largest_alloc.load(), size_t{1} << 20) << "largest single allocation while parsing";
}

TEST(BvhErrors, FrameTimeZero) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:");
  lines[l - 1] = "Frame Time: 0";
  expect_bvh_error(join(lines), l, "'Frame Time:' must be positive");
}

TEST(BvhErrors, FrameTimeNegative) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:");
  lines[l - 1] = "Frame Time: -0.033333";
  expect_bvh_error(join(lines), l, "'Frame Time:' must be positive");
}

TEST(BvhErrors, FrameTimeMissingValue) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:");
  lines[l - 1] = "Frame Time:";
  expect_bvh_error(join(lines), l, "'Frame Time:' has no value");
  lines[l - 1] = "Frame Time:   \t";
  expect_bvh_error(join(lines), l, "'Frame Time:' has no value");
}

TEST(BvhErrors, FrameTimeNotANumber) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:");
  lines[l - 1] = "Frame Time: fast";
  expect_bvh_error(join(lines), l, "expected a number for 'Frame Time:'");
}

TEST(BvhErrors, FrameTimeKeywordMissing) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:");
  lines.erase(lines.begin() + l - 1);
  expect_bvh_error(join(lines), l, "expected 'Frame Time:'");
}

TEST(BvhErrors, FrameLineTooFewNumbers) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:") + 2;  // frame 2
  lines[l - 1] = "3.5 1.5 2.5 11.0 21.0 31.0 -4.0 7.5 8.25 1.0 -2.0";
  expect_bvh_error(join(lines), l, "frame 2 has too few numbers: expected 12, found 11");
}

TEST(BvhErrors, FrameLineTooManyNumbers) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:") + 2;
  lines[l - 1] += " 9.0";
  expect_bvh_error(join(lines), l, "frame 2 has too many numbers");
}

// Reported at the `Frames:` declaration, as the size pre-check in parse_bvh does
// for the same fault.
TEST(BvhErrors, FewerFrameLinesThanDeclared) {
  std::vector<std::string> lines = base_lines();
  lines.pop_back();
  expect_bvh_error(join(lines), line_of(lines, "Frames:"), "fewer frame lines than declared");
  // Also without a final line end.
  std::string text = join(lines);
  text.pop_back();
  expect_bvh_error(text, line_of(lines, "Frames:"), "fewer frame lines than declared");
}

TEST(BvhErrors, FewerFrameLinesCaughtBySizeCheck) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: 1000";
  expect_bvh_error(join(lines), l, "fewer frame lines than declared");
}

TEST(BvhErrors, MoreFrameLinesThanDeclared) {
  std::vector<std::string> lines = base_lines();
  lines.push_back(lines.back());
  expect_bvh_error(join(lines), static_cast<int>(lines.size()), "more frame lines than the 3 declared");
}

TEST(BvhErrors, NonNumericFrameToken) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:") + 2;
  lines[l - 1] = "3.5 1.5 2.5 11.0 abc 31.0 -4.0 7.5 8.25 1.0 -2.0 3.0";
  expect_bvh_error(join(lines), l, "frame 2 value 5: expected a number, found 'abc'");
  lines[l - 1] = "3.5 1.5 2.5 11.0 2.0x 31.0 -4.0 7.5 8.25 1.0 -2.0 3.0";
  expect_bvh_error(join(lines), l, "found '2.0x'");
  lines[l - 1] = "3.5 1.5 2.5 11.0 1,5 31.0 -4.0 7.5 8.25 1.0 -2.0 3.0";  // locale comma
  expect_bvh_error(join(lines), l, "found '1,5'");
}

TEST(BvhErrors, NanAndInfValues) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:") + 3;  // frame 3
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "infinity"}) {
    lines[l - 1] = std::string("4.0 2.0 3.0 ") + bad + " 22.0 32.0 -3.0 8.5 9.25 -170.0 85.0 179.5";
    expect_bvh_error(join(lines), l, "frame 3 value 4 is not finite");
  }
  lines[l - 1] = "4.0 2.0 3.0 1e39 22.0 32.0 -3.0 8.5 9.25 -170.0 85.0 179.5";
  expect_bvh_error(join(lines), l, "out of range");
}

TEST(BvhErrors, ErrorLinesCountCrlfAndCrOnly) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frame Time:") + 3;
  lines[l - 1] = "4.0 2.0 3.0 12.0 bad 32.0 -3.0 8.5 9.25 -170.0 85.0 179.5";
  expect_bvh_error(join(lines, "\r\n"), l, "found 'bad'");
  expect_bvh_error(join(lines, "\r"), l, "found 'bad'");
  lines = base_lines();
  const int c = line_of(lines, "CHANNELS 3 Xrotation");
  lines[c - 1] = "    CHANNELS 3 Xrotation Yrotation Qrotation";
  expect_bvh_error(join(lines, "\r\n"), c, "unknown channel name");
  expect_bvh_error(join(lines, "\r"), c, "unknown channel name");
}

TEST(BvhErrors, ReadMissingFileNamesThePath) {
  const std::string path = "/nonexistent_trajaug_dir/missing_take.bvh";
  try {
    read_bvh(path);
    ADD_FAILURE() << "read_bvh accepted a missing file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(BvhErrors, ReadFileErrorsNameThePath) {
  std::vector<std::string> lines = base_lines();
  const int l = line_of(lines, "Frames:");
  lines[l - 1] = "Frames: 0";
  const std::string path = temp_path("bad_frames.bvh");
  const std::string text = join(lines);
  {
    FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    const size_t written = std::fwrite(text.data(), 1, text.size(), f);
    std::fclose(f);
    ASSERT_EQ(written, text.size());
  }
  try {
    read_bvh(path);
    ADD_FAILURE() << "read_bvh accepted Frames: 0";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ":" + std::to_string(l) + ": ", 0), 0u) << e.what();
  }
  std::filesystem::remove(path);
}

// ---------------------------------------------------------------------------
// Accepted variants: same values as the plain LF file.

TEST(BvhVariants, WhitespaceAndLineEndsGiveIdenticalValues) {
  const std::vector<std::string> lines = base_lines();
  const BvhFile ref = parse_bvh(join(lines), kSource);

  std::vector<std::string> tabs;
  for (std::string l : lines) {
    for (char& ch : l) {
      if (ch == ' ') ch = '\t';
    }
    tabs.push_back(l);
  }
  std::vector<std::string> trailing;
  for (const auto& l : lines) trailing.push_back(l + " \t  ");
  std::vector<std::string> blanks;
  for (const auto& l : lines) {
    blanks.push_back(l);
    blanks.push_back("");
    blanks.push_back("   ");
  }
  std::string no_final_eol = join(lines);
  no_final_eol.pop_back();

  const std::vector<std::pair<std::string, std::string>> variants = {
      {"tabs", join(tabs)},
      {"crlf", join(lines, "\r\n")},
      {"cr-only", join(lines, "\r")},
      {"bom", "\xEF\xBB\xBF" + join(lines)},
      {"bom+crlf", "\xEF\xBB\xBF" + join(lines, "\r\n")},
      {"blank lines", "\n\n" + join(blanks)},
      {"trailing whitespace", join(trailing)},
      {"everything", "\xEF\xBB\xBF\r\n" + join(trailing, "\r\n\r\n")},
      {"mixed line ends", join({lines.begin(), lines.begin() + 10}, "\r") +
                              join({lines.begin() + 10, lines.begin() + 20}, "\r\n") +
                              join({lines.begin() + 20, lines.end()}, "\n")},
      {"no final line end", no_final_eol},
  };
  for (const auto& [name, text] : variants) {
    SCOPED_TRACE(name);
    BvhFile b;
    try {
      b = parse_bvh(text, kSource);
    } catch (const Error& e) {
      ADD_FAILURE() << name << ": " << e.what();
      continue;
    }
    expect_same_bvh(ref, b, 0.0f);
  }
}

// ---------------------------------------------------------------------------
// Round trips.

// A file of the small skeleton with `frames` frames of random values.
BvhFile random_bvh(int frames, uint32_t seed) {
  BvhFile b = parse_bvh(join(base_lines()), kSource);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> pos(-300.0f, 300.0f), ang(-180.0f, 180.0f);
  b.num_frames = frames;
  b.values.resize(static_cast<size_t>(frames) * b.num_channels);
  for (int f = 0; f < frames; ++f) {
    int col = 0;
    for (const BvhJoint& j : b.joints) {
      for (BvhChannel c : j.channels) {
        b.values[static_cast<size_t>(f) * b.num_channels + col++] = c < BvhChannel::kXrotation ? pos(rng) : ang(rng);
      }
    }
  }
  return b;
}

TEST(BvhRoundTrip, FormatThenParse) {
  const BvhFile a = parse_bvh(join(base_lines()), kSource);
  const BvhFile b = parse_bvh(format_bvh(a), "formatted.bvh");
  expect_same_bvh(a, b, 1e-4f);

  const BvhFile r = random_bvh(200, 7);
  const BvhFile s = parse_bvh(format_bvh(r), "random.bvh");
  expect_same_bvh(r, s, 1e-4f);
  // And a second pass is a fixed point of the text.
  EXPECT_EQ(format_bvh(s), format_bvh(parse_bvh(format_bvh(s), "again.bvh")));
}

TEST(BvhRoundTrip, WriteThenRead) {
  const BvhFile r = random_bvh(50, 11);
  const std::string path = temp_path("round_trip.bvh");
  write_bvh(path, r);
  const BvhFile s = read_bvh(path);
  expect_same_bvh(r, s, 1e-4f);
  std::filesystem::remove(path);
}

void world_positions(const Skeleton& s, const Clip& c, std::vector<Vec3>& out) {
  out.resize(c.positions.size());
  std::vector<Quat> rot(c.rotations.size());
  for (int f = 0; f < c.num_frames; ++f) {
    const size_t o = static_cast<size_t>(f) * c.num_bones;
    forward_kinematics(s.parents, &c.positions[o], &c.rotations[o], &out[o], &rot[o]);
  }
}

// bvh_to_clip -> clip_to_bvh -> bvh_to_clip keeps every world joint position
// (FK) within 0.1 mm, for random rotations and every output Euler order; also
// through the text.
TEST(BvhRoundTrip, ClipConversionKeepsWorldPositions) {
  constexpr float kUnits = 0.01f;
  const BvhFile src = random_bvh(300, 3);
  const Skeleton skel = bvh_skeleton(src, kUnits);
  ASSERT_EQ(skel.num_bones(), 3);
  EXPECT_LT((skel.offsets[2] - Vec3(0.09f, -0.40f, 0.0025f)).norm(), 1e-6f);
  const Clip clip = bvh_to_clip(src, kUnits, "random");
  EXPECT_NO_THROW(clip.validate(skel));
  std::vector<Vec3> ref;
  world_positions(skel, clip, ref);

  for (const char* order_name : {"ZYX", "XYZ", "YXZ", "ZXY", "XZY", "YZX"}) {
    SCOPED_TRACE(order_name);
    const EulerOrder order = EulerOrder::parse(order_name);
    const BvhFile out = clip_to_bvh(skel, clip, kUnits, order);
    ASSERT_EQ(out.joints.size(), 3u);
    EXPECT_EQ(out.joints[0].channels.size(), 6u);
    EXPECT_EQ(out.joints[1].channels.size(), 3u);
    EXPECT_EQ(out.num_channels, 12);
    EXPECT_EQ(out.num_frames, src.num_frames);
    // bvh_to_clip reads the printed 0.033333 as the 30 Hz it stands for.
    EXPECT_NEAR(out.frame_time_s, src.frame_time_s, 1e-6);
    EXPECT_LT((out.joints[2].offset - src.joints[2].offset).norm(), 1e-4f);

    for (const BvhFile& again : {out, parse_bvh(format_bvh(out), "converted.bvh")}) {
      const Clip back = bvh_to_clip(again, kUnits, "back");
      ASSERT_EQ(back.num_frames, clip.num_frames);
      std::vector<Vec3> world;
      world_positions(bvh_skeleton(again, kUnits), back, world);
      float worst = 0.0f;
      for (size_t i = 0; i < world.size(); ++i) worst = std::max(worst, (world[i] - ref[i]).norm());
      EXPECT_LE(worst, 1e-4f) << "metres";
    }
  }
}

// ---------------------------------------------------------------------------
// The real captures of shared/reference/xia-bvh (CMU skeleton, 120 Hz).

struct XiaTake {
  const char* file;
  int frames;
};
constexpr XiaTake kXia[] = {{"angry_13_000.bvh", 140}, {"neutral_01_000.bvh", 327}, {"old_13_000.bvh", 189}};

std::string xia_path(const char* file) { return test_fixture::xia_bvh(file); }

TEST(BvhXia, ParsesRealFiles) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  for (const XiaTake& t : kXia) {
    SCOPED_TRACE(t.file);
    const BvhFile b = read_bvh(xia_path(t.file));
    EXPECT_EQ(b.joints.size(), 31u);
    EXPECT_EQ(b.joints[0].name, "Hips");
    EXPECT_EQ(b.joints[0].channels.size(), 6u);
    EXPECT_EQ(b.num_channels, 6 + 30 * 3);
    EXPECT_EQ(b.num_frames, t.frames);
    EXPECT_NEAR(1.0 / b.frame_time_s, 120.0, 0.01);
    EXPECT_EQ(b.values.size(), static_cast<size_t>(t.frames) * b.num_channels);
    const Skeleton s = bvh_skeleton(b, 0.056444f);
    EXPECT_GE(s.find("LeftToeBase"), 0);
    EXPECT_GE(s.find("RightToeBase"), 0);
    EXPECT_GE(s.find("LHipJoint"), 0);
    const Clip c = bvh_to_clip(b, 0.056444f, t.file);
    EXPECT_NO_THROW(c.validate(s));
  }
}

TEST(BvhXia, WriteReadRoundTrip) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  for (const XiaTake& t : kXia) {
    SCOPED_TRACE(t.file);
    const BvhFile a = read_bvh(xia_path(t.file));
    const std::string path = temp_path(t.file);
    write_bvh(path, a);
    const BvhFile b = read_bvh(path);
    expect_same_bvh(a, b, 1e-4f);
    std::filesystem::remove(path);
  }
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

TEST(BvhRate, RoundedFrameTimesMeanWholeRates) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.008333\n0 0 0 0 0 0\n";
  EXPECT_FLOAT_EQ(bvh_to_clip(parse_bvh(text, "r.bvh"), 1.0f, "r").fps, 120.0f);
  std::string odd = text;
  odd.replace(odd.find("0.008333"), 8, "0.0125");  // 80 Hz exactly
  EXPECT_FLOAT_EQ(bvh_to_clip(parse_bvh(odd, "r.bvh"), 1.0f, "r").fps, 80.0f);
  odd.replace(odd.find("0.0125"), 6, "0.0071");  // 140.845 Hz: not a rounded whole rate
  EXPECT_NEAR(bvh_to_clip(parse_bvh(odd, "r.bvh"), 1.0f, "r").fps, 1.0 / 0.0071, 1e-3);
}

TEST(BvhErrors, SignedSignIsRefused) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.03\n0 0 +-1 0 0 0\n";
  try {
    parse_bvh(text, "s.bvh");
    FAIL() << "+-1 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("s.bvh:14:"), std::string::npos) << e.what();
  }
}

TEST(BvhParse, JointNamesWithSpacesStayOnTheirLine) {
  const std::string spaced =
      "HIERARCHY\nROOT My Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.03\n0 0 0 0 0 0\n";
  EXPECT_EQ(parse_bvh(spaced, "n.bvh").joints[0].name, "My Hips");
  std::string split = spaced;
  split.replace(split.find("My Hips\n{"), 9, "My\nHips\n{");
  EXPECT_THROW(parse_bvh(split, "n.bvh"), Error);
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

TEST(BvhErrors, FrameTimeOutsideTheSupportedRange) {
  const std::string base =
      "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: FT\n0 0 0 0 0 0\n";
  for (const char* ft : {"1e-300", "100000", "0.00001"}) {
    std::string text = base;
    text.replace(text.find("FT"), 2, ft);
    try {
      parse_bvh(text, "ft.bvh");
      ADD_FAILURE() << ft << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("ft.bvh:13:"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("outside the supported"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace trajaug

// ---------------------------------------------------------------- hardening (issue 12)

namespace trajaug {
namespace {

// Root A (6 channels) with child Leg (3 channels) ending in an End Site.
std::string two_joint_bvh(const std::string& frame, const std::string& leg_name = "Leg",
                          const std::string& leg_offset = "0 -40 0") {
  return "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
         "Xrotation\n JOINT " + leg_name + "\n {\n  OFFSET " + leg_offset + "\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
         "  End Site\n  {\n   OFFSET 0 -10 0\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n"
         "0 90 0 0 0 0 0 0 0\n" + frame + "\n";
}

std::string bvh_error(const std::string& text) {
  try {
    parse_bvh(text, "hostile.bvh");
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected trajaug::Error";
  return "";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(BvhPlausibility, AbsurdPositionChannelIsRefusedNamingFrameJointAndChannel) {
  EXPECT_NO_THROW(parse_bvh(two_joint_bvh("1 2 3 720 -1440 5 1 2 3"), "ok.bvh"));
  const std::string msg = bvh_error(two_joint_bvh("1 3e38 3 0 0 0 0 0 0"));
  for (const char* part : {"hostile.bvh:", "frame 2", "value 2", "'A'", "Yposition", "plausible"}) {
    EXPECT_TRUE(contains(msg, part)) << part << " missing from: " << msg;
  }
}

TEST(BvhPlausibility, AbsurdRotationChannelIsRefused) {
  const std::string msg = bvh_error(two_joint_bvh("0 0 0 0 0 0 0 -2e7 0"));
  for (const char* part : {"frame 2", "value 8", "'Leg'", "Yrotation", "degrees"}) {
    EXPECT_TRUE(contains(msg, part)) << part << " missing from: " << msg;
  }
}

TEST(BvhPlausibility, AbsurdOffsetIsRefused) {
  const std::string msg = bvh_error(two_joint_bvh("0 0 0 0 0 0 0 0 0", "Leg", "0 -3e38 0"));
  for (const char* part : {"hostile.bvh:", "'Leg'", "OFFSET", "plausible"}) {
    EXPECT_TRUE(contains(msg, part)) << part << " missing from: " << msg;
  }
}

// A 10 MB joint name must not become a 10 MB message.
TEST(BvhMessages, HugeJointNameIsRefusedWithAShortMessage) {
  const std::string name(10 << 20, 'n');
  const std::string msg = bvh_error(two_joint_bvh("0 0 0 0 0 0 0 0 0", name));
  EXPECT_LT(msg.size(), 500u) << msg.substr(0, 500);
  EXPECT_TRUE(contains(msg, "hostile.bvh:")) << msg.substr(0, 500);
  EXPECT_TRUE(contains(msg, std::to_string(name.size()) + " bytes")) << msg.substr(0, 500);
  // A long name in another error (a duplicate) is cut too.
  const std::string long_name(3000, 'd');
  std::string dup = two_joint_bvh("0 0 0 0 0 0 0 0 0", long_name);
  dup.replace(dup.find("ROOT A"), 6, "ROOT " + long_name);
  const std::string dmsg = bvh_error(dup);
  EXPECT_TRUE(contains(dmsg, "duplicate")) << dmsg.substr(0, 300);
  EXPECT_LT(dmsg.size(), 300u);
}

TEST(SkeletonMessages, MissingJointListIsBounded) {
  Skeleton s;
  for (int j = 0; j < 500; ++j) {
    s.names.push_back(std::string(5000, 'a') + std::to_string(j));
    s.parents.push_back(j - 1);
    s.offsets.push_back(Vec3::Zero());
  }
  try {
    s.require(std::string(1 << 20, 'q'), "profile 'x'");
    ADD_FAILURE() << "expected trajaug::Error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_LT(msg.size(), 8000u);
    EXPECT_TRUE(contains(msg, "460 more")) << msg.substr(0, 300);
  }
  EXPECT_EQ(shorten("short"), "short");
  EXPECT_EQ(shorten(std::string(100, 'x'), 10), "xxxxxxxxxx... (100 bytes)");
  EXPECT_EQ(shorten("\xc3\xa9\xc3\xa9", 3), "\xc3\xa9... (4 bytes)");  // never half a character
}

// Exported End Sites continue the leaf's bone; zero ones make viewers warn.
TEST(BvhWrite, EndSitesHaveRealOffsets) {
  Skeleton skel;
  skel.names = {"Root", "Leg", "Stub"};
  skel.parents = {-1, 0, 0};
  skel.offsets = {Vec3::Zero(), Vec3(0.0f, -0.4f, 0.1f), Vec3::Zero()};
  Clip clip;
  clip.fps = 30.0f;
  clip.resize(2, 3);
  const BvhFile bvh = clip_to_bvh(skel, clip, 0.01f, EulerOrder::parse("ZYX"));
  ASSERT_TRUE(bvh.joints[1].has_end_site);
  ASSERT_TRUE(bvh.joints[2].has_end_site);
  EXPECT_FALSE(bvh.joints[0].has_end_site);
  EXPECT_LT((bvh.joints[1].end_site - Vec3(0.0f, -40.0f, 10.0f)).norm(), 1e-4f);
  EXPECT_LT((bvh.joints[2].end_site - Vec3(0.0f, 5.0f, 0.0f)).norm(), 1e-4f);
  // And they survive the text.
  const BvhFile back = parse_bvh(format_bvh(bvh), "end.bvh");
  EXPECT_GT(back.joints[1].end_site.norm(), 1.0f);
}

}  // namespace
}  // namespace trajaug
