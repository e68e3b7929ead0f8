#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "control/features.h"
#include "control/recorded_control.h"
#include "models/mann.h"
#include "models/mann_controller.h"
#include "models/mann_dataset.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "motion/random.h"
#include "motion/synth/synth_capture.h"
#include "motion/yaml_config.h"
#include "tests/fixtures.h"
#include "tests/mann_fixture.h"

namespace trajaug {
namespace {


std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("trajaug_mannrt_" + std::to_string(::getpid()) + "_" + name)).string();
}

// A capture with made-up phases (one cycle per second while moving): the
// runtime side needs phases, not good ones.
const MotionDatabase& phased() {
  static const MotionDatabase db = [] {
    Progress::set_enabled(false);
    MotionDatabase d = test_fixture::procedural_database(0.5, 4.0);
    PhaseData& p = d.phases;
    p.channels = 2;
    p.window_s = 2.0f;
    for (int f = 0; f < d.num_frames; ++f) {
      const bool moving = d.gait_speed[f] != GaitSpeed::kIdle;
      for (int c = 0; c < 2; ++c) {
        const float x = f / d.fps * (1.0f + c) + 0.25f * c;
        p.phase.push_back(x - std::floor(x));
        p.frequency.push_back(1.0f + c);
        p.amplitude.push_back(moving ? 1.0f : 0.05f);
        p.offset.push_back(0.0f);
      }
    }
    p.compute_manifold();
    d.validate();
    return d;
  }();
  return db;
}

// The layout of a net for phased(): two phase channels.
MannLayout layout_of(const MotionDatabase& db) {
  MannLayout l;
  l.bones = db.num_bones;
  l.channels = 2;
  l.contacts = db.num_contacts();
  return l;
}

MannNet random_net(const MannLayout& l, const MotionDatabase& db, int hidden) {
  MannNet n;
  n.layout = l;
  n.fps = db.fps;
  n.skeleton_parents = db.skeleton.parents;
  n.contact_bones = db.contact_bones;
  for (int j = 0; j < db.num_bones; ++j) n.bone_lengths.push_back(j == 0 ? 0.0f : db.skeleton.offsets[j].norm());
  test_fixture::randomise_mann_weights(n, 4, 16, hidden, 0.2f, 0.05f, 3);
  return n;
}

TEST(MannDataset, PairsDescribeTheDatabase) {
  const MotionDatabase& db = phased();
  const MannDataset d = build_mann_dataset(db, 2);
  const MannLayout& l = d.layout;
  EXPECT_EQ(l.x_size(), 78 + 78 + 12 * 22);
  EXPECT_EQ(l.g_size(), 13 * 2 * 2);
  EXPECT_EQ(l.y_size(), 12 * 22 + 36 + 3 + 6 + 2);
  EXPECT_EQ(d.size(), db.num_frames - static_cast<int>(db.ranges.size()));
  // Threads split the pairs without changing a byte.
  const MannDataset one = build_mann_dataset(db, 1);
  EXPECT_TRUE(one.x == d.x && one.g == d.g && one.y == d.y);
  // The root motion, integrated, is the database's root path.
  const ClipRange& r = db.ranges[0];
  Vec3 p = db.bone_positions[db.index(r.start, 0)];
  float yaw = yaw_of(db.bone_rotations[db.index(r.start, 0)] * Vec3::UnitZ());
  for (int i = 0; i + 1 < r.length(); ++i) {
    MannOutputState s;
    decode_mann_output(l, &d.y[static_cast<size_t>(i) * l.y_size()], s);
    p += quat_yaw(yaw) * Vec3(s.dx, 0.0f, s.dz);
    yaw += s.dyaw;
  }
  const Vec3 end = db.bone_positions[db.index(r.stop - 1, 0)];
  EXPECT_LT((Vec3(p.x(), 0, p.z()) - Vec3(end.x(), 0, end.z())).norm(), 0.01f);
  // The current trajectory sample is the root itself; the gait one-hot is one-hot.
  const float* x = &d.x[static_cast<size_t>(100) * l.x_size()];
  EXPECT_NEAR(x[6 * 6 + 0], 0.0f, 1e-6);
  EXPECT_NEAR(x[6 * 6 + 3], 1.0f, 1e-5);  // facing +z in its own frame
  float hot = 0.0f;
  for (int c = 0; c < 6; ++c) hot += x[78 + 6 * 6 + c];
  EXPECT_EQ(hot, 1.0f);
  // Gating: the current sample is the frame's manifold; a future one the phase
  // advanced by frequency x time.
  const int f = d.frames[100];
  const float* g = &d.g[static_cast<size_t>(100) * l.g_size()];
  EXPECT_NEAR(g[6 * 4 + 0], db.phases.manifold[static_cast<size_t>(f) * 4 + 0], 1e-6);
  const float ahead = db.phases.phase[static_cast<size_t>(f) * 2] + db.phases.frequency[static_cast<size_t>(f) * 2] * 12 / db.fps;
  EXPECT_NEAR(g[12 * 4 + 0], db.phases.amplitude[static_cast<size_t>(f) * 2] * std::sin(6.2831853f * ahead), 1e-4);
  MotionDatabase no_phases = db;
  no_phases.phases = PhaseData{};
  EXPECT_THROW(build_mann_dataset(no_phases), Error);
}

