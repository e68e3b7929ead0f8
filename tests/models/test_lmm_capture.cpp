#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>

#include "models/lmm_capture.h"
#include "motion/bvh.h"
#include "motion/clip_ops.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/synth_capture.h"
#include "motion/yaml_config.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

const LmmNets& nets() {
  static const LmmNets n = load_lmm_nets(test_fixture::reference_nets());
  return n;
}

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("trajaug_lmmcap_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  return d.string();
}

// Short captures keep the suite at a few seconds.
LmmCaptureOptions short_options(double bias) {
  LmmCaptureOptions o;
  o.seed = 5;
  o.minutes = 1.0;
  o.takes = 2;
  o.direction_bias = bias;
  o.threads = 2;
  return o;
}

const LmmCapture& capture(double bias) {
  static const LmmCapture forward = generate_lmm_capture(nets(), lafan1_skeleton(), short_options(1.0));
  static const LmmCapture sideways = generate_lmm_capture(nets(), lafan1_skeleton(), short_options(0.0));
  return bias > 0.5 ? forward : sideways;
}

MotionDatabase imported(const LmmCapture& cap, const std::string& name, bool mirror) {
  const std::string dir = temp_dir(name);
  write_lmm_capture(cap, dir);
  ImportOptions opt;
  opt.mirror = mirror;
  MotionDatabase db = import_bvh({dir}, SkeletonProfile::load("lafan1"), opt);
  std::filesystem::remove_all(dir);
  return db;
}

// Shares of moving frames per direction, by the importer's generic labeller.
std::array<double, 3> direction_shares(const MotionDatabase& db) {
  std::array<double, 3> n = {0.0, 0.0, 0.0};
  double moving = 0.0;
  for (int f = 0; f < db.num_frames; ++f) {
    if (db.gait_speed[f] == GaitSpeed::kIdle) continue;
    moving += 1.0;
    n[static_cast<int>(db.gait_direction[f])] += 1.0;
  }
  for (double& v : n) v /= std::max(moving, 1.0);
  return n;
}

TEST(LmmCapture, TakesAreLafan1BvhAndImportWithTheLafan1Profile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const LmmCapture& cap = capture(1.0);
  ASSERT_EQ(cap.takes.size(), 2u);
  const std::string dir = temp_dir("layout");
  write_lmm_capture(cap, dir);
  const std::string first = dir + "/" + cap.takes[0].clip.name + ".bvh";
  const BvhFile bvh = read_bvh(first);
  EXPECT_NEAR(bvh.frame_time_s, 1.0 / 30.0, 1e-6);
  EXPECT_EQ(bvh.num_frames, 900);  // 1 minute over 2 takes at 30 Hz
  ASSERT_EQ(bvh.joints.size(), 22u);
  EXPECT_EQ(bvh.joints[0].name, "Hips");
  EXPECT_EQ(bvh.joints[0].channels.size(), 6u);
  EXPECT_EQ(bvh.joints[1].channels[0], BvhChannel::kZrotation);  // ZYX as LaFAN1
  EXPECT_EQ(bvh.joints[1].channels[1], BvhChannel::kYrotation);
  EXPECT_EQ(bvh.joints[1].channels[2], BvhChannel::kXrotation);
  EXPECT_NEAR(bvh.joints[2].offset.x(), 43.5f, 1e-3f);  // centimetres
  EXPECT_TRUE(std::filesystem::exists(dir + "/" + cap.takes[0].clip.name + ".contacts.csv"));
  std::filesystem::remove_all(dir);

  const MotionDatabase db = imported(cap, "import", true);
  db.validate();
  EXPECT_EQ(db.profile, "lafan1");
  EXPECT_EQ(db.ranges.size(), 4u);  // two takes and their mirrors
  EXPECT_NEAR(db.duration_s(), 4 * 30.0, 0.5);
  EXPECT_EQ(db.skeleton.names[0], "Simulation");
  EXPECT_EQ(db.num_contacts(), 2);
}

