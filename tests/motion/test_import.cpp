// Import: the Xia captures through the cmu profile into a 60 Hz mirrored
// database (ranges, frame counts, simulation bone, velocities, mirroring),
// contact and gait labelling, label-file overrides, resampling, and the strict
// loading of skeleton profiles.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "motion/bvh.h"
#include "motion/clip.h"
#include "motion/clip_ops.h"
#include "motion/database.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/skeleton.h"
#include "motion/skeleton_profile.h"
#include "motion/tadb_io.h"
#include "motion/yaml_config.h"
#include "tests/error_of.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;

struct XiaTake {
  const char* stem;
  int frames_120hz;
};
constexpr XiaTake kXia[] = {{"angry_13_000", 140}, {"neutral_01_000", 327}, {"old_13_000", 189}};

std::string xia_path(const std::string& stem) {
  return test_fixture::xia_bvh(stem + ".bvh");
}

std::vector<std::string> xia_paths() {
  std::vector<std::string> out;
  for (const XiaTake& t : kXia) out.push_back(xia_path(t.stem));
  return out;
}

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("trajaug_test_import_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

ImportOptions xia_options() {
  ImportOptions o;
  o.fps = 60.0f;
  o.mirror = true;
  o.threads = 2;
  return o;
}

// The three takes, mirrored, at 60 Hz; built once for the tests that read it.
const MotionDatabase& xia_database() {
  static const MotionDatabase db = import_bvh(xia_paths(), SkeletonProfile::load("cmu"), xia_options());
  return db;
}

// World transforms of every bone of one database frame.
struct World {
  std::vector<Vec3> pos, vel, angvel;
  std::vector<Quat> rot;
};
World world_of(const MotionDatabase& db, int frame) {
  World w;
  w.pos.resize(db.num_bones);
  w.vel.resize(db.num_bones);
  w.angvel.resize(db.num_bones);
  w.rot.resize(db.num_bones);
  database_world(db, frame, w.pos.data(), w.rot.data(), w.vel.data(), w.angvel.data());
  return w;
}

// ---------------------------------------------------------------------------
// The Xia import.

TEST(ImportXia, RangesAndFrameCounts) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = xia_database();
  EXPECT_EQ(db.profile, "cmu");
  EXPECT_EQ(db.fps, 60.0f);
  ASSERT_EQ(db.ranges.size(), 6u);
  int total = 0;
  for (size_t t = 0; t < 3; ++t) {
    const int n = kXia[t].frames_120hz;
    // 120 Hz -> 60 Hz keeps every other source frame: floor((n - 1) / 2) + 1.
    // The 6-decimal `Frame Time: 0.008333` must count as 120 Hz, or the last
    // source frame would be lost to a step of 2.00008 frames.
    const int expect = (n - 1) / 2 + 1;
    for (int m = 0; m < 2; ++m) {
      const ClipRange& r = db.ranges[2 * t + m];
      SCOPED_TRACE(r.source);
      EXPECT_EQ(r.source, kXia[t].stem);
      EXPECT_EQ(r.mirrored, m == 1);
      EXPECT_EQ(r.start, total);
      EXPECT_EQ(r.length(), expect) << "source frames at 120 Hz: " << n;
      total = r.stop;
    }
  }
  EXPECT_EQ(db.num_frames, total);
}

TEST(ImportXia, SkeletonAndValidation) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = xia_database();
  EXPECT_NO_THROW(db.validate());
  ASSERT_EQ(db.num_bones, 32);
  EXPECT_EQ(db.skeleton.names[0], "Simulation");
  EXPECT_EQ(db.skeleton.parents[0], -1);
  EXPECT_EQ(db.skeleton.names[1], "Hips");
  EXPECT_EQ(db.skeleton.parents[1], 0);
  EXPECT_EQ(db.skeleton.roles.hips, 1);
  EXPECT_EQ(db.skeleton.names[db.skeleton.roles.left_toe], "LeftToeBase");
  ASSERT_EQ(db.contact_bones.size(), 2u);
  EXPECT_EQ(db.skeleton.names[db.contact_bones[0]], "LeftToeBase");
  EXPECT_EQ(db.skeleton.names[db.contact_bones[1]], "RightToeBase");
  EXPECT_EQ(db.skeleton.names[db.skeleton.mirror[db.skeleton.find("LHipJoint")]], "RHipJoint");
  EXPECT_EQ(db.skeleton.names[db.skeleton.mirror[db.skeleton.find("LeftHand")]], "RightHand");
  EXPECT_EQ(db.skeleton.mirror[db.skeleton.find("Spine1")], db.skeleton.find("Spine1"));
}

TEST(ImportXia, SimulationBoneOnGroundAndUpright) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = xia_database();
  for (int f = 0; f < db.num_frames; ++f) {
    const size_t i = db.index(f, 0);
    ASSERT_EQ(db.bone_positions[i].y(), 0.0f) << "frame " << f;
    const Quat& q = db.bone_rotations[i];
    ASSERT_LT(std::abs(q.x()) + std::abs(q.z()), 1e-5f) << "frame " << f << ": not a pure yaw";
  }
}

// Rerooting under the simulation bone keeps the capture's world pose: frame k of
// an original range equals source frame 2k at 120 Hz (up to the tiny rate
// mismatch of the 6-decimal frame time, < 0.02 source frames here).
TEST(ImportXia, WorldPoseMatchesSource) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = xia_database();
  const SkeletonProfile profile = SkeletonProfile::load("cmu");
  const BvhFile bvh = read_bvh(xia_path(kXia[0].stem));
  const Skeleton skel = bvh_skeleton(bvh, profile.units_to_m);
  const Clip clip = bvh_to_clip(bvh, profile.units_to_m, kXia[0].stem);
  std::vector<Vec3> wp;
  std::vector<Quat> wr;
  clip_world(skel, clip, wp, wr);
  for (int k : {0, 1, 10, 33}) {
    const World w = world_of(db, db.ranges[0].start + k);
    for (int j = 0; j < skel.num_bones(); ++j) {
      EXPECT_LT((w.pos[j + 1] - wp[static_cast<size_t>(2 * k) * skel.num_bones() + j]).norm(), 2e-3f)
          << "frame " << k << " joint " << skel.names[j];
    }
  }
}