TEST(MannNet, BlendMatchesANaiveDoubleLoopAndTheFileRoundTrips) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  const MannNet n = random_net(l, db, 37);  // odd width: the unrolled pass's tail runs
  Random r(9);
  std::vector<float> x(l.x_size()), g(l.g_size()), y(l.y_size());
  for (float& v : x) v = static_cast<float>(r.uniform(-1, 1));
  for (float& v : g) v = static_cast<float>(r.uniform(-1, 1));
  std::vector<float> alpha;
  n.evaluate(x.data(), g.data(), y.data(), &alpha);
  // The oracle: gate and experts in double, straight from the definitions.
  std::vector<double> h(16), a(4);
  for (int i = 0; i < 16; ++i) {
    double s = n.gating_b0[i];
    for (int j = 0; j < l.g_size(); ++j) s += n.gating_w0(i, j) * g[j];
    h[i] = s > 0 ? s : std::expm1(s);
  }
  double z = 0;
  for (int e = 0; e < 4; ++e) {
    double s = n.gating_b1[e];
    for (int i = 0; i < 16; ++i) s += n.gating_w1(e, i) * h[i];
    a[e] = std::exp(s);
    z += a[e];
  }
  for (int e = 0; e < 4; ++e) {
    a[e] /= z;
    EXPECT_NEAR(alpha[e], a[e], 1e-5);
  }
  std::vector<double> v(x.begin(), x.end());
  for (int k = 0; k < 3; ++k) {
    std::vector<double> o(n.weights[k][0].rows(), 0.0);
    for (int e = 0; e < 4; ++e) {
      for (size_t i = 0; i < o.size(); ++i) {
        double s = n.biases[k][e][i];
        for (size_t j = 0; j < v.size(); ++j) s += n.weights[k][e](i, j) * v[j];
        o[i] += a[e] * s;
      }
    }
    if (k < 2) {
      for (double& t : o) t = t > 0 ? t : std::expm1(t);
    }
    v = o;
  }
  double err = 0, mag = 0;
  for (int i = 0; i < l.y_size(); ++i) {
    const double want = v[i] * n.y_std[i] + n.y_mean[i];
    err += (y[i] - want) * (y[i] - want);
    mag += want * want;
  }
  EXPECT_LT(std::sqrt(err / mag), 1e-5);
  const std::string path = temp_path("net.bin");
  write_mann(path, n);
  const MannNet back = read_mann(path);
  std::vector<float> y2(l.y_size());
  back.evaluate(x.data(), g.data(), y2.data());
  EXPECT_EQ(y, y2);
  std::vector<uint8_t> bytes = read_binary_file(path, int64_t{1} << 30);
  bytes[bytes.size() / 3] ^= 4;
  write_file_atomic(path, bytes.data(), bytes.size());
  EXPECT_THROW(read_mann(path), Error);
  std::filesystem::remove(path);
}