TEST(LmmCapture, MotionIsFiniteUprightAndTravelsWhatTheControlsAsk) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  for (double bias : {1.0, 0.0}) {
    const LmmCapture& cap = capture(bias);
    for (const LmmTake& t : cap.takes) {
      const Clip& c = t.clip;
      ASSERT_EQ(c.num_frames, 900);
      float lo = 1e9f, hi = -1e9f;
      for (int f = 0; f < c.num_frames; ++f) {
        for (int b = 0; b < c.num_bones; ++b) {
          ASSERT_TRUE(c.pos(f, b).allFinite() && c.rot(f, b).coeffs().allFinite()) << t.clip.name << " frame " << f;
        }
        lo = std::min(lo, c.pos(f, 0).y());
        hi = std::max(hi, c.pos(f, 0).y());
      }
      // The hips stay at standing/running height: no fall, no flight.
      EXPECT_GT(lo, 0.6f) << t.clip.name;
      EXPECT_LT(hi, 1.2f) << t.clip.name;
      // The nets follow the character simulation's path (±25% of its length).
      RecordProperty(t.clip.name + "_travelled_over_nominal", std::to_string(t.travelled_m / t.nominal_m));
      EXPECT_GT(t.nominal_m, 20.0) << t.clip.name;
      EXPECT_NEAR(t.travelled_m / t.nominal_m, 1.0, 0.25) << t.clip.name << " bias " << bias;
      EXPECT_EQ(t.recoveries, 0) << t.clip.name;
      // The written root path has the same length as the nets' (Hips ground track).
      double hips = 0.0;
      for (int f = 1; f < c.num_frames; ++f) {
        Vec3 d = c.pos(f, 0) - c.pos(f - 1, 0);
        d.y() = 0.0f;
        hips += d.norm();
      }
      EXPECT_NEAR(hips / t.travelled_m, 1.0, 0.35) << t.clip.name;
    }
  }
}

TEST(LmmCapture, DirectionBiasGivesStrafeAndBackwardFrames) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const auto fwd = direction_shares(imported(capture(1.0), "fwd", false));
  const auto side = direction_shares(imported(capture(0.0), "side", false));
  RecordProperty("bias1_forward_sideways_backward",
                 std::to_string(fwd[0]) + " " + std::to_string(fwd[1]) + " " + std::to_string(fwd[2]));
  RecordProperty("bias0_forward_sideways_backward",
                 std::to_string(side[0]) + " " + std::to_string(side[1]) + " " + std::to_string(side[2]));
  EXPECT_GT(fwd[0], 0.85);  // forward only: the labeller sees forward travel
  EXPECT_GT(side[1], 0.2);  // uniform directions: much sideways and backward travel
  EXPECT_GT(side[2], 0.1);
  EXPECT_GT(side[1] + side[2], fwd[1] + fwd[2] + 0.3);
  // The control intent written beside the takes says the same.
  int strafe = 0, back = 0, n = 0;
  for (const LmmTake& t : capture(0.0).takes) {
    for (size_t f = 0; f < t.gait_direction.size(); ++f) {
      if (t.gait_speed[f] == GaitSpeed::kIdle) continue;
      ++n;
      strafe += t.gait_direction[f] == GaitDirection::kSideways;
      back += t.gait_direction[f] == GaitDirection::kBackward;
    }
  }
  ASSERT_GT(n, 0);
  EXPECT_GT(static_cast<double>(strafe) / n, 0.2);
  EXPECT_GT(static_cast<double>(back) / n, 0.1);
}

// Mean world speed (m/s at 30 Hz) of the toes while the nets say they touch.
double planted_toe_speed(const LmmCapture& cap) {
  const int toes[2] = {cap.skeleton.find("LeftToe"), cap.skeleton.find("RightToe")};
  double sum = 0.0;
  int n = 0;
  for (const LmmTake& t : cap.takes) {
    std::vector<Vec3> wp;
    std::vector<Quat> wr;
    clip_world(cap.skeleton, t.clip, wp, wr);
    const int nb = t.clip.num_bones;
    for (int f = 1; f < t.clip.num_frames; ++f) {
      for (int side = 0; side < 2; ++side) {
        if (!t.toe_contact[2 * f + side] || !t.toe_contact[2 * (f - 1) + side]) continue;
        sum += (wp[f * nb + toes[side]] - wp[(f - 1) * nb + toes[side]]).norm() * 30.0;
        ++n;
      }
    }
  }
  return n > 0 ? sum / n : 0.0;
}

TEST(LmmCapture, FootLockHoldsThePlantedToes) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  LmmCaptureOptions o = short_options(0.7);
  o.minutes = 0.5;
  const LmmCapture raw = generate_lmm_capture(nets(), lafan1_skeleton(), o);
  o.foot_lock = true;
  const LmmCapture locked = generate_lmm_capture(nets(), lafan1_skeleton(), o);
  const double v_raw = planted_toe_speed(raw), v_locked = planted_toe_speed(locked);
  RecordProperty("planted_toe_speed_raw_mps", std::to_string(v_raw));
  RecordProperty("planted_toe_speed_locked_mps", std::to_string(v_locked));
  EXPECT_GT(v_raw, 0.1);  // the nets skate
  EXPECT_LT(v_locked, 0.5 * v_raw);
  // The root path is the nets' either way.
  EXPECT_EQ(raw.takes[0].clip.pos(200, 0), locked.takes[0].clip.pos(200, 0));
  EXPECT_NE(o.key_text(), short_options(0.7).key_text());
}