// Local velocities are central differences of local positions (the ends are
// extrapolated linearly); world velocities from FK agree with differences of
// world positions.
TEST(ImportXia, VelocitiesMatchFiniteDifferences) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = xia_database();
  const float fps = db.fps;
  for (const ClipRange& r : db.ranges) {
    SCOPED_TRACE(r.source + (r.mirrored ? " (mirrored)" : ""));
    for (int f = r.start + 1; f + 1 < r.stop; ++f) {
      for (int b = 0; b < db.num_bones; ++b) {
        const Vec3 fd = (db.bone_positions[db.index(f + 1, b)] - db.bone_positions[db.index(f - 1, b)]) * (0.5f * fps);
        const Vec3 v = db.bone_velocities[db.index(f, b)];
        ASSERT_LT((v - fd).norm(), 1e-3f + 1e-4f * fd.norm()) << "frame " << f << " bone " << b;
        // The angular velocity integrates over two frames to the rotation change.
        const Quat dq = db.bone_rotations[db.index(f + 1, b)] * db.bone_rotations[db.index(f - 1, b)].conjugate();
        const Vec3 w = db.bone_angular_velocities[db.index(f, b)];
        const Quat pred = quat_from_scaled_angle_axis(w * (2.0f / fps));
        ASSERT_LT(pred.angularDistance(dq), 2e-3f + 0.05f * w.norm() * 2.0f / fps) << "frame " << f << " bone " << b;
      }
    }
    for (int b = 0; b < db.num_bones; ++b) {
      const auto v = [&](int f) { return db.bone_velocities[db.index(f, b)]; };
      EXPECT_LT((v(r.start) - (v(r.start + 1) - (v(r.start + 3) - v(r.start + 2)))).norm(), 1e-4f);
      EXPECT_LT((v(r.stop - 1) - (v(r.stop - 2) + (v(r.stop - 2) - v(r.stop - 3)))).norm(), 1e-4f);
    }
  }
  // World space: FK velocities vs central differences of FK positions. The two
  // agree to second order in dt (measured: 0.1% of the mean speed).
  double err = 0.0, speed = 0.0;
  const ClipRange& r = db.ranges[2];
  for (int f = r.start + 1; f + 1 < r.stop; ++f) {
    const World prev = world_of(db, f - 1), cur = world_of(db, f), next = world_of(db, f + 1);
    for (int b = 0; b < db.num_bones; ++b) {
      const Vec3 fd = (next.pos[b] - prev.pos[b]) * (0.5f * fps);
      err += (cur.vel[b] - fd).norm();
      speed += fd.norm();
    }
  }
  EXPECT_LT(err, 0.01 * speed) << "mean world velocity error relative to the mean speed";
}

// A mirrored range is the original with world X negated and Left/Right
// swapped, frame by frame, for every bone of the capture (bones >= 1).
TEST(ImportXia, MirroredRangeIsReflection) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = xia_database();
  const std::vector<int>& mirror = db.skeleton.mirror;
  for (size_t t = 0; t < 3; ++t) {
    const ClipRange& a = db.ranges[2 * t];
    const ClipRange& m = db.ranges[2 * t + 1];
    SCOPED_TRACE(a.source);
    ASSERT_EQ(a.length(), m.length());
    float worst = 0.0f;
    for (int k = 0; k < a.length(); ++k) {
      const World wa = world_of(db, a.start + k), wm = world_of(db, m.start + k);
      for (int j = 1; j < db.num_bones; ++j) {
        const Vec3 p = wa.pos[j];
        worst = std::max(worst, (wm.pos[mirror[j]] - Vec3(-p.x(), p.y(), p.z())).norm());
      }
    }
    EXPECT_LT(worst, 2e-3f) << "metres";
  }
}

TEST(ImportXia, MirrorTwiceIsIdentity) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const SkeletonProfile profile = SkeletonProfile::load("cmu");
  const BvhFile bvh = read_bvh(xia_path(kXia[1].stem));
  Skeleton skel = bvh_skeleton(bvh, profile.units_to_m);
  profile.apply(skel);
  EXPECT_NO_THROW(skel.validate());
  const Clip clip = bvh_to_clip(bvh, profile.units_to_m, kXia[1].stem);
  const Clip once = mirror_clip(skel, clip);
  EXPECT_TRUE(once.mirrored);
  const Clip twice = mirror_clip(skel, once);
  EXPECT_FALSE(twice.mirrored);
  ASSERT_EQ(twice.num_frames, clip.num_frames);
  float pos_err = 0.0f, rot_err = 0.0f, moved = 0.0f;
  for (size_t i = 0; i < clip.positions.size(); ++i) {
    pos_err = std::max(pos_err, (twice.positions[i] - clip.positions[i]).norm());
    rot_err = std::max(rot_err, twice.rotations[i].angularDistance(clip.rotations[i]));
    moved = std::max(moved, (once.positions[i] - clip.positions[i]).norm());
  }
  EXPECT_LT(pos_err, 1e-4f) << "metres";
  EXPECT_LT(rot_err, 1e-4f) << "radians";
  EXPECT_GT(moved, 0.01f) << "mirroring once must change the clip";
}

// ---------------------------------------------------------------------------
// Contacts and gait labels on constructed signals.

