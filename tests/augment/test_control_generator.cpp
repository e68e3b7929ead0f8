#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include "control/control_generator.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

// Chi-square critical value at p = 0.001 for 5 degrees of freedom (6 classes).
constexpr double kChi2Df5P001 = 20.515;

ControlOptions small(uint64_t seed = 1, int frames = 6000) {
  ControlOptions o;
  o.seed = seed;
  o.total_frames = frames;
  return o;
}

std::string error_of(const std::string& yaml) {
  try {
    ControlOptions::from_yaml(YamlMap::load_string(yaml, "test.yaml"), ControlOptions{});
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

double heading_change(const Vec3& a, const Vec3& b) {
  return std::abs(std::atan2(a.x() * b.z() - a.z() * b.x(), a.x() * b.x() + a.z() * b.z()));
}

TEST(ControlGenerator, DefaultTrajectoryValidatesAndStickIsAtMostOne) {
  const GeneratedControls g = generate_controls_detailed(small(1, 36000));
  const ControlTrajectory& t = g.trajectory;
  EXPECT_NO_THROW(t.validate());
  ASSERT_EQ(t.num_frames(), 36000);
  ASSERT_EQ(t.path.size(), 36000u);
  EXPECT_EQ(t.fps, 60.0f);
  EXPECT_EQ(t.source, "generated seed 1");
  float peak = 0.0f;
  for (const ControlInput& c : t.inputs) {
    ASSERT_LE(c.stick.norm(), 1.0f + 1e-6f);
    ASSERT_EQ(c.stick.y(), 0.0f);
    peak = std::max(peak, c.stick.norm());
  }
  EXPECT_GT(peak, 0.99f);  // running reaches full stick
  // The path grew past its first batch of segments, and stays continuous.
  EXPECT_GT(g.segments.size(), 32u);
  for (int k = 0; k + 1 < g.path.num_segments(); ++k) {
    ASSERT_LT((g.path.placed(k).end_m() - g.path.placed(k + 1).start_m()).norm(), 1e-4);
    ASSERT_LT((g.path.placed(k).end_tangent() - g.path.placed(k + 1).start_tangent()).norm(), 1e-4);
  }
}

TEST(ControlGenerator, WindowLengthsStayInRange) {
  ControlOptions o = small(4, 30000);
  const GeneratedControls g = generate_controls_detailed(o);
  const auto& starts = g.trajectory.window_starts;
  ASSERT_GE(starts.size(), 20u);
  ASSERT_EQ(starts.size(), g.windows.size());
  EXPECT_EQ(starts[0], 0);
  int lo = 1 << 30, hi = 0;
  for (size_t w = 0; w < g.windows.size(); ++w) {
    const int n = g.windows[w].num_frames;
    ASSERT_GE(n, 120);
    ASSERT_LE(n, 1200);
    ASSERT_EQ(g.windows[w].start_frame, starts[w]);
    if (w + 1 < starts.size()) {
      ASSERT_EQ(starts[w + 1] - starts[w], n);
    } else {
      ASSERT_LE(o.total_frames - starts[w], n);  // the last one is cut at the end
    }
    lo = std::min(lo, n), hi = std::max(hi, n);
  }
  EXPECT_LT(lo, 300);
  EXPECT_GT(hi, 1000);
  // Every frame of a window carries the window's class.
  for (size_t w = 0; w < g.windows.size(); ++w) {
    const int end = w + 1 < starts.size() ? starts[w + 1] : o.total_frames;
    for (int i = starts[w]; i < end; ++i) ASSERT_EQ(g.trajectory.inputs[i].gait_class(), g.windows[w].gait_class);
  }
}

TEST(ControlGenerator, GaitClassesNearUniform) {
  ControlOptions o = small(8, 45000);
  o.window_min_frames = 10;
  o.window_max_frames = 20;
  const GeneratedControls g = generate_controls_detailed(o);
  std::vector<int> counts(kNumControlClasses);
  for (const ControlWindow& w : g.windows) ++counts[w.gait_class];
  const double expected = static_cast<double>(g.windows.size()) / kNumControlClasses;
  double chi2 = 0.0;
  for (int c : counts) chi2 += (c - expected) * (c - expected) / expected;
  EXPECT_GT(g.windows.size(), 2500u);
  EXPECT_LT(chi2, kChi2Df5P001);
}

TEST(ControlGenerator, ClassWeightsAreHonoured) {
  ControlOptions o = small(8, 20000);
  o.window_min_frames = 10;
  o.window_max_frames = 20;
  for (double& w : o.class_weights) w = 0.0;
  o.class_weights[3] = 1.0;  // walk_strafe
  o.class_weights[4] = 3.0;  // run_forward
  const GeneratedControls g = generate_controls_detailed(o);
  int walk_strafe = 0, run_forward = 0;
  for (const ControlWindow& w : g.windows) {
    ASSERT_TRUE(w.gait_class == 3 || w.gait_class == 4) << w.gait_class;
    walk_strafe += w.gait_class == 3;
    run_forward += w.gait_class == 4;
  }
  const double share = static_cast<double>(run_forward) / (walk_strafe + run_forward);
  EXPECT_NEAR(share, 0.75, 0.05);
}

TEST(ControlGenerator, SettledIdleGivesZeroStickAndAStillPath) {
  const GeneratedControls g = generate_controls_detailed(small(2, 36000));
  const ControlTrajectory& t = g.trajectory;
  int settled = 0;
  for (int i = 0; i + 1 < t.num_frames(); ++i) {
    if (g.target_speed_mps[i] != 0.0 || std::abs(g.speed_mps[i]) > 1e-9) continue;
    ++settled;
    ASSERT_EQ(t.inputs[i].gait, ControlGait::kIdle);
    ASSERT_EQ(t.inputs[i].stick, Vec3::Zero()) << "frame " << i;
    ASSERT_EQ(t.path[i], t.path[i + 1]) << "frame " << i;
  }
  EXPECT_GT(settled, 3000);
  // And the speed spring does settle inside idle windows: 4 s after an idle
  // window starts, every frame is settled.
  for (const ControlWindow& w : g.windows) {
    if (w.gait_class / 2 != 0) continue;
    for (int i = w.start_frame + 240; i < std::min(w.start_frame + w.num_frames, t.num_frames()); ++i) {
      ASSERT_EQ(g.speed_mps[i], 0.0) << "frame " << i;
      ASSERT_EQ(t.inputs[i].stick, Vec3::Zero()) << "frame " << i;
    }
  }
}

TEST(ControlGenerator, StickFollowsThePathAndSpeedsFollowTheSpring) {
  const GeneratedControls g = generate_controls_detailed(small(5, 20000));
  const ControlTrajectory& t = g.trajectory;
  int moving = 0;
  for (int i = 0; i + 1 < t.num_frames(); ++i) {
    // s advances by speed / fps.
    ASSERT_NEAR(g.s_m[i + 1] - g.s_m[i], std::max(0.0, g.speed_mps[i]) / 60.0, 1e-9);
    // (Below 0.1 m/s a frame's step is lost in float path positions hundreds of metres out.)
    if (t.inputs[i].stick.norm() < 1e-3f || g.speed_mps[i] < 0.1) continue;
    ++moving;
    // d_i = x(s_{i+1}) - x(s_i), normalised.
    const Vec3 d = (t.path[i + 1] - t.path[i]).normalized();
    ASSERT_GT(d.dot(t.inputs[i].stick.normalized()), 0.999f) << "frame " << i;
  }
  EXPECT_GT(moving, 8000);
  // The speed approaches its window target (speed targets in the walk/run range).
  for (const ControlWindow& w : g.windows) {
    if (w.gait_class / 2 == 0) {
      EXPECT_EQ(w.speed_mps, 0.0);
      continue;
    }
    EXPECT_GE(w.speed_mps, 1.5);
    EXPECT_LE(w.speed_mps, 4.0);
    const int last = std::min(w.start_frame + w.num_frames, t.num_frames()) - 1;
    if (last - w.start_frame > 150) {
      EXPECT_NEAR(g.speed_mps[last], w.speed_mps, 1e-2);
    }
  }
}

TEST(ControlGenerator, MagnitudeFollowsGait) {
  const GeneratedControls g = generate_controls_detailed(small(6, 36000));
  const ControlTrajectory& t = g.trajectory;
  for (const ControlWindow& w : g.windows) {
    const int last = std::min(w.start_frame + w.num_frames, t.num_frames()) - 1;
    if (last - w.start_frame < 150) continue;
    const float m = t.inputs[last].stick.norm();
    switch (w.gait_class / 2) {
      case 0: EXPECT_EQ(m, 0.0f); break;
      case 1:
        EXPECT_NEAR(m, 0.5 + 0.5 * (w.speed_mps - 1.5) / 2.5, 1e-2);
        EXPECT_GE(m, 0.49f);
        break;
      case 2: EXPECT_NEAR(m, 1.0, 1e-2); break;
    }
  }
}

TEST(ControlGenerator, FacingFollowsStickForwardAndHoldsWhileStrafing) {
  for (StrafeFacing mode : {StrafeFacing::kRandom, StrafeFacing::kPathTangent}) {
    ControlOptions o = small(3, 20000);
    o.strafe_facing = mode;
    const GeneratedControls g = generate_controls_detailed(o);
    const ControlTrajectory& t = g.trajectory;
    int strafe_windows = 0;
    for (size_t w = 0; w < g.windows.size(); ++w) {
      const int a = g.windows[w].start_frame;
      const int b = std::min(a + g.windows[w].num_frames, t.num_frames());
      if (g.windows[w].gait_class % 2 == 1) {
        ++strafe_windows;
        for (int i = a; i < b; ++i) ASSERT_EQ(t.inputs[i].facing, t.inputs[a].facing);
        if (mode == StrafeFacing::kPathTangent) {
          const Vec2d tan = g.path.tangent(g.s_m[a]);
          EXPECT_NEAR(t.inputs[a].facing.x(), tan.x(), 1e-5);
          EXPECT_NEAR(t.inputs[a].facing.z(), tan.y(), 1e-5);
        } else {
          EXPECT_NEAR(t.inputs[a].facing.x(), std::cos(g.windows[w].facing_rad), 1e-5);
        }
      } else {
        for (int i = a; i < b; ++i) {
          const Vec3 s = t.inputs[i].stick;
          if (s != Vec3::Zero()) {
            ASSERT_GT(s.normalized().dot(t.inputs[i].facing), 0.9999f);
          } else if (i > a) {
            ASSERT_EQ(t.inputs[i].facing, t.inputs[i - 1].facing);
          }
        }
      }
    }
    EXPECT_GT(strafe_windows, 3);
  }
}

TEST(ControlGenerator, SharpTurnsExist) {
  const GeneratedControls g = generate_controls_detailed(small(1, 36000));
  const ControlTrajectory& t = g.trajectory;
  // Heading rate of the stick (rad/s) per frame; per moving window its peak once
  // the speed spring has settled (1 s in).
  std::vector<double> peaks;
  int straight = 0, sharp = 0, counted = 0;
  for (const ControlWindow& w : g.windows) {
    if (w.gait_class / 2 == 0) continue;
    double peak = 0.0;
    const int b = std::min(w.start_frame + w.num_frames, t.num_frames()) - 1;
    for (int i = w.start_frame + 60; i < b; ++i) {
      const Vec3 a = t.inputs[i].stick, c = t.inputs[i + 1].stick;
      if (a.norm() < 1e-3f || c.norm() < 1e-3f) continue;
      const double rate = heading_change(a, c) * 60.0;
      peak = std::max(peak, rate);
      ++counted;
      straight += rate < 0.5;
      sharp += rate > 8.0;
    }
    peaks.push_back(peak);
  }
  ASSERT_GE(peaks.size(), 10u);
  std::sort(peaks.begin(), peaks.end());
  EXPECT_GT(peaks.back(), 10.0 * peaks.front());
  EXPECT_GT(peaks.back(), 20.0);   // a snap turn: > 1 rad in 3 frames
  EXPECT_LT(peaks.front(), 10.0);  // and windows of gentle bends only
  // Mostly straight or gently curving, with a tail of sharp turns.
  EXPECT_GT(straight, counted / 2);
  EXPECT_GT(sharp, counted / 200);
  EXPECT_LT(sharp, counted / 10);
}

TEST(ControlGenerator, SameSeedSameBytesOtherSeedOtherBytes) {
  const std::string a = controls_csv(generate_controls(small(21, 3000)));
  const std::string b = controls_csv(generate_controls(small(21, 3000)));
  const std::string c = controls_csv(generate_controls(small(22, 3000)));
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(ControlGenerator, PathExtensionIsSeamless) {
  // Batches of 2 segments, extended many times, give the same path as one batch of 64.
  ControlOptions few = small(9, 12000), many = small(9, 12000);
  few.segments = 2;
  many.segments = 64;
  const GeneratedControls a = generate_controls_detailed(few);
  const GeneratedControls b = generate_controls_detailed(many);
  EXPECT_GT(a.path.num_segments(), 20);
  EXPECT_EQ(controls_csv(a.trajectory), controls_csv(b.trajectory));
}

TEST(ControlGenerator, CsvHasTheDocumentedColumns) {
  const ControlTrajectory t = generate_controls(small(3, 500));
  const std::string csv = controls_csv(t);
  const std::string header = csv.substr(0, csv.find('\n'));
  EXPECT_EQ(header,
            "frame,path_x,path_z,stick_x,stick_z,magnitude,idle_forward,idle_strafe,walk_forward,walk_strafe,"
            "run_forward,run_strafe,facing_x,facing_z");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 501);
  EXPECT_EQ(csv.find("-0.000000"), std::string::npos);
  // Row 1: 14 fields and exactly one class set.
  const size_t r0 = csv.find('\n') + 1;
  const std::string row = csv.substr(r0, csv.find('\n', r0) - r0);
  EXPECT_EQ(std::count(row.begin(), row.end(), ','), 13);
  EXPECT_EQ(row.substr(0, 2), "0,");
}

TEST(ControlGenerator, WritesThePlotFiles) {
  const auto dir = std::filesystem::temp_directory_path() / ("trajaug_ctrl_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const GeneratedControls g = generate_controls_detailed(small(3, 1200));
  const std::string prefix = (dir / "ctrl").string();
  write_control_plot_files(prefix, g, 8);
  const std::string controls = read_text_file(prefix + ".csv", 1 << 26);
  const std::string segments = read_text_file(prefix + ".segments.csv", 1 << 26);
  const std::string path = read_text_file(prefix + ".path.csv", 1 << 26);
  EXPECT_EQ(controls, controls_csv(g.trajectory));
  EXPECT_EQ(segments.rfind("# r1_m 1.000000 3.000000 r2_m 0.200000 5.000000\nsegment,kind,x,z\n", 0), 0u);
  EXPECT_NE(segments.find("\n7,3,"), std::string::npos);  // the 8th segment's x3
  EXPECT_EQ(segments.find("\n8,"), std::string::npos);
  EXPECT_EQ(path.rfind("s,x,z,segment\n0.000000,0.000000,0.000000,0\n", 0), 0u);
  write_controls_csv((dir / "only.csv").string(), g.trajectory);
  EXPECT_EQ(read_text_file((dir / "only.csv").string(), 1 << 26), controls);
  std::filesystem::remove_all(dir);
}

TEST(ControlOptions, FromYamlReadsEveryKey) {
  const std::string yaml =
      "seed: 7\nw: 2.0\nr1_min_w: 0.5\nr1_max_w: 2.0\nr2_min_w: 0.1\nr2_max_w: 4.0\nsegments: 5\n"
      "window_min_frames: 30\nwindow_max_frames: 40\n"
      "class_weights: {idle_forward: 0, idle_strafe: 2, walk_forward: 3, walk_strafe: 4, run_forward: 5, run_strafe: 6}\n"
      "walk_speed_min_w: 1.0\nwalk_speed_max_w: 2.0\nrun_speed_min_w: 3.0\nrun_speed_max_w: 5.0\n"
      "walk_magnitude_min: 0.3\nwalk_magnitude_max: 0.7\nrun_magnitude: 0.9\nspeed_halflife_s: 0.5\n"
      "strafe_facing: path_tangent\nfps: 30\ntotal_frames: 900\npath_sample_step_w: 0.02\n";
  const ControlOptions o = ControlOptions::from_yaml(YamlMap::load_string(yaml, "c.yaml"), ControlOptions{});
  EXPECT_EQ(o.seed, 7u);
  EXPECT_EQ(o.w, 2.0);
  EXPECT_EQ(o.r1_min_w, 0.5);
  EXPECT_EQ(o.r1_max_w, 2.0);
  EXPECT_EQ(o.r2_min_w, 0.1);
  EXPECT_EQ(o.r2_max_w, 4.0);
  EXPECT_EQ(o.segments, 5);
  EXPECT_EQ(o.window_min_frames, 30);
  EXPECT_EQ(o.window_max_frames, 40);
  for (int c = 0; c < kNumControlClasses; ++c) EXPECT_EQ(o.class_weights[c], c == 0 ? 0.0 : c + 1.0);
  EXPECT_EQ(o.walk_speed_min_w, 1.0);
  EXPECT_EQ(o.walk_speed_max_w, 2.0);
  EXPECT_EQ(o.run_speed_min_w, 3.0);
  EXPECT_EQ(o.run_speed_max_w, 5.0);
  EXPECT_EQ(o.walk_magnitude_min, 0.3);
  EXPECT_EQ(o.walk_magnitude_max, 0.7);
  EXPECT_EQ(o.run_magnitude, 0.9);
  EXPECT_EQ(o.speed_halflife_s, 0.5);
  EXPECT_EQ(o.strafe_facing, StrafeFacing::kPathTangent);
  EXPECT_EQ(o.fps, 30.0);
  EXPECT_EQ(o.total_frames, 900);
  EXPECT_EQ(o.path_sample_step_w, 0.02);
  // Missing keys keep the defaults given.
  ControlOptions d;
  d.total_frames = 77;
  EXPECT_EQ(ControlOptions::from_yaml(YamlMap::load_string("seed: 3\n", "c.yaml"), d).total_frames, 77);
  // And the scale reaches the generated path speeds (w = 2: 2..4 m/s walking).
  const GeneratedControls g = generate_controls_detailed(o);
  EXPECT_EQ(g.trajectory.fps, 30.0f);
  for (const ControlWindow& w : g.windows) {
    if (w.gait_class / 2 == 1) {
      EXPECT_TRUE(w.speed_mps >= 2.0 && w.speed_mps <= 4.0) << w.speed_mps;
    } else if (w.gait_class / 2 == 2) {
      EXPECT_TRUE(w.speed_mps >= 6.0 && w.speed_mps <= 10.0) << w.speed_mps;
    }
  }
  EXPECT_NEAR(g.radii.r1_max_m, 4.0, 1e-12);
}

TEST(ControlOptions, ErrorsNameTheKeyAndTheFile) {
  struct Case {
    const char* yaml;
    const char* key;
  };
  const Case cases[] = {
      {"windw_min_frames: 10\n", "windw_min_frames"},                      // unknown key
      {"r1_min_w: -1\n", "r1_min_w"},                                      // out of range
      {"fps: 0\n", "fps"},
      {"total_frames: 0\n", "total_frames"},
      {"speed_halflife_s: 0\n", "speed_halflife_s"},
      {"run_magnitude: 1.5\n", "run_magnitude"},
      {"window_min_frames: 500\nwindow_max_frames: 100\n", "window_min_frames"},  // min above max
      {"r2_min_w: 6\n", "r2_min_w"},                                       // above the default max 5
      {"walk_speed_min_w: 3\nwalk_speed_max_w: 2\n", "walk_speed_min_w"},
      {"walk_magnitude_min: 0.9\nwalk_magnitude_max: 0.2\n", "walk_magnitude_min"},
      {"class_weights: {idle_forward: 0, idle_strafe: 0, walk_forward: 0, walk_strafe: 0, run_forward: 0, "
       "run_strafe: 0}\n",
       "class_weights"},
      {"class_weights: {walk: 1}\n", "walk"},
      {"class_weights: {run_strafe: -1}\n", "run_strafe"},
      {"strafe_facing: sideways\n", "strafe_facing"},
      {"segments: 0\n", "segments"},
  };
  for (const Case& c : cases) {
    const std::string e = error_of(c.yaml);
    EXPECT_NE(e.find("test.yaml"), std::string::npos) << c.yaml << " -> " << e;
    EXPECT_NE(e.find(c.key), std::string::npos) << c.yaml << " -> " << e;
  }
  EXPECT_EQ(error_of("seed: 5\n"), "");
}

TEST(ControlOptions, ValidateNamesTheKey) {
  ControlOptions o;
  EXPECT_NO_THROW(o.validate());
  o.r1_min_w = 4.0;
  try {
    o.validate();
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("r1_min_w"), std::string::npos) << e.what();
  }
  o = ControlOptions{};
  o.class_weights[2] = std::nan("");
  EXPECT_THROW(o.validate(), Error);
  EXPECT_THROW(generate_controls(o), Error);
  o = ControlOptions{};
  o.window_min_frames = 0;
  EXPECT_THROW(o.validate(), Error);
}

}  // namespace
}  // namespace trajaug