TEST(LmmCapture, SameSeedSameBytesAnyThreadCount) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  LmmCaptureOptions a;
  a.seed = 9;
  a.minutes = 0.25;
  a.takes = 2;
  a.threads = 1;
  LmmCaptureOptions b = a;
  b.threads = 2;
  const std::string da = temp_dir("seed_a"), db = temp_dir("seed_b");
  const LmmCapture ca = generate_lmm_capture(nets(), lafan1_skeleton(), a);
  write_lmm_capture(ca, da);
  write_lmm_capture(generate_lmm_capture(nets(), lafan1_skeleton(), b), db);
  for (const LmmTake& t : ca.takes) {
    for (const std::string ext : {".bvh", ".contacts.csv"}) {
      EXPECT_EQ(read_text_file(da + "/" + t.clip.name + ext, 1 << 30),
                read_text_file(db + "/" + t.clip.name + ext, 1 << 30))
          << t.clip.name << ext;
    }
  }
  LmmCaptureOptions c = a;
  c.seed = 10;
  // Another seed steers another path: the whole root track differs (frame
  // indices stay inside the take, a.take_frames() long).
  const LmmCapture cc = generate_lmm_capture(nets(), lafan1_skeleton(), c);
  ASSERT_EQ(cc.takes[0].clip.num_frames, ca.takes[0].clip.num_frames);
  const int last = ca.takes[0].clip.num_frames - 1;
  EXPECT_GT((cc.takes[0].clip.pos(last, 0) - ca.takes[0].clip.pos(last, 0)).norm(), 0.01);
  EXPECT_NE(cc.takes[0].clip.positions, ca.takes[0].clip.positions);
  EXPECT_NE(a.key_text(), c.key_text());
  std::filesystem::remove_all(da);
  std::filesystem::remove_all(db);
}

TEST(LmmCapture, BadOptionsAreRefusedWithTheirName) {
  auto message = [](const LmmCaptureOptions& o) -> std::string {
    try {
      o.validate();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  LmmCaptureOptions o;
  o.direction_bias = 1.5;
  EXPECT_NE(message(o).find("direction_bias"), std::string::npos);
  o = LmmCaptureOptions{};
  o.minutes = 0.0;
  EXPECT_NE(message(o).find("minutes"), std::string::npos);
  o = LmmCaptureOptions{};
  o.minutes = 0.5;
  o.takes = 10;  // 3 s per take
  EXPECT_NE(message(o).find("per take"), std::string::npos);
  o = LmmCaptureOptions{};
  o.window_min_frames = 700;  // above the maximum 600
  EXPECT_NE(message(o).find("window_min_frames"), std::string::npos);
  o = LmmCaptureOptions{};
  o.idle_share = 1.0;
  EXPECT_NE(message(o).find("idle_share"), std::string::npos);
  EXPECT_EQ(message(LmmCaptureOptions{}), "");

  try {
    LmmCaptureOptions::from_yaml(YamlMap::load_string("seed: 1\ndirection_bais: 0.5\n", "cfg.yaml"), {});
    FAIL() << "unknown key accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("direction_bais"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cfg.yaml"), std::string::npos);
  }
  EXPECT_THROW(LmmCaptureOptions::from_yaml(YamlMap::load_string("direction_bias: 2\n", "c.yaml"), {}), Error);
  const LmmCaptureOptions y =
      LmmCaptureOptions::from_yaml(YamlMap::load_string("minutes: 2\ntakes: 3\ndirection_bias: 0.4\n", "c.yaml"), {});
  EXPECT_DOUBLE_EQ(y.minutes, 2.0);
  EXPECT_EQ(y.takes, 3);
  EXPECT_DOUBLE_EQ(y.direction_bias, 0.4);

  // A skeleton that is not the nets' LaFAN1 bone order.
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  Skeleton wrong = lafan1_skeleton();
  std::swap(wrong.names[1], wrong.names[5]);
  try {
    generate_lmm_capture(nets(), wrong, short_options(1.0));
    FAIL() << "wrong skeleton accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("LeftUpLeg"), std::string::npos);
  }
}

}  // namespace
}  // namespace trajaug