// Window of 6: offsets -3..2, contact when >= 3 of the 6 vote for it; the ends clamp.
TEST(ImportLabels, ContactMajorityFilter) {
  constexpr float kThr = 0.15f;
  std::vector<float> speeds(30, 1.0f);
  for (int i = 10; i < 20; ++i) speeds[i] = 0.05f;  // a 10-frame contact
  speeds[15] = 0.5f;                                 // a one-frame glitch inside it
  speeds[5] = 0.0f;                                  // a one-frame dip outside it
  speeds[25] = kThr;                                 // exactly the threshold is not a contact
  speeds[26] = kThr;
  speeds[27] = kThr;
  const std::vector<uint8_t> c = detect_contacts(speeds, kThr, 6);
  ASSERT_EQ(c.size(), speeds.size());
  for (int i = 0; i < 30; ++i) {
    // Frames 10..19 are raw contacts: frame i sees i-3..i+2, so 10..20 have >= 3 votes.
    const bool expect = i >= 10 && i <= 20;
    EXPECT_EQ(c[i], expect ? 1 : 0) << "frame " << i;
  }
  // The clamped ends: raw contact on frames 0 and 1 only.
  std::vector<float> edge(10, 1.0f);
  edge[0] = edge[1] = 0.0f;
  const std::vector<uint8_t> e = detect_contacts(edge, kThr, 6);
  const std::vector<uint8_t> expect_edge = {1, 1, 1, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(e, expect_edge);
  // A window of 1 is the raw threshold.
  const std::vector<uint8_t> raw = detect_contacts(speeds, kThr, 1);
  for (int i = 0; i < 30; ++i) EXPECT_EQ(raw[i], speeds[i] < kThr ? 1 : 0) << "frame " << i;
}

TEST(ImportLabels, InferGaitAtThresholds) {
  const GaitThresholds t;  // idle < 0.3 m/s, run > 2.6 m/s, forward <= 45 deg, backward >= 135 deg
  struct Case {
    float speed, angle;
    GaitSpeed gait;
    GaitDirection dir;
  };
  const Case cases[] = {
      {0.0f, 0.0f, GaitSpeed::kIdle, GaitDirection::kForward},
      {0.299f, 170.0f, GaitSpeed::kIdle, GaitDirection::kForward},  // idle has no direction
      {0.3f, 0.0f, GaitSpeed::kWalk, GaitDirection::kForward},
      {2.6f, 0.0f, GaitSpeed::kWalk, GaitDirection::kForward},
      {2.601f, 0.0f, GaitSpeed::kRun, GaitDirection::kForward},
      {1.0f, 45.0f, GaitSpeed::kWalk, GaitDirection::kForward},
      {1.0f, -45.0f, GaitSpeed::kWalk, GaitDirection::kForward},
      {1.0f, 45.01f, GaitSpeed::kWalk, GaitDirection::kSideways},
      {1.0f, -90.0f, GaitSpeed::kWalk, GaitDirection::kSideways},
      {1.0f, 134.99f, GaitSpeed::kWalk, GaitDirection::kSideways},
      {1.0f, 135.0f, GaitSpeed::kWalk, GaitDirection::kBackward},
      {3.0f, -180.0f, GaitSpeed::kRun, GaitDirection::kBackward},
  };
  for (const Case& c : cases) {
    GaitSpeed g = GaitSpeed::kRun;
    GaitDirection d = GaitDirection::kBackward;
    infer_gait(c.speed, c.angle, t, &g, &d);
    EXPECT_EQ(g, c.gait) << c.speed << " m/s, " << c.angle << " deg";
    EXPECT_EQ(d, c.dir) << c.speed << " m/s, " << c.angle << " deg";
  }
}

// Spans are in seconds of the source take: at 60 Hz, [0.5 s, 1.0 s) is frames
// [30, 60) of both the original and the mirrored range; '-' keeps the inferred label.
TEST(ImportLabels, LabelFileOverridesSpans) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const std::string csv = temp_path("labels.csv");
  write_text(csv,
             "take,start_s,end_s,gait,direction\n"
             "# a comment line\n"
             "neutral_01_000, 0.5, 1.0, run, backward\r\n"
             "neutral_01_000,1.5,2.0,-,sideways\n");
  const SkeletonProfile profile = SkeletonProfile::load("cmu");
  ImportOptions plain = xia_options();
  ImportOptions labelled = plain;
  labelled.label_file = csv;
  const std::vector<std::string> paths = {xia_path("neutral_01_000")};
  const MotionDatabase a = import_bvh(paths, profile, plain);
  const MotionDatabase b = import_bvh(paths, profile, labelled);
  ASSERT_EQ(a.num_frames, b.num_frames);
  ASSERT_EQ(b.ranges.size(), 2u);
  for (const ClipRange& r : b.ranges) {
    SCOPED_TRACE(r.mirrored ? "mirrored" : "original");
    for (int k = 0; k < r.length(); ++k) {
      const int f = r.start + k;
      if (k >= 30 && k < 60) {
        EXPECT_EQ(b.gait_speed[f], GaitSpeed::kRun) << "frame " << k;
        EXPECT_EQ(b.gait_direction[f], GaitDirection::kBackward) << "frame " << k;
      } else if (k >= 90 && k < 120) {
        EXPECT_EQ(b.gait_speed[f], a.gait_speed[f]) << "frame " << k;
        EXPECT_EQ(b.gait_direction[f], GaitDirection::kSideways) << "frame " << k;
      } else {
        EXPECT_EQ(b.gait_speed[f], a.gait_speed[f]) << "frame " << k;
        EXPECT_EQ(b.gait_direction[f], a.gait_direction[f]) << "frame " << k;
      }
    }
  }
  std::filesystem::remove(csv);
}

