#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <unistd.h>

#include "control/recorded_control.h"
#include "models/mann.h"
#include "models/mann_controller.h"
#include "models/mann_dataset.h"
#include "models/torch/mann_module.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "motion/random.h"
#include "motion/yaml_config.h"
#include "motion/synth/synth_capture.h"
#include "train/checkpoint.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("trajaug_mann_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

// A one-minute capture with (briefly trained) phases.
// `minutes` of the procedural capture with one epoch of PAE phases.
MotionDatabase make_phased(double minutes) {
  Progress::set_enabled(false);
  MotionDatabase d = test_fixture::procedural_database(minutes, 8.0);
  PhaseOptions p;
  p.schedule.epochs = 1;
  p.schedule.restart_epochs = 1;
  p.schedule.learning_rate = 1e-3f;
  const std::string dir = temp_dir("pae");
  label_phases(d, p, dir, false);
  std::filesystem::remove_all(dir);
  return d;
}

const MotionDatabase& phased() {
  static const MotionDatabase db = make_phased(1.0);
  return db;
}

MannTrainOptions small_options(int epochs) {
  MannTrainOptions o;
  o.hidden = {128, 128};
  o.schedule.epochs = epochs;
  o.schedule.restart_epochs = 8;
  o.schedule.log_every = 20;
  return o;
}

TEST(Mann, FlatRuntimeMatchesTheLibTorchModuleAndTheFileRoundTrips) {
  const MotionDatabase& db = phased();
  const std::string dir = temp_dir("parity");
  train_mann(db, small_options(1), dir, false);
  const MannNet net = read_mann(dir + "/mann.bin");
  // The trained file gives the layout and skeleton; the weights compared come
  // from a module built here and exported into that net.
  MannModuleOptions mo;
  mo.x_size = net.layout.x_size();
  mo.g_size = net.layout.g_size();
  mo.y_size = net.layout.y_size();
  mo.hidden = {64, 32};
  torch::manual_seed(5);
  MannModule m(mo);
  m->eval();
  MannNet flat = net;
  m->export_weights(flat);
  flat.x_mean.setZero();
  flat.x_std.setOnes();
  flat.g_mean.setZero();
  flat.g_std.setOnes();
  flat.y_mean.setZero();
  flat.y_std.setOnes();
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({4, mo.x_size}), g = torch::randn({4, mo.g_size});
  const torch::Tensor y = m->forward(x, g).contiguous();
  std::vector<float> out(mo.y_size);
  for (int b = 0; b < 4; ++b) {
    const torch::Tensor xb = x[b].contiguous(), gb = g[b].contiguous();
    flat.evaluate(xb.data_ptr<float>(), gb.data_ptr<float>(), out.data());
    double err = 0, mag = 0;
    for (int i = 0; i < mo.y_size; ++i) {
      err += std::pow(out[i] - y[b][i].item<float>(), 2);
      mag += std::pow(y[b][i].item<float>(), 2);
    }
    EXPECT_LT(std::sqrt(err / mag), 1e-5) << "row " << b;
  }
  write_mann(dir + "/copy.bin", flat);
  const MannNet back = read_mann(dir + "/copy.bin");
  EXPECT_TRUE(back.weights[1][3] == flat.weights[1][3]);
  EXPECT_TRUE(back.y_std == flat.y_std);
  // A flipped byte is refused.
  std::vector<uint8_t> bytes = read_binary_file(dir + "/copy.bin", int64_t{1} << 30);
  bytes[bytes.size() / 2] ^= 1;
  write_file_atomic(dir + "/bad.bin", bytes.data(), bytes.size());
  EXPECT_THROW(read_mann(dir + "/bad.bin"), Error);
  std::filesystem::remove_all(dir);
}