TEST(MannNet, ABatchEqualsEachInputAloneBitForBit) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  const MannNet n = random_net(l, db, 37);
  Random r(21);
  const int batch = 5;
  std::vector<std::vector<float>> x(batch, std::vector<float>(l.x_size())), g(batch, std::vector<float>(l.g_size()));
  std::vector<std::vector<float>> y(batch, std::vector<float>(l.y_size())), alone(batch, std::vector<float>(l.y_size()));
  std::vector<std::vector<float>> alpha(batch), alpha_alone(batch);
  for (int j = 0; j < batch; ++j) {
    for (float& v : x[j]) v = static_cast<float>(r.uniform(-1, 1));
    for (float& v : g[j]) v = static_cast<float>(r.uniform(-1, 1));
    n.evaluate(x[j].data(), g[j].data(), alone[j].data(), &alpha_alone[j]);
  }
  std::vector<const float*> xp, gp;
  std::vector<float*> yp;
  std::vector<std::vector<float>*> ap;
  for (int j = 0; j < batch; ++j) {
    xp.push_back(x[j].data());
    gp.push_back(g[j].data());
    yp.push_back(y[j].data());
    ap.push_back(j == 2 ? nullptr : &alpha[j]);  // a null gate output is allowed
  }
  n.evaluate_batch(batch, xp.data(), gp.data(), yp.data(), ap.data());
  for (int j = 0; j < batch; ++j) {
    EXPECT_EQ(y[j], alone[j]) << "input " << j;
    if (j != 2) {
      EXPECT_EQ(alpha[j], alpha_alone[j]) << "input " << j;
    }
  }
  EXPECT_TRUE(alpha[2].empty());
  EXPECT_NE(y[0], y[1]);  // the inputs differ, so must the outputs
}

TEST(MannController, SteppedTogetherEqualsSteppedAlone) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  const MannNet n = random_net(l, db, 64);
  const ControlTrajectory c = load_recorded_control(test_fixture::recording("simulation_run.bin"));
  MannController a(n, MannControllerOptions{}), b(n, MannControllerOptions{});
  MannController a2(n, MannControllerOptions{}), b2(n, MannControllerOptions{});
  const int offset = 400;  // b and b2 steer with a later part of the recording
  for (int k = 0; k < 300; ++k) {
    const Pose pa = a.step(c.inputs[k]);
    const Pose pb = b.step(c.inputs[k + offset]);
    Controller* cs[2] = {&a2, &b2};
    const ControlInput* in[2] = {&c.inputs[k], &c.inputs[k + offset]};
    const Pose* out[2] = {nullptr, nullptr};
    a2.step_together(cs, in, 2, out);
    for (int j = 0; j < pa.num_bones(); ++j) {
      ASSERT_EQ(pa.positions[j], out[0]->positions[j]) << "frame " << k << " bone " << j;
      ASSERT_EQ(pb.positions[j], out[1]->positions[j]) << "frame " << k << " bone " << j;
      ASSERT_EQ(pa.rotations[j].coeffs(), out[0]->rotations[j].coeffs()) << "frame " << k << " bone " << j;
    }
    ASSERT_EQ(a.phases(), a2.phases());
    ASSERT_EQ(b.gate(), b2.gate());
  }
  EXPECT_NE(a.phases(), b.phases());
}

TEST(MannController, StaysFiniteAndBoundedUnderRecordedSteering) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  const MannNet n = random_net(l, db, 64);
  MannController mann(n, MannControllerOptions{});
  const ControlTrajectory c = load_recorded_control(test_fixture::recording("simulation_run.bin"));
  for (int k = 0; k < 900; ++k) {
    const Pose& p = mann.step(c.inputs[k]);
    ASSERT_EQ(p.num_bones(), db.num_bones);
    for (int b = 0; b < p.num_bones(); ++b) {
      ASSERT_TRUE(p.positions[b].allFinite() && p.rotations[b].coeffs().allFinite()) << "frame " << k;
      ASSERT_NEAR(p.rotations[b].norm(), 1.0f, 1e-3f);
    }
    ASSERT_EQ(mann.gate().size(), 4u);
  }
  Pose wrong;
  wrong.positions.assign(3, Vec3::Zero());
  EXPECT_THROW(mann.reset(wrong), Error);
}