TEST(ImportLabels, MalformedLabelFileNamesFileAndLine) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const std::string csv = temp_path("bad_labels.csv");
  const std::string header = "take,start_s,end_s,gait,direction\n";
  const std::string good = "neutral_01_000,0.5,1.0,run,forward\n";
  struct Case {
    std::string line, phrase;
  };
  const Case cases[] = {
      {"neutral_01_000,abc,1.0,run,forward", "'abc'"},
      {"neutral_01_000,0.5,1.0,run", "expected 5 columns"},
      {"neutral_01_000,0.5,1.0,sprint,forward", "'sprint'"},
      {"neutral_01_000,0.5,1.0,run,upward", "'upward'"},
      {"neutral_01_000,1.0,0.5,run,forward", "must be after start_s"},
      {"neutral_01_000,-1.0,0.5,run,forward", "'-1.0'"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.line);
    write_text(csv, header + good + c.line + "\n");
    const std::string msg = error_of([&] { read_label_file(csv); });
    EXPECT_TRUE(has(msg, csv + ":3:")) << msg;
    EXPECT_TRUE(has(msg, c.phrase)) << msg;
  }
  // Through the importer too.
  write_text(csv, header + "neutral_01_000,0.5,x,run,forward\n");
  ImportOptions o = xia_options();
  o.label_file = csv;
  const std::string msg =
      error_of([&] { import_bvh({xia_path("neutral_01_000")}, SkeletonProfile::load("cmu"), o); });
  EXPECT_TRUE(has(msg, csv + ":2:")) << msg;
  // A span for a take that is not imported.
  write_text(csv, header + "no_such_take,0.5,1.0,run,forward\n");
  const std::string msg2 =
      error_of([&] { import_bvh({xia_path("neutral_01_000")}, SkeletonProfile::load("cmu"), o); });
  EXPECT_TRUE(has(msg2, "no_such_take")) << msg2;
  EXPECT_TRUE(has(msg2, csv)) << msg2;
  std::filesystem::remove(csv);
}

// ---------------------------------------------------------------------------
// Resampling.

// One bone moving linearly: p(t) = (1 + 2t, 0.9, -0.5t) metres.
Vec3 linear_path(double t) { return Vec3(static_cast<float>(1.0 + 2.0 * t), 0.9f, static_cast<float>(-0.5 * t)); }

Clip linear_clip(int frames, float fps) {
  Clip c;
  c.name = "linear";
  c.fps = fps;
  c.resize(frames, 2);
  for (int f = 0; f < frames; ++f) {
    c.pos(f, 0) = linear_path(f / static_cast<double>(fps));
    c.rot(f, 0) = Quat(Eigen::AngleAxisf(0.3f, Vec3::UnitY()));
    c.pos(f, 1) = Vec3(0.0f, 0.5f, 0.0f);
  }
  return c;
}

// Catmull-Rom reproduces linear motion exactly wherever its four support
// frames are real (not clamped copies at the ends) and at every source frame.
void expect_linear_resample(const Clip& src, const Clip& out, double step) {
  const int n = src.num_frames;
  int checked = 0;
  for (int k = 0; k < out.num_frames; ++k) {
    const double u = k * step;  // source frame
    const int i1 = static_cast<int>(std::floor(u));
    const bool on_frame = std::abs(u - std::round(u)) < 1e-6;
    if (!on_frame && (i1 < 1 || i1 + 2 > n - 1)) continue;
    EXPECT_LT((out.pos(k, 0) - linear_path(u / src.fps)).norm(), 1e-5f) << "output frame " << k;
    EXPECT_LT((out.pos(k, 1) - Vec3(0.0f, 0.5f, 0.0f)).norm(), 1e-6f);
    EXPECT_LT(out.rot(k, 0).angularDistance(src.rot(0, 0)), 1e-5f);
    ++checked;
  }
  EXPECT_GT(checked, out.num_frames - 4);
}

TEST(Resample, ThirtyToSixtyKeepsLinearMotion) {
  const Clip src = linear_clip(31, 30.0f);
  const Clip out = resample_clip(src, 60.0f, 1.0f, ResampleMethod::kCubic);
  EXPECT_EQ(out.fps, 60.0f);
  EXPECT_EQ(out.num_frames, 61);  // (31 - 1) * 2 + 1
  EXPECT_EQ(out.name, src.name);
  expect_linear_resample(src, out, 0.5);
  // Linear interpolation is exact everywhere.
  const Clip lin = resample_clip(src, 60.0f, 1.0f, ResampleMethod::kLinear);
  ASSERT_EQ(lin.num_frames, 61);
  for (int k = 0; k < lin.num_frames; ++k) {
    EXPECT_LT((lin.pos(k, 0) - linear_path(k / 60.0)).norm(), 1e-5f) << "output frame " << k;
  }
}

TEST(Resample, SameRateIsACopy) {
  const Clip src = linear_clip(31, 30.0f);
  const Clip out = resample_clip(src, 30.0f, 1.0f, ResampleMethod::kCubic);
  ASSERT_EQ(out.num_frames, src.num_frames);
  for (size_t i = 0; i < src.positions.size(); ++i) EXPECT_EQ(out.positions[i], src.positions[i]);
}

TEST(Resample, TimeScaleShortensTheClip) {
  const int n = 61;  // 2 s at 30 Hz
  const Clip src = linear_clip(n, 30.0f);
  const Clip out = resample_clip(src, 60.0f, 1.1f, ResampleMethod::kCubic);
  const double step = 30.0 * 1.1 / 60.0;  // source frames per output frame
  EXPECT_EQ(out.num_frames, static_cast<int>(std::floor((n - 1) / step)) + 1);
  const double src_s = (n - 1) / 30.0, out_s = (out.num_frames - 1) / 60.0;
  EXPECT_LE(out_s, src_s / 1.1 + 1e-9);
  EXPECT_GT(out_s, src_s / 1.1 - 1.0 / 60.0);
  // Output frame k shows source time k * 1.1 / 60.
  expect_linear_resample(src, out, step);
}