// The rollout's deferred expert-weight gradients (one product per layer over
// all K calls) equal autograd's per-call sums, for every parameter, through a
// fed-back output as the trainer's rollout has; the inputs' gradients too.
TEST(Mann, DeferredExpertGradientsEqualAutogradsOverARollout) {
  MannModuleOptions mo;
  mo.x_size = 24;
  mo.g_size = 10;
  mo.y_size = 16;
  mo.experts = 4;
  mo.gating_hidden = 12;
  mo.hidden = {32, 20};
  mo.dropout = 0.0f;
  const int B = 5, K = 4;
  torch::manual_seed(11);
  const torch::Tensor x0 = torch::randn({K, B, mo.x_size}), g = torch::randn({K, B, mo.g_size});
  auto gradients = [&](bool defer, torch::Tensor* x_grad) {
    torch::manual_seed(12);
    MannModule m(mo);
    m->train();
    m->set_defer_weight_gradients(defer);
    const torch::Tensor x_in = x0.clone().requires_grad_(true);
    torch::Tensor loss = torch::zeros({});
    torch::Tensor fed;
    for (int k = 0; k < K; ++k) {
      torch::Tensor x = x_in[k];
      if (k > 0) x = torch::cat({x.narrow(1, 0, mo.x_size - mo.y_size), fed}, 1);
      const torch::Tensor y = m->forward(x, g[k]);
      loss = loss + (y - 0.3f).square().mean() * static_cast<float>(k + 1);
      fed = y;
    }
    loss.backward();
    if (defer) m->add_deferred_gradients();
    *x_grad = x_in.grad();
    std::vector<torch::Tensor> out;
    for (const auto& p : m->parameters()) out.push_back(p.grad().clone());
    return out;
  };
  torch::Tensor gx_graph, gx_deferred;
  const std::vector<torch::Tensor> graph = gradients(false, &gx_graph);
  const std::vector<torch::Tensor> deferred = gradients(true, &gx_deferred);
  ASSERT_EQ(graph.size(), deferred.size());
  for (size_t i = 0; i < graph.size(); ++i) {
    ASSERT_TRUE(deferred[i].defined()) << "parameter " << i;
    const float scale = graph[i].abs().max().item<float>();
    ASSERT_GT(scale, 0.0f) << "parameter " << i;
    EXPECT_LT((graph[i] - deferred[i]).abs().max().item<float>(), 1e-5f * scale) << "parameter " << i;
  }
  EXPECT_LT((gx_graph - gx_deferred).abs().max().item<float>(), 1e-5f * gx_graph.abs().max().item<float>());
}

TEST(Mann, TrainsAndTheControllerFollowsTheRecordedSteering) {
  // Two minutes, four epochs (the iterations of eight over one minute): one
  // minute holds a handful of segments, and since the capture steps through
  // diagonals (0.3.4) which ones decide the net (one minute of seed 1 gave a
  // bone-length error of 0.09, seeds 2-5 0.022-0.054; two minutes give
  // 0.027-0.033 on seeds 1-5).
  static const MotionDatabase two_minutes = make_phased(2.0);
  const MotionDatabase& db = two_minutes;
  const std::string dir = temp_dir("train");
  const MannTrainReport r = train_mann(db, small_options(4), dir, false);
  EXPECT_LT(r.final_loss, 0.6 * r.first_loss);
  const MannNet net = read_mann(dir + "/mann.bin");
  // The amplitude floor off: this 4-epoch net on two minutes of capture with
  // made-up phases is driven off its data by it (mean bone-length error 0.67
  // with the floor, 0.02 without, measured on one minute before 0.3.4); the floor is a run-time prop for
  // nets that fall into the idle attractor (docs/DECISIONS.md), and this test
  // checks that training gives a net that can be steered.
  MannControllerOptions options;
  options.moving_amplitude_floor = 0.0f;
  MannController mann(net, options);
  Pose start;
  for (int j = 0; j < db.num_bones; ++j) {
    start.positions.push_back(db.bone_positions[db.index(0, j)]);
    start.rotations.push_back(db.bone_rotations[db.index(0, j)]);
    start.velocities.push_back(Vec3::Zero());
    start.angular_velocities.push_back(Vec3::Zero());
  }
  start.contacts.assign(db.num_contacts(), 1);
  mann.reset(start);
  const ControlTrajectory c = load_recorded_control(test_fixture::recording("simulation_walk.bin"));
  double len_err = 0.0, travelled = 0.0;
  float worst = 0.0f;
  long n = 0;
  Vec3 prev = start.positions[0];
  for (int k = 0; k < c.num_frames(); ++k) {
    const Pose& p = mann.step(c.inputs[k]);
    for (int b = 0; b < p.num_bones(); ++b) {
      ASSERT_TRUE(p.positions[b].allFinite() && p.rotations[b].coeffs().allFinite())
          << "frame " << k << " bone " << b << " root " << p.positions[0].transpose() << " pos " << p.positions[b].transpose();
    }
    for (int b = 1; b < p.num_bones(); ++b) {
      const float len = db.skeleton.offsets[b].norm();
      if (len < 1e-3f) continue;
      const float e = std::abs(p.positions[b].norm() - len) / len;
      len_err += e;
      worst = std::max(worst, e);
      ++n;
    }
    travelled += (p.positions[0] - prev).norm();
    prev = p.positions[0];
  }
  RecordProperty("mean_bone_length_error", std::to_string(len_err / n));
  RecordProperty("worst_bone_length_error", std::to_string(worst));
  RecordProperty("travelled_m", std::to_string(travelled));
  RecordProperty("clamped_values", std::to_string(mann.clamped()));
  EXPECT_LT(len_err / n, 0.05);
  EXPECT_GT(travelled, 20.0);  // it moved along the 2.5 minutes of steering
  std::filesystem::remove_all(dir);
}