// A net that has collapsed to a fixed point of its phase output, as the
// undertrained nets of issue 11 did under autoregression: whatever its input,
// it predicts the same manifold (phase 0 at the idle amplitude 0.3) and a
// frequency of 1.5 Hz. The run-time phase must still advance at the predicted
// frequency, and the amplitude must not sit at the idle level while walking.
MannNet stalled_net(const MotionDatabase& db, const MannLayout& l) {
  MannNet n = random_net(l, db, 16);
  for (int c = 0; c < l.channels; ++c) {
    const int m = l.y_phase() + 2 * c, f = l.y_phase() + 2 * l.channels + c;
    n.y_mean[m] = 0.0f;
    n.y_mean[m + 1] = 0.3f;
    n.y_mean[f] = 1.5f;
    n.y_std[m] = n.y_std[m + 1] = n.y_std[f] = 1e-6f;
  }
  for (int k = 0; k < MannLayout::kGaitClasses; ++k) {
    for (int c = 0; c < l.channels; ++c) n.gait_amplitude[static_cast<size_t>(k) * l.channels + c] = k < 2 ? 0.3f : 1.0f;
  }
  return n;
}

ControlInput walk_forward() {
  ControlInput in;
  in.stick = Vec3(0.0f, 0.0f, 1.0f);
  in.gait = ControlGait::kWalk;
  return in;
}

// Mean phase advance per frame (cycles) of channel 0 over `frames` steps.
double mean_advance(MannController& mann, const ControlInput& in, int frames) {
  double total = 0.0;
  float last = mann.phases()[0];
  for (int k = 0; k < frames; ++k) {
    mann.step(in);
    double d = mann.phases()[0] - last;
    d -= std::floor(d + 0.5);
    total += d;
    last = mann.phases()[0];
  }
  return total / frames;
}

// The failure of issue 11 as a model: the net's predicted phase advances at
// only a quarter of the true rate (slope 0.25) with an error of 0.08 cycles
// RMS per frame, against a true advance of 0.025 cycles per frame (1.5 Hz at
// 60 Hz). Taken as it is (pull 1) the phase crawls and jitters; integrating
// the frequency with the default half-way pull it keeps most of its rate and
// half the jitter.
TEST(MannPhaseUpdate, KeepsItsRateWhenThePredictionUnderAdvances) {
  const float dt = 1.0f / 60.0f, f = 1.5f, a = f * dt;
  auto run = [&](float pull, double* jitter) {
    Random r(5);
    float phase = 0.0f;
    double total = 0.0, sq = 0.0;
    const int n = 6000;
    for (int k = 0; k < n; ++k) {
      const float predicted = phase + 0.25f * a + static_cast<float>(0.08 * r.normal());
      const float next = mann_phase_update(phase, predicted, f, dt, pull);
      double d = next - phase;
      d -= std::floor(d + 0.5);
      total += d;
      sq += (d - a) * (d - a);
      phase = next;
    }
    *jitter = std::sqrt(sq / n);
    return total / n / a;  // the rate as a fraction of the true one
  };
  double jitter_old = 0.0, jitter_new = 0.0;
  const double old_rate = run(1.0f, &jitter_old);
  const double new_rate = run(1.0f - std::exp2(-dt / MannControllerOptions{}.phase_pull_halflife_s), &jitter_new);
  EXPECT_LT(old_rate, 0.35);   // the stall
  EXPECT_GT(new_rate, 0.55);   // 1 - 0.5 (1 - 0.25) = 0.625
  EXPECT_LT(jitter_new, 0.6 * jitter_old);
  // The arithmetic: the shorter arc, the wrap into [0, 1).
  EXPECT_NEAR(mann_phase_update(0.95f, 0.05f, 0.0f, dt, 0.5f), 0.0f, 1e-5f);
  EXPECT_NEAR(mann_phase_update(0.9f, 0.9f, 6.0f, 0.1f, 0.0f), 0.5f, 1e-5f);
}

// A net that has collapsed to a fixed point of its phase output, as the
// undertrained nets of issue 11 did under autoregression: whatever its input,
// it predicts the same manifold (phase 0 at the idle amplitude 0.3) and a
// frequency of 1.5 Hz. With a weak pull the controller's phase still advances
// at the predicted frequency; the old update (the predicted angle) stalls.
TEST(MannController, PhaseIntegratesThePredictedFrequency) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  const MannNet n = stalled_net(db, l);
  const double want = 1.5 / db.fps;  // cycles per frame
  MannControllerOptions weak;
  weak.phase_pull_halflife_s = 1.0f;
  MannController mann(n, weak);
  const double fixed = mean_advance(mann, walk_forward(), 600);
  EXPECT_GT(fixed, 0.8 * want);
  EXPECT_LT(fixed, 1.02 * want);
  EXPECT_NEAR(mann.frequencies()[0], 1.5f, 1e-3f);
  MannControllerOptions old;
  old.phase_pull_halflife_s = 0.0f;
  MannController stalled(n, old);
  EXPECT_LT(std::abs(mean_advance(stalled, walk_forward(), 600)), 1e-4);
}