TEST(Resample, RejectsNonPositiveRates) {
  const Clip src = linear_clip(10, 30.0f);
  EXPECT_THROW(resample_clip(src, 0.0f, 1.0f, ResampleMethod::kCubic), Error);
  EXPECT_THROW(resample_clip(src, 60.0f, -1.0f, ResampleMethod::kCubic), Error);
}

// ---------------------------------------------------------------------------
// Skeleton profiles.

TEST(Profile, EmbeddedProfilesLoad) {
  const std::vector<std::string> names = SkeletonProfile::embedded_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "lafan1"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "cmu"), names.end());
  const SkeletonProfile cmu = SkeletonProfile::load("cmu");
  EXPECT_EQ(cmu.name, "cmu");
  EXPECT_NEAR(cmu.units_to_m, 0.056444f, 1e-7f);
  EXPECT_EQ(cmu.contact_filter_frames, 6);
  const SkeletonProfile lafan = SkeletonProfile::load("lafan1");
  EXPECT_EQ(lafan.root_position, "Spine2");
  EXPECT_NEAR(lafan.units_to_m, 0.01f, 1e-9f);
}

TEST(Profile, UnknownNameListsEmbeddedProfiles) {
  const std::string msg = error_of([] { SkeletonProfile::load("no_such_profile"); });
  EXPECT_TRUE(has(msg, "no_such_profile")) << msg;
  EXPECT_TRUE(has(msg, "lafan1")) << msg;
  EXPECT_TRUE(has(msg, "cmu")) << msg;
}

TEST(Profile, UnknownKeyInFileNamesKeyAndFile) {
  const std::string text = read_text(std::string(TRAJAUG_SOURCE_DIR) + "/configs/profiles/cmu.yaml");
  ASSERT_FALSE(text.empty());
  const std::string path = temp_path("custom_profile.yaml");
  // The unmodified copy loads from its path.
  write_text(path, text);
  EXPECT_EQ(SkeletonProfile::load(path).source, path);
  // An unknown top-level key.
  write_text(path, text + "units_to_mm: 56.4\n");
  std::string msg = error_of([&] { SkeletonProfile::load(path); });
  EXPECT_TRUE(has(msg, path)) << msg;
  EXPECT_TRUE(has(msg, "units_to_mm")) << msg;
  // An unknown nested key.
  std::string nested = text;
  const size_t at = nested.find("  hips: Hips");
  ASSERT_NE(at, std::string::npos);
  nested.replace(at, 12, "  hipz: Hips");
  write_text(path, nested);
  msg = error_of([&] { SkeletonProfile::load(path); });
  EXPECT_TRUE(has(msg, path)) << msg;
  EXPECT_TRUE(has(msg, "hipz")) << msg;
  std::filesystem::remove(path);
}

TEST(Profile, MissingJointNamesProfileAndJoint) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const SkeletonProfile lafan = SkeletonProfile::load("lafan1");
  Skeleton s = bvh_skeleton(read_bvh(xia_path(kXia[0].stem)), 0.01f);
  const std::string msg = error_of([&] { lafan.apply(s); });
  EXPECT_TRUE(has(msg, "lafan1")) << msg;
  EXPECT_TRUE(has(msg, "Spine2")) << msg;
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

TEST(ImportLabels, IdleSpansKeepNoDirection) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const std::string csv = temp_path("idle_labels.csv");
  write_text(csv, "take,start_s,end_s,gait,direction\nneutral_01_000,0.5,1.0,idle,sideways\n");
  ImportOptions opt = xia_options();
  opt.label_file = csv;
  const MotionDatabase db = import_bvh({xia_path("neutral_01_000")}, SkeletonProfile::load("cmu"), opt);
  for (int k = 30; k < 60; ++k) {
    EXPECT_EQ(db.gait_speed[k], GaitSpeed::kIdle) << k;
    EXPECT_EQ(db.gait_direction[k], GaitDirection::kForward) << k;  // idle frames have no direction
  }
  std::filesystem::remove(csv);
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

TEST(Skeleton, AddAndDropRootBoneAreInverses) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  Skeleton cap = bvh_skeleton(read_bvh(xia_path("neutral_01_000")), 0.056444f);
  SkeletonProfile::load("cmu").apply(cap);
  const Skeleton db = add_root_bone(cap, "Simulation");
  EXPECT_NO_THROW(db.validate());
  EXPECT_EQ(db.names[0], "Simulation");
  EXPECT_EQ(db.parents[1], 0);
  EXPECT_EQ(db.roles.hips, cap.roles.hips + 1);
  EXPECT_EQ(db.mirror[0], 0);
  EXPECT_EQ(db.mirror[cap.find("LeftFoot") + 1], cap.find("RightFoot") + 1);
  const Skeleton back = drop_root_bone(db);
  EXPECT_EQ(back.names, cap.names);
  EXPECT_EQ(back.parents, cap.parents);
  EXPECT_EQ(back.mirror, cap.mirror);
  EXPECT_EQ(back.roles.left_toe, cap.roles.left_toe);
  ASSERT_EQ(back.roles.contacts.size(), cap.roles.contacts.size());
  EXPECT_EQ(back.roles.contacts[0].joint, cap.roles.contacts[0].joint);
}

}  // namespace
}  // namespace trajaug

// ---------------------------------------------------------------------------
// Foot-skating thresholds (Eq. 5) set at import: the profile's height_m, or
// calibrated from the source (calibrate_contact_thresholds).