// How much the net's normalised output moves when its inputs are disturbed as
// the run time disturbs them: the fed-back pose off by `pose_sigma` std, or
// every phase amplitude scaled by `amplitude_scale`. Mean over pairs and
// the predicted pose's values of |dy| / std.
double sensitivity(const MannNet& net, const MannDataset& data, float pose_sigma, float amplitude_scale) {
  const MannLayout& l = net.layout;
  Random rng(77);
  const int xs = l.x_size(), gs = l.g_size(), ys = l.y_size(), pose_at = xs - l.pose_size();
  std::vector<float> x(xs), g(gs), y0(ys), y1(ys);
  double sum = 0.0;
  long n = 0;
  for (int i = 0; i < data.size(); i += 7) {
    std::copy_n(data.x.data() + static_cast<size_t>(i) * xs, xs, x.data());
    std::copy_n(data.g.data() + static_cast<size_t>(i) * gs, gs, g.data());
    net.evaluate(x.data(), g.data(), y0.data());
    for (int c = pose_at; c < xs; ++c) x[c] += pose_sigma * net.x_std[c] * static_cast<float>(rng.normal());
    for (float& v : g) v *= amplitude_scale;
    net.evaluate(x.data(), g.data(), y1.data());
    for (int c = 0; c < l.pose_size(); ++c) sum += std::abs(y1[c] - y0[c]) / net.y_std[c];
    n += l.pose_size();
  }
  return sum / n;
}

// The error of the net's predicted pose when it runs on its own for `steps`
// frames from a data frame, fed its own pose (as at run time) with the data's
// trajectory and phases: mean |y - data| / std over the pose values.
double rollout_error(const MannNet& net, const MannDataset& data, int steps) {
  const MannLayout& l = net.layout;
  const int xs = l.x_size(), gs = l.g_size(), ys = l.y_size(), pose_at = xs - l.pose_size();
  std::vector<float> x(xs), y(ys), pose(l.pose_size());
  double sum = 0.0;
  long n = 0;
  for (int i = 0; i + steps <= data.size(); i += 23) {
    if (data.frames[static_cast<size_t>(i + steps - 1)] != data.frames[static_cast<size_t>(i)] + steps - 1) continue;
    std::copy_n(data.x.data() + static_cast<size_t>(i) * xs + pose_at, l.pose_size(), pose.data());
    for (int k = 0; k < steps; ++k) {
      const size_t p = static_cast<size_t>(i + k);
      std::copy_n(data.x.data() + p * xs, xs, x.data());
      std::copy(pose.begin(), pose.end(), x.begin() + pose_at);
      net.evaluate(x.data(), data.g.data() + p * gs, y.data());
      for (int c = 0; c < l.pose_size(); ++c) sum += std::abs(y[c] - data.y[p * ys + c]) / net.y_std[c];
      n += l.pose_size();
      std::copy_n(y.data(), l.pose_size(), pose.data());
    }
  }
  return sum / n;
}

// Every robustness option off: the paper's teacher-forced training.
void teacher_forced(MannTrainOptions& o) {
  o.gating_phase_noise = 0.0f;
  o.gating_amplitude_noise = 0.0f;
  o.pose_noise = 0.0f;
  o.rollout_frames = 1;
}