TEST(MannController, FeedsTheGaitClassTheTrainingLabelsWouldGive) {
  ControlInput in = walk_forward();
  in.style = ControlStyle::kStrafe;  // facing +Z held, stick straight ahead: forward motion
  EXPECT_EQ(control_gait_class_as_labelled(in), 2);
  in.stick = Vec3(1.0f, 0.0f, 0.0f);  // sideways
  EXPECT_EQ(control_gait_class_as_labelled(in), 3);
  in.stick = Vec3(0.0f, 0.0f, -1.0f);  // backward
  in.gait = ControlGait::kRun;
  EXPECT_EQ(control_gait_class_as_labelled(in), 5);
  in.gait = ControlGait::kIdle;  // the data labels standing forward
  EXPECT_EQ(control_gait_class_as_labelled(in), 0);
  in = walk_forward();
  in.stick = Vec3(1.0f, 0.0f, 0.0f);  // forward style: faces where it goes
  EXPECT_EQ(control_gait_class_as_labelled(in), 2);
}

TEST(MannController, AmplitudeStaysAtTheMovingLevelWhileTheStickAsksToMove) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  const MannNet n = stalled_net(db, l);
  MannController mann(n, MannControllerOptions{});
  for (int k = 0; k < 120; ++k) mann.step(walk_forward());
  for (float a : mann.amplitudes()) EXPECT_NEAR(a, 0.8f, 1e-4f);  // the floor: 0.8 x the walk amplitude 1.0
  ControlInput idle;
  for (int k = 0; k < 120; ++k) mann.step(idle);
  for (float a : mann.amplitudes()) EXPECT_NEAR(a, 0.3f, 1e-3f);  // standing: the prediction, low-passed
  MannControllerOptions none;
  none.moving_amplitude_floor = 0.0f;
  MannController collapsed(n, none);
  for (int k = 0; k < 120; ++k) collapsed.step(walk_forward());
  for (float a : collapsed.amplitudes()) EXPECT_NEAR(a, 0.3f, 1e-3f);  // without the floor: the idle attractor
  MannControllerOptions bad;
  bad.phase_pull_halflife_s = -1.0f;
  EXPECT_THROW(MannController(n, bad), Error);
}

TEST(MannController, OptionsFromTheConfigSection) {
  const MannControllerOptions o = MannControllerOptions::from_yaml(
      YamlMap::load_string("phase_pull_halflife_s: 0\nmoving_amplitude_floor: 0.5\n", "t.yaml"), MannControllerOptions{});
  EXPECT_EQ(o.phase_pull_halflife_s, 0.0f);
  EXPECT_EQ(o.moving_amplitude_floor, 0.5f);
  EXPECT_EQ(o.amplitude_smoothing_s, MannControllerOptions{}.amplitude_smoothing_s);
  EXPECT_THROW(MannControllerOptions::from_yaml(YamlMap::load_string("phase_pul_s: 1\n", "t.yaml"), {}), Error);
  EXPECT_THROW(MannControllerOptions::from_yaml(YamlMap::load_string("moving_amplitude_floor: -1\n", "t.yaml"), {}), Error);
}

TEST(MannNet, RefusesGaitAmplitudesThatDoNotFitTheLayout) {
  const MotionDatabase& db = phased();
  const MannLayout l = layout_of(db);
  MannNet n = random_net(l, db, 8);
  n.gait_amplitude.pop_back();
  EXPECT_THROW(n.validate(), Error);
  n.gait_amplitude.push_back(-1.0f);
  EXPECT_THROW(n.validate(), Error);
  const std::vector<float> a = mann_gait_amplitudes(db);
  ASSERT_EQ(a.size(), 12u);
  EXPECT_NEAR(a[0 * 2], 0.05f, 1e-5f);  // idle forward: the made-up idle amplitude
  EXPECT_NEAR(a[2 * 2], 1.0f, 1e-5f);   // walk forward
}

}  // namespace
}  // namespace trajaug