namespace trajaug {
namespace {

// A walker with a floor `floor_m` above y = 0: toes planted at the floor (+ 0..4
// mm of slow wobble), heel joints `heel_m` above it; each foot stands 0.6 s and
// swings 0.4 s (lifted up to `lift_m`, moving ~2.5 m/s), the feet half a cycle
// apart.
struct Walker {
  Skeleton skeleton;
  Clip clip;
};

Walker synthetic_walker(float floor_m, float heel_m, float lift_m = 0.2f) {
  Walker w;
  Skeleton& s = w.skeleton;
  s.names = {"Hips", "LeftFoot", "LeftToe", "RightFoot", "RightToe"};
  s.parents = {-1, 0, 0, 0, 0};
  s.offsets = {Vec3::Zero(), Vec3(0.1f, -0.85f, 0.0f), Vec3(0.1f, -0.9f, 0.15f), Vec3(-0.1f, -0.85f, 0.0f),
               Vec3(-0.1f, -0.9f, 0.15f)};
  const float fps = 60.0f, speed = 1.0f, period = 1.0f, stance = 0.6f;
  const int n = 600;
  Clip& c = w.clip;
  c.name = "walker";
  c.fps = fps;
  c.resize(n, 5);
  for (int f = 0; f < n; ++f) {
    const float t = f / fps;
    const Vec3 hips(0.0f, floor_m + 0.9f, speed * t);
    c.pos(f, 0) = hips;
    for (int side = 0; side < 2; ++side) {
      const float phase = std::fmod(t + side * 0.5f * period, period);  // 0..stance: planted
      const int cycle = static_cast<int>(std::floor((t + side * 0.5f * period) / period));
      const float plant_z = speed * (cycle * period - side * 0.5f * period) + 0.5f;  // where this stance stands
      float z = plant_z, lift = 0.0f;
      if (phase >= stance) {
        const float u = (phase - stance) / (period - stance);
        z = plant_z + speed * period * u * u * (3.0f - 2.0f * u);
        lift = lift_m * std::sin(3.14159265f * u);
      }
      const float wobble = 0.002f * (1.0f + std::sin(2.0f * 3.14159265f * f / 37.0f));
      const float x = side == 0 ? 0.1f : -0.1f;
      const Vec3 heel(x, floor_m + heel_m + wobble + lift, z);
      const Vec3 toe(x, floor_m + wobble + lift, z + 0.15f);
      c.pos(f, 1 + 2 * side) = heel - hips;  // rotations are identity: local = world - hips
      c.pos(f, 2 + 2 * side) = toe - hips;
    }
  }
  return w;
}

SkeletonProfile walker_profile(const std::string& thresholds_yaml) {
  const std::string yaml =
      "name: walker\nunits_to_m: 1\n"
      "roles: {hips: Hips, root_position: Hips, root_direction: Hips, root_direction_axis: [0, 0, 1], "
      "left_foot: LeftFoot, right_foot: RightFoot, left_toe: LeftToe, right_toe: RightToe}\n"
      "mirror: {prefixes: [Left, Right]}\n" +
      thresholds_yaml;
  return SkeletonProfile::from_yaml(YamlMap::load_string(yaml, "walker profile"));
}

const char* const kWalkerContacts =
    "contacts:\n"
    "  - {joint: LeftToe, height_m: 0.03, detect: true}\n"
    "  - {joint: RightToe, height_m: 0.03, detect: true}\n"
    "  - {joint: LeftFoot, height_m: 0.09}\n"
    "  - {joint: RightFoot, height_m: 0.09}\n";

MotionDatabase import_walker(const Walker& w, const SkeletonProfile& p) {
  Skeleton s = w.skeleton;
  p.apply(s);
  ImportOptions o;
  o.fps = 60.0f;
  return build_database(s, p, {w.clip}, o);
}

// A known floor offset and a known planted heel height are recovered.
TEST(ContactThresholds, CalibrationRecoversFloorAndPlantedHeight) {
  const float floor_m = 0.05f, heel_m = 0.06f;
  const Walker w = synthetic_walker(floor_m, heel_m);
  const SkeletonProfile p = walker_profile(std::string("contact_thresholds: calibrate\n") + kWalkerContacts);
  MotionDatabase db = import_walker(w, p);
  const ContactThresholdReport r = calibrate_contact_thresholds(db, p);
  ASSERT_TRUE(r.calibrate);
  ASSERT_TRUE(r.has_floor);
  EXPECT_NEAR(r.floor_m, floor_m, 0.002f);
  ASSERT_EQ(r.joints.size(), 4u);
  for (int k = 0; k < 4; ++k) {
    const ContactThreshold& t = r.joints[k];
    const float planted_above = k < 2 ? 0.0f : heel_m;
    EXPECT_TRUE(t.calibrated) << t.name;
    EXPECT_GT(t.planted_frames, 400) << t.name;  // 0.6 s of every 1 s, both feet pooled
    // The 95th percentile of the planted heights: the planted height plus most of the 4 mm wobble.
    EXPECT_NEAR(t.planted_m - r.floor_m, planted_above + 0.004f, 0.003f) << t.name;
    // The swinging foot stays well above it: the full margin.
    ASSERT_TRUE(t.has_swing) << t.name;
    EXPECT_GT(t.swing_low_m - t.planted_m, 2.0f * p.contact_calibration.margin_m) << t.name;
    EXPECT_FLOAT_EQ(t.threshold_m, t.planted_m + p.contact_calibration.margin_m) << t.name;
    // Import stored exactly these (the report is reproducible from the database).
    EXPECT_EQ(db.skeleton.roles.contacts[k].height_threshold_m, t.threshold_m) << t.name;
  }
  // Pooled with the mirror twin: left and right get one threshold.
  EXPECT_EQ(r.joints[0].threshold_m, r.joints[1].threshold_m);
  EXPECT_EQ(r.joints[2].threshold_m, r.joints[3].threshold_m);
  EXPECT_TRUE(has(r.summary(), "floor 5.0 cm")) << r.summary();
}

// A swinging foot that skims the ground (lifted 3 cm at most) caps the margin at
// half the gap between the planted heights and its lowest swinging heights.
TEST(ContactThresholds, LowSwingCapsTheMargin) {
  const Walker w = synthetic_walker(0.05f, 0.06f, 0.03f);
  const SkeletonProfile p = walker_profile(std::string("contact_thresholds: calibrate\n") + kWalkerContacts);
  MotionDatabase db = import_walker(w, p);
  const ContactThresholdReport r = calibrate_contact_thresholds(db, p);
  const ContactThreshold& toe = r.joints[0];
  ASSERT_TRUE(toe.calibrated && toe.has_swing);
  const float gap = toe.swing_low_m - toe.planted_m;
  EXPECT_GT(gap, 0.0f);
  EXPECT_LT(gap, 2.0f * p.contact_calibration.margin_m);
  EXPECT_FLOAT_EQ(toe.threshold_m, toe.planted_m + 0.5f * gap);
  EXPECT_TRUE(has(r.summary(), "swinging down to")) << r.summary();
}

// contact_thresholds: profile (the default) keeps height_m exactly.
TEST(ContactThresholds, ProfileValuesAreKeptExactly) {
  const Walker w = synthetic_walker(0.05f, 0.06f);
  const SkeletonProfile p = walker_profile(kWalkerContacts);
  EXPECT_EQ(p.contact_thresholds, ContactThresholdSource::kProfile);
  const MotionDatabase db = import_walker(w, p);
  EXPECT_EQ(db.skeleton.roles.contacts[0].height_threshold_m, 0.03f);
  EXPECT_EQ(db.skeleton.roles.contacts[2].height_threshold_m, 0.09f);
  // LaFAN1 keeps the paper's 2.2 / 8.7 cm; cmu calibrates.
  const SkeletonProfile lafan = SkeletonProfile::load("lafan1");
  EXPECT_EQ(lafan.contact_thresholds, ContactThresholdSource::kProfile);
  ASSERT_EQ(lafan.contacts.size(), 4u);
  EXPECT_EQ(lafan.contacts[0].height_m, 0.022f);
  EXPECT_EQ(lafan.contacts[1].height_m, 0.022f);
  EXPECT_EQ(lafan.contacts[2].height_m, 0.087f);
  EXPECT_EQ(lafan.contacts[3].height_m, 0.087f);
  EXPECT_EQ(SkeletonProfile::load("cmu").contact_thresholds, ContactThresholdSource::kCalibrate);
}

// Too few planted frames: the profile's height_m, or an error naming the joint.
TEST(ContactThresholds, TooFewPlantedFramesFallBackOrFail) {
  const Walker w = synthetic_walker(0.05f, 0.06f);
  const std::string many = "contact_thresholds: calibrate\ncontact_calibration: {min_planted_frames: 100000}\n";
  const SkeletonProfile p = walker_profile(many + kWalkerContacts);
  const MotionDatabase db = import_walker(w, p);
  EXPECT_EQ(db.skeleton.roles.contacts[0].height_threshold_m, 0.03f);
  EXPECT_EQ(db.skeleton.roles.contacts[3].height_threshold_m, 0.09f);
  const SkeletonProfile bare = walker_profile(many +
                                              "contacts:\n  - {joint: LeftToe, detect: true}\n"
                                              "  - {joint: RightToe, detect: true}\n");
  const std::string msg = error_of([&] { import_walker(w, bare); });
  EXPECT_TRUE(has(msg, "walker") && has(msg, "LeftToe") && has(msg, "height_m")) << msg;
}

// A floor far below y = 0 cannot give a threshold the database can store.
TEST(ContactThresholds, FloorBelowTheOriginIsRefused) {
  const Walker w = synthetic_walker(-0.10f, 0.06f);
  const SkeletonProfile p = walker_profile(std::string("contact_thresholds: calibrate\n") + kWalkerContacts);
  const std::string msg = error_of([&] { import_walker(w, p); });
  EXPECT_TRUE(has(msg, "below y = 0") && has(msg, "LeftToe")) << msg;
}

TEST(ContactThresholds, ProfileKeysAreChecked) {
  std::string msg = error_of([] { walker_profile(std::string("contact_thresholds: measure\n") + kWalkerContacts); });
  EXPECT_TRUE(has(msg, "contact_thresholds") && has(msg, "calibrate") && has(msg, "'measure'")) << msg;
  msg = error_of([] {
    walker_profile(std::string("contact_calibration: {margin_m: 0.02}\n") + kWalkerContacts);
  });
  EXPECT_TRUE(has(msg, "contact_calibration")) << msg;
  msg = error_of([] { walker_profile("contacts:\n  - {joint: LeftToe, detect: true}\n"); });
  EXPECT_TRUE(has(msg, "height_m")) << msg;  // required unless calibrating
}

// The Xia captures (real mocap, CMU skeleton): calibrated thresholds sit just
// above the planted feet, far below the old hand-set 3.5 / 10 cm, and are the
// same for left and right (the import is mirrored and pooled).
TEST(ContactThresholds, XiaThresholdsFitThePlantedFeet) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  MotionDatabase db = xia_database();
  const ContactThresholdReport r = calibrate_contact_thresholds(db, SkeletonProfile::load("cmu"));
  RecordProperty("summary", r.summary());
  ASSERT_TRUE(r.has_floor);
  EXPECT_GT(r.floor_m, -0.03f);
  EXPECT_LT(r.floor_m, 0.01f);
  ASSERT_EQ(r.joints.size(), 4u);
  for (const ContactThreshold& t : r.joints) EXPECT_TRUE(t.calibrated) << t.name;
  EXPECT_EQ(r.joints[0].threshold_m, r.joints[1].threshold_m);
  EXPECT_EQ(r.joints[2].threshold_m, r.joints[3].threshold_m);
  EXPECT_GT(r.joints[0].threshold_m, 0.005f);
  EXPECT_LT(r.joints[0].threshold_m, 0.03f);
  EXPECT_GT(r.joints[2].threshold_m, 0.03f);
  EXPECT_LT(r.joints[2].threshold_m, 0.07f);
  for (size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(xia_database().skeleton.roles.contacts[k].height_threshold_m, r.joints[k].threshold_m);
  }
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

// reproduce hashes a built-in profile's text into its cache key.
TEST(SkeletonProfile, EmbeddedTextIsTheProfileItLoads) {
  const std::string text = SkeletonProfile::embedded_text("cmu");
  EXPECT_NE(text.find("contact_thresholds"), std::string::npos) << text;
  EXPECT_EQ(SkeletonProfile::load("cmu").name, YamlMap::load_string(text, "cmu").string("name", ""));
  EXPECT_TRUE(SkeletonProfile::embedded_text("no-such-profile").empty());
  EXPECT_NE(SkeletonProfile::embedded_text("lafan1"), text);
}

}  // namespace
}  // namespace trajaug

