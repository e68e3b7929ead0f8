#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "motion/bvh.h"
#include "motion/clip_ops.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/synth/footsteps.h"
#include "motion/synth/synth_capture.h"
#include "motion/tadb_io.h"
#include "tests/fixtures.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

// One shared capture for the suite: 3 minutes keeps it quick but long enough
// for the direction statistics.
const SynthCapture& capture() {
  static const SynthCapture cap = [] {
    SynthOptions o;
    o.seed = 7;
    o.minutes = 3.0;
    o.threads = 2;
    return generate_capture(o);
  }();
  return cap;
}

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("trajaug_synth_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

// The capture as written to BVH and read back (what users and the importer see).
struct Written {
  std::string dir;
  std::map<std::string, Clip> clips;
  Skeleton skeleton;
};
const Written& written() {
  static const Written w = [] {
    Written out;
    out.dir = temp_dir("written");
    write_capture(capture(), out.dir);
    for (const auto& take : capture().takes) {
      const BvhFile bvh = read_bvh(out.dir + "/" + take.clip.name + ".bvh");
      out.skeleton = bvh_skeleton(bvh, 0.01f);
      out.clips[take.clip.name] = bvh_to_clip(bvh, 0.01f, take.clip.name);
    }
    return out;
  }();
  return w;
}

TEST(Synth, TakesAreNamedLikeLafan1At30HzCentimetresZYX) {
  const auto& cap = capture();
  ASSERT_EQ(cap.takes.size(), 3u);
  EXPECT_EQ(cap.takes[0].clip.name, "walk1_subject5");
  EXPECT_EQ(cap.takes[1].clip.name, "run1_subject5");
  EXPECT_EQ(cap.takes[2].clip.name, "pushAndStumble1_subject5");
  EXPECT_EQ(cap.skeleton.num_bones(), 22);
  int frames = 0;
  for (const auto& t : cap.takes) {
    EXPECT_FLOAT_EQ(t.clip.fps, 30.0f);
    frames += t.clip.num_frames;
  }
  EXPECT_NEAR(frames / 30.0, 180.0, 1.0);
  const BvhFile bvh = read_bvh(written().dir + "/walk1_subject5.bvh");
  EXPECT_NEAR(bvh.frame_time_s, 1.0 / 30.0, 1e-6);
  EXPECT_EQ(bvh.joints[0].channels.size(), 6u);
  EXPECT_EQ(bvh.joints[1].channels[0], BvhChannel::kZrotation);
  EXPECT_EQ(bvh.joints[1].channels[2], BvhChannel::kXrotation);
  // Rest offsets in centimetres as LaFAN1 publishes them.
  EXPECT_NEAR(bvh.joints[2].offset.x(), 43.5f, 1e-3f);
  EXPECT_EQ(written().skeleton.names, cap.skeleton.names);
}

TEST(Synth, BoneLengthsAreConstantInTheWrittenFiles) {
  const Written& w = written();
  for (const auto& [name, clip] : w.clips) {
    std::vector<Vec3> wp;
    std::vector<Quat> wr;
    clip_world(w.skeleton, clip, wp, wr);
    for (int f = 0; f < clip.num_frames; ++f) {
      for (int j = 1; j < clip.num_bones; ++j) {
        const float len = (wp[f * clip.num_bones + j] - wp[f * clip.num_bones + w.skeleton.parents[j]]).norm();
        ASSERT_NEAR(len, w.skeleton.offsets[j].norm(), 1e-4f) << name << " frame " << f << " joint " << j;
      }
    }
  }
}

TEST(Synth, PlantedFeetStayPutAndUnderTheContactHeights) {
  const Written& w = written();
  const Skeleton& s = w.skeleton;
  const int toe[2] = {s.find("LeftToe"), s.find("RightToe")};
  const int ankle[2] = {s.find("LeftFoot"), s.find("RightFoot")};
  float worst_drift = 0.0f;
  for (const auto& take : capture().takes) {
    const Clip& clip = w.clips.at(take.clip.name);
    std::vector<Vec3> wp;
    std::vector<Quat> wr;
    clip_world(s, clip, wp, wr);
    const int nb = clip.num_bones;
    for (int side = 0; side < 2; ++side) {
      Vec3 anchor = Vec3::Zero();
      bool planted = false;
      for (int f = 0; f < clip.num_frames; ++f) {
        const bool c = take.toe_contact[2 * f + side] != 0;
        const Vec3 p = wp[f * nb + toe[side]];
        if (c && !planted) anchor = p;
        if (c) {
          worst_drift = std::max(worst_drift, (p - anchor).norm());
          EXPECT_LT(p.y(), 0.022f) << take.clip.name << " frame " << f;
          EXPECT_GT(p.y(), 0.0f);
        }
        planted = c;
      }
      // A standing foot is flat: the ankle under the heel threshold.
      for (int f = 0; f < clip.num_frames; ++f) {
        if (take.toe_contact[2 * f + side] && take.step_hz[f] == 0.0f) {
          EXPECT_LT(wp[f * nb + ankle[side]].y(), 0.087f) << take.clip.name << " frame " << f;
        }
      }
    }
  }
  EXPECT_LT(worst_drift, 0.01f);
}

TEST(Synth, DetectedContactsAgreeWithGroundTruth) {
  const SynthCapture& cap = capture();
  const SkeletonProfile profile = SkeletonProfile::load("lafan1");
  ImportOptions opt;  // 60 Hz, cubic
  for (const auto& take : cap.takes) {
    const MotionDatabase db = build_clip_database(cap.skeleton, profile, take.clip, opt, {});
    ASSERT_EQ(db.num_contacts(), 2);
    // Compare where the 60 Hz database frame and a 30 Hz ground-truth frame
    // fall at the same instant (every other database frame).
    int agree = 0, total = 0;
    for (int f = 0; f < db.num_frames; f += 2) {
      const int src = f / 2;
      if (src >= take.clip.num_frames) break;
      for (int side = 0; side < 2; ++side) {
        agree += (db.contact(f, side) == (take.toe_contact[2 * src + side] != 0)) ? 1 : 0;
        ++total;
      }
    }
    const double rate = static_cast<double>(agree) / total;
    RecordProperty(take.clip.name + "_agreement", std::to_string(rate));
    EXPECT_GE(rate, 0.95) << take.clip.name;
  }
}

TEST(Synth, DirectionFractionsMatchTheConfigAfterImport) {
  const Written& w = written();
  ImportOptions opt;
  const MotionDatabase db = import_bvh({w.dir}, SkeletonProfile::load("lafan1"), opt);
  int dir[3] = {0, 0, 0}, moving = 0;
  for (int f = 0; f < db.num_frames; ++f) {
    if (db.gait_speed[f] == GaitSpeed::kIdle) continue;
    ++moving;
    ++dir[static_cast<int>(db.gait_direction[f])];
  }
  ASSERT_GT(moving, 0);
  const SynthOptions def;
  EXPECT_NEAR(100.0 * dir[0] / moving, 100.0 * def.forward_fraction, 3.0);
  EXPECT_NEAR(100.0 * dir[1] / moving, 100.0 * def.sideways_fraction, 3.0);
  EXPECT_NEAR(100.0 * dir[2] / moving, 100.0 * def.backward_fraction, 3.0);
  // Every gait is present.
  int run = 0, walk = 0, idle = 0;
  for (int f = 0; f < db.num_frames; ++f) {
    run += db.gait_speed[f] == GaitSpeed::kRun;
    walk += db.gait_speed[f] == GaitSpeed::kWalk;
    idle += db.gait_speed[f] == GaitSpeed::kIdle;
  }
  EXPECT_GT(run, db.num_frames / 5);
  EXPECT_GT(walk, db.num_frames / 5);
  EXPECT_GT(idle, db.num_frames / 50);
}

TEST(Synth, CadenceFollowsHumanGait) {
  EXPECT_NEAR(synth::step_frequency_hz(1.4, 0.0), 1.9, 0.1);
  EXPECT_GE(synth::step_frequency_hz(3.0, 1.0), 2.6);
  EXPECT_LE(synth::step_frequency_hz(5.0, 1.0), 3.0);
  // Measured: touchdowns per second during steady forward walking.
  const SynthTake& walk = capture().takes[0];
  int touchdowns = 0, frames = 0;
  double hz_sum = 0.0;
  for (int f = 1; f < walk.clip.num_frames; ++f) {
    if (walk.step_hz[f] == 0.0f || walk.gait_direction[f] != GaitDirection::kForward) continue;
    ++frames;
    hz_sum += walk.step_hz[f];
    for (int side = 0; side < 2; ++side) touchdowns += walk.toe_contact[2 * f + side] && !walk.toe_contact[2 * (f - 1) + side];
  }
  ASSERT_GT(frames, 300);
  EXPECT_NEAR(touchdowns / (frames / 30.0), hz_sum / frames, 0.15);
}

TEST(Synth, SameSeedSameBytesAnyThreadCount) {
  SynthOptions a;
  a.seed = 3;
  a.minutes = 0.5;
  a.standing_take_s = 6.0;
  a.threads = 1;
  SynthOptions b = a;
  b.threads = 3;
  const std::string da = temp_dir("seed_a"), db = temp_dir("seed_b");
  write_capture(generate_capture(a), da);
  write_capture(generate_capture(b), db);
  for (const char* f : {"walk1_subject5.bvh", "run1_subject5.bvh", "pushAndStumble1_subject5.bvh",
                        "walk1_subject5.contacts.csv"}) {
    EXPECT_EQ(read_text_file(da + "/" + f, 1 << 30), read_text_file(db + "/" + f, 1 << 30)) << f;
  }
  SynthOptions c = a;
  c.seed = 4;
  const SynthCapture other = generate_capture(c);
  EXPECT_NE(other.takes[0].clip.pos(300, 0), generate_capture(a).takes[0].clip.pos(300, 0));
}

// Golden bytes (a stage's output byte for byte, across versions, not only
// across runs): the procedural capture of seed 3 (half a minute, a 6 s
// standing take) as the BVH and contacts text `synth-capture` writes, and
// imported (mirrored, 60 Hz, as `import --mirror`) as .tadb bytes, by FNV-1a 64
// hash. A change to the generator, the BVH writer, the importer or the .tadb
// format changes a hash. When the change is intended, regenerate: run
//   build/bin/test_synth --gtest_filter='Synth.GoldenBytes*'
// copy the values the failure prints (the first of each EXPECT_EQ) into the
// table below, and say in the commit why the bytes changed.
TEST(Synth, GoldenBytesOfTheCaptureAndItsImport) {
  using test_fixture::fnv1a64_hex;
  const SynthCapture cap = test_fixture::procedural_capture(0.5, 6.0, 3);
  const std::string dir = temp_dir("golden");
  write_capture(cap, dir);
  ImportOptions io;
  io.mirror = true;
  const std::vector<uint8_t> tadb = serialize_tadb(capture_database(cap, io));
  EXPECT_EQ(fnv1a64_hex(read_text_file(dir + "/walk1_subject5.bvh", 1 << 30)), "3fb9ca7e0ef57bac");
  EXPECT_EQ(fnv1a64_hex(read_text_file(dir + "/walk1_subject5.contacts.csv", 1 << 30)), "2df8381f3ef2a1cb");
  EXPECT_EQ(fnv1a64_hex(read_text_file(dir + "/pushAndStumble1_subject5.bvh", 1 << 30)), "956d01570928f86b");
  EXPECT_EQ(fnv1a64_hex(tadb), "7d09c6f0cf6d1f6f");
  std::filesystem::remove_all(dir);
}

TEST(Synth, OptionsAreValidated) {
  SynthOptions o;
  o.forward_fraction = 0.9;  // sums to 1.05
  EXPECT_THROW(o.validate(), Error);
  const YamlMap bad = YamlMap::load_string("seed: 1\nminutse: 3\n", "cfg.yaml");
  try {
    SynthOptions::from_yaml(bad, SynthOptions{});
    FAIL() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("minutse"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cfg.yaml"), std::string::npos);
  }
  EXPECT_THROW(SynthOptions::from_yaml(YamlMap::load_string("minutes: -1\n", "c.yaml"), SynthOptions{}), Error);
}

}  // namespace
}  // namespace trajaug