// The training-side robustness options do what they say: a net trained with
// noise on its pose input moves less when that input is off, one trained with
// amplitude noise moves less when the amplitudes are off, and one trained on
// rollouts (fed its own predicted pose) drifts less when it runs on its own.
// (Their determinism: Mann.ResumeGivesTheSameBytes, whose options are the
// defaults, rollouts and gating noise on.)
TEST(Mann, NoiseAndRolloutsMakeTheNetRobustToItsOwnFeedback) {
  const MotionDatabase& db = phased();
  const MannDataset data = build_mann_dataset(db);
  auto train = [&](const std::string& name, void (*set)(MannTrainOptions&)) {
    MannTrainOptions o = small_options(3);
    set(o);
    const std::string dir = temp_dir(name);
    train_mann(db, o, dir, false);
    const MannNet net = read_mann(dir + "/mann.bin");
    std::filesystem::remove_all(dir);
    return net;
  };
  const MannNet plain = train("plain", teacher_forced);
  const MannNet pose = train("pose", [](MannTrainOptions& o) {
    teacher_forced(o);
    o.pose_noise = 1.0f;
  });
  const MannNet gating = train("gating", [](MannTrainOptions& o) {
    teacher_forced(o);
    o.gating_amplitude_noise = 0.5f;
    o.gating_phase_noise = 0.05f;
  });
  const double plain_pose = sensitivity(plain, data, 0.5f, 1.0f), noisy_pose = sensitivity(pose, data, 0.5f, 1.0f);
  const double plain_amp = sensitivity(plain, data, 0.0f, 0.5f), noisy_amp = sensitivity(gating, data, 0.0f, 0.5f);
  RecordProperty("pose_sensitivity_plain", std::to_string(plain_pose));
  RecordProperty("pose_sensitivity_pose_noise", std::to_string(noisy_pose));
  RecordProperty("amplitude_sensitivity_plain", std::to_string(plain_amp));
  RecordProperty("amplitude_sensitivity_gating_noise", std::to_string(noisy_amp));
  EXPECT_LT(noisy_pose, 0.8 * plain_pose);  // measured 0.59 of plain
  EXPECT_LT(noisy_amp, 0.8 * plain_amp);  // measured 0.67

  // At the same number of updates as the teacher-forced net (an epoch of
  // rollouts of 3 is a third of the iterations: MannTrainOptions), so each
  // update sees 3 frames; at the same number of predictions (3 epochs) the
  // rollout net drifted more here (0.30 against 0.24: a third of the updates).
  auto rolled = [](MannTrainOptions& o) {
    teacher_forced(o);
    o.rollout_frames = 3;
    o.schedule.epochs *= 3;
    o.schedule.restart_epochs *= 3;
  };
  const MannNet rollout = train("rollout", rolled);
  EXPECT_FALSE(rollout.weights[0][0] == plain.weights[0][0]);
  const double plain_drift = rollout_error(plain, data, 30), rollout_drift = rollout_error(rollout, data, 30);
  RecordProperty("pose_error_30_frames_plain", std::to_string(plain_drift));
  RecordProperty("pose_error_30_frames_rollout", std::to_string(rollout_drift));
  EXPECT_LT(rollout_drift, 0.9 * plain_drift);  // measured 0.80 of plain
}

TEST(MannTrainOptions, RobustnessKeysParseAndOnlyASetOneEntersTheSignature) {
  MannTrainOptions base;
  teacher_forced(base);
  const YamlMap m = YamlMap::load_string("gating_phase_noise: 0.05\ngating_amplitude_noise: 0.3\npose_noise: 0.2\nrollout_frames: 4\n", "t.yaml");
  const MannTrainOptions o = MannTrainOptions::from_yaml(m, base);
  EXPECT_FLOAT_EQ(o.gating_phase_noise, 0.05f);
  EXPECT_FLOAT_EQ(o.gating_amplitude_noise, 0.3f);
  EXPECT_FLOAT_EQ(o.pose_noise, 0.2f);
  EXPECT_EQ(o.rollout_frames, 4);
  EXPECT_NE(o.signature(), base.signature());
  // Off, the signature is the one runs before these options had (a cached
  // teacher-forced net stays current).
  EXPECT_EQ(base.signature().find("noise"), std::string::npos);
  EXPECT_EQ(base.signature().find("rollout"), std::string::npos);
  for (const char* bad : {"pose_noise: -1\n", "gating_phase_noise: 0.7\n", "rollout_frames: 0\n"}) {
    try {
      MannTrainOptions::from_yaml(YamlMap::load_string(bad, "bad.yaml"), base);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const Error& e) {
      const std::string key = std::string(bad).substr(0, std::string(bad).find(':'));
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
    }
  }
}