// ---------------------------------------------------------------- Holden-compatible import (issue 12)

namespace trajaug {
namespace {

// A two-joint take (tests/data/two_joint_profile.yaml) of `frames` 30 Hz
// frames, walking forward, saved under one of Holden's take names.
std::string holden_take(const std::string& stem, int frames) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
      "Xrotation\n  JOINT Leg\n  {\n    OFFSET 0 -40 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "    End Site\n    {\n      OFFSET 0 -40 0\n    }\n  }\n}\nMOTION\nFrames: " + std::to_string(frames) +
      "\nFrame Time: 0.033333\n";
  for (int f = 0; f < frames; ++f) {
    text += fmt::format("{:.4f} 90 {:.4f} 0 0 0 {:.4f} 0 0\n", 0.3 * std::sin(0.05 * f), 4.0 * f,
                        25.0 * std::sin(0.4 * f));
  }
  const std::string dir = temp_path("holden_" + std::to_string(frames));
  std::filesystem::create_directories(dir);
  write_text(dir + "/" + stem + ".bvh", text);
  return dir + "/" + stem + ".bvh";
}

const SkeletonProfile& two_joint() {
  static const SkeletonProfile p =
      SkeletonProfile::load(std::string(TRAJAUG_SOURCE_DIR) + "/tests/data/two_joint_profile.yaml");
  return p;
}

TEST(ImportHolden, CropsToHisRangeAndPlaysOneOverPointNineFaster) {
  const std::string take = holden_take("pushAndStumble1_subject5", 400);
  ImportOptions holden;
  holden.holden_compatible = true;
  const MotionDatabase db = import_bvh({take}, two_joint(), holden);
  // His sample count: int(0.9 * (2n - 1)) for n = 351 - 194 source frames.
  EXPECT_EQ(db.num_frames, static_cast<int>(0.9 * (2 * (351 - 194) - 1)));
  // The same as cropping the file by hand and importing with time_scale 1/0.9.
  BvhFile bvh = read_bvh(take);
  const int nch = bvh.num_channels;
  bvh.values.assign(bvh.values.begin() + 194 * nch, bvh.values.begin() + 351 * nch);
  bvh.num_frames = 351 - 194;
  const std::string cropped_dir = temp_path("holden_cropped");
  std::filesystem::create_directories(cropped_dir);
  write_bvh(cropped_dir + "/pushAndStumble1_subject5.bvh", bvh);
  SkeletonProfile scaled = two_joint();
  scaled.time_scale = kHoldenTimeScale;
  const MotionDatabase by_hand = import_bvh({cropped_dir + "/pushAndStumble1_subject5.bvh"}, scaled, ImportOptions{});
  EXPECT_TRUE(serialize_tadb(db) == serialize_tadb(by_hand));
  // Without the option the whole take at the profile's rate.
  EXPECT_EQ(import_bvh({take}, two_joint(), ImportOptions{}).num_frames, 2 * 400 - 1);
  // And it is a config key.
  EXPECT_TRUE(ImportOptions::from_yaml(YamlMap::load_string("holden_compatible: true", "c.yaml"), {}).holden_compatible);
}

TEST(ImportHolden, RefusesOtherTakesShortTakesAndAScaledProfile) {
  ImportOptions holden;
  holden.holden_compatible = true;
  // Shorter than his walk range [80, 7791).
  std::string msg = error_of([&] { import_bvh({holden_take("walk1_subject5", 400)}, two_joint(), holden); });
  EXPECT_TRUE(has(msg, "walk1_subject5.bvh")) << msg;
  EXPECT_TRUE(has(msg, "7791")) << msg;
  msg = error_of([&] { import_bvh({holden_take("dance1_subject2", 400)}, two_joint(), holden); });
  EXPECT_TRUE(has(msg, "dance1_subject2")) << msg;
  EXPECT_TRUE(has(msg, "run1_subject5")) << msg;
  SkeletonProfile scaled = two_joint();
  scaled.time_scale = 1.1f;
  msg = error_of([&] { import_bvh({holden_take("pushAndStumble1_subject5", 400)}, scaled, holden); });
  EXPECT_TRUE(has(msg, "time_scale")) << msg;
}

}  // namespace
}  // namespace trajaug