// The auxiliary loss weights of docs/TRAINING.md: 0.1 on foot skating and
// 0.001 on bone length, by default, in the paper preset, and in effect. The
// first loss-log row (step 1: the first batch, before any update) of a run
// with both weights at 1 holds the unweighted terms; the defaults' row holds
// exactly 0.1 and 0.001 of them, and the same L1 term.
TEST(Mann, FootSkatingAndBoneLengthLossWeightsAre01And0001) {
  const MannTrainOptions defaults;
  EXPECT_FLOAT_EQ(defaults.foot_skating_weight, 0.1f);
  EXPECT_FLOAT_EQ(defaults.bone_length_weight, 0.001f);
  const YamlMap paper = YamlMap::load_file(std::string(TRAJAUG_SOURCE_DIR) + "/configs/paper.yaml");
  const MannTrainOptions preset = MannTrainOptions::from_yaml(paper.map("mann"), MannTrainOptions{});
  EXPECT_FLOAT_EQ(preset.foot_skating_weight, 0.1f);
  EXPECT_FLOAT_EQ(preset.bone_length_weight, 0.001f);

  const MotionDatabase& db = phased();
  // step, lr, loss, l1, foot_skating, bone_length of the first row.
  auto first_row = [&](float fs_weight, float bl_weight, const std::string& name) {
    MannTrainOptions o = small_options(1);
    o.schedule.iterations = 1;
    o.schedule.log_every = 1;
    o.foot_skating_weight = fs_weight;
    o.bone_length_weight = bl_weight;
    const std::string dir = temp_dir(name);
    train_mann(db, o, dir, false);
    const std::string csv = read_text_file(dir + "/mann_loss.csv", 1 << 20);
    std::filesystem::remove_all(dir);
    EXPECT_EQ(csv.rfind("step,lr,loss,l1,foot_skating,bone_length\n", 0), 0u) << csv;
    std::vector<double> row;
    std::stringstream line(csv.substr(csv.find('\n') + 1));
    for (std::string cell; row.size() < 6 && std::getline(line, cell, ',');) row.push_back(std::stod(cell));
    return row;
  };
  const std::vector<double> weighted = first_row(defaults.foot_skating_weight, defaults.bone_length_weight, "w_default");
  const std::vector<double> unit = first_row(1.0f, 1.0f, "w_unit");
  ASSERT_EQ(weighted.size(), 6u);
  ASSERT_EQ(unit.size(), 6u);
  RecordProperty("unweighted_foot_skating", std::to_string(unit[4]));
  RecordProperty("unweighted_bone_length", std::to_string(unit[5]));
  ASSERT_GT(unit[4], 0.0);  // the batch has planted contacts that move in the prediction
  ASSERT_GT(unit[5], 0.0);
  EXPECT_NEAR(weighted[3], unit[3], 1e-6 * unit[3]);  // the same batch, the same L1
  EXPECT_NEAR(weighted[4], 0.1 * unit[4], 1e-5 * unit[4]);
  EXPECT_NEAR(weighted[5], 0.001 * unit[5], 1e-5 * unit[5]);
  EXPECT_NEAR(weighted[2], weighted[3] + weighted[4] + weighted[5], 1e-5 * weighted[2]);  // the loss is their sum
}

TEST(Mann, ResumeGivesTheSameBytes) {
  const MotionDatabase& db = phased();
  const std::string a = temp_dir("ra"), b = temp_dir("rb");
  train_mann(db, small_options(2), a, false);
  train_mann(db, small_options(1), b, false);
  train_mann(db, small_options(2), b, true);
  EXPECT_TRUE(read_binary_file(a + "/mann.bin", int64_t{1} << 30) == read_binary_file(b + "/mann.bin", int64_t{1} << 30));
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
}

// The learning-curve snapshot after half of a 2-epoch run is the net of a
// 1-epoch run (the schedule's restart period does not depend on the run's
// length here); an epoch is as many predictions as pairs, so with rollouts of
// K frames it is pairs / (batch K) iterations.
TEST(Mann, TheHalfBudgetSnapshotIsTheNetAfterHalfTheUpdates) {
  const MotionDatabase& db = phased();
  const std::string a = temp_dir("sa"), b = temp_dir("sb");
  MannTrainOptions two = small_options(2);
  two.snapshot_fractions = {0.5};
  const MannTrainReport r = train_mann(db, two, a, false);
  train_mann(db, small_options(1), b, false);
  ASSERT_TRUE(std::filesystem::exists(a + "/" + snapshot_dir(0.5) + "/mann.bin"));
  EXPECT_EQ(snapshot_dir(0.5), "p50");
  EXPECT_EQ(snapshot_dir(0.25), "p25");
  const auto bytes = [](const std::string& f) { return read_binary_file(f, int64_t{1} << 30); };
  EXPECT_TRUE(bytes(a + "/p50/mann.bin") == bytes(b + "/mann.bin"));
  EXPECT_FALSE(bytes(a + "/p50/mann.bin") == bytes(a + "/mann.bin"));
  const int K = two.rollout_frames;
  ASSERT_GT(K, 1);
  EXPECT_EQ(r.total_iterations, 2 * (r.pairs / (two.schedule.batch_size * K)));
  EXPECT_DOUBLE_EQ(r.epochs, 2.0);
  MannTrainOptions bad = small_options(1);
  bad.snapshot_fractions = {1.0};
  EXPECT_THROW(bad.validate(), Error);
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
}

}  // namespace
}  // namespace trajaug
