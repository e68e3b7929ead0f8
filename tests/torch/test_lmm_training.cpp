#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "augment/recorded_control.h"
#include "models/lmm_controller.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "motion/synth/synth_capture.h"
#include "train/checkpoint.h"
#include "train/lmm_trainer.h"
#include "train/optimizer.h"
#include "train/torch/flat_parameters.h"
#include "train/torch/nearest.h"
#include "augment/features.h"
#include "motion/random.h"

namespace trajaug {
namespace {

const std::string kRef = std::string(TRAJAUG_SHARED_DIR) + "/reference/holden-lmm";

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("trajaug_lmm_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

std::vector<uint8_t> bytes_of(const std::string& path) { return read_binary_file(path, int64_t{1} << 30); }

// One small procedural capture (about 7 200 frames at 60 Hz with mirroring),
// built once for the whole suite.
const MotionDatabase& source() {
  static const MotionDatabase db = [] {
    Progress::set_enabled(false);
    SynthOptions s;
    s.minutes = 1.0;
    s.standing_take_s = 8.0;
    ImportOptions i;
    i.mirror = true;
    return capture_database(generate_capture(s), i);
  }();
  return db;
}

// Narrow nets and few iterations: shapes and mechanics, in seconds.
LmmTrainOptions small_options(int64_t iterations) {
  LmmTrainOptions o;
  o.preset = "holden";
  o.architecture = LmmArchitecture::preset("holden", 64);
  for (int64_t& n : o.iterations) n = iterations;
  o.log_every = 10;
  o.checkpoint_every = 1000;
  return o;
}

TEST(FlatParameters, ParametersAliasTheBufferAndGradientsAccumulateIntoIt) {
  torch::manual_seed(0);
  torch::nn::Linear lin(3, 2);
  const torch::Tensor w0 = lin->weight.detach().clone();
  FlatParameters flat(lin->parameters());
  ASSERT_EQ(flat.size(), 8u);
  EXPECT_TRUE(torch::equal(lin->weight.detach(), w0));  // values copied in
  const torch::Tensor x = torch::randn({4, 3});
  lin->forward(x).square().sum().backward();
  // The flat gradient holds what autograd computed, weight then bias.
  const torch::Tensor gw = (2 * (torch::matmul(x, w0.t()) + lin->bias.detach())).t().matmul(x);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(flat.grads()[i], gw.flatten()[i].item<float>(), 1e-5) << i;
  flat.values()[0] = 42.0f;
  EXPECT_EQ(lin->weight[0][0].item<float>(), 42.0f);
  flat.zero_grad();
  EXPECT_EQ(lin->weight.grad().abs().sum().item<float>(), 0.0f);
}

TEST(FusedOptimizer, AdamWAmsgradMatchesLibTorchAdamW) {
  torch::manual_seed(1);
  torch::nn::Sequential a(torch::nn::Linear(5, 16), torch::nn::ReLU(), torch::nn::Linear(16, 3));
  torch::nn::Sequential b(torch::nn::Linear(5, 16), torch::nn::ReLU(), torch::nn::Linear(16, 3));
  {
    torch::NoGradGuard g;
    for (size_t i = 0; i < a->parameters().size(); ++i) b->parameters()[i].copy_(a->parameters()[i]);
  }
  torch::optim::AdamW ref(a->parameters(), torch::optim::AdamWOptions(1e-2).weight_decay(0.001).amsgrad(true));
  OptimizerOptions o;
  o.kind = OptimizerKind::kAdamW;
  FlatParameters flat(b->parameters());
  FusedOptimizer ours(o, flat.size());
  for (int s = 0; s < 30; ++s) {
    const torch::Tensor x = torch::randn({8, 5}), y = torch::randn({8, 3});
    ref.zero_grad();
    (a->forward(x) - y).square().mean().backward();
    ref.step();
    flat.zero_grad();
    (b->forward(x) - y).square().mean().backward();
    ours.step(flat.values(), flat.grads(), 1e-2f);
  }
  for (size_t i = 0; i < a->parameters().size(); ++i) {
    const float diff = (a->parameters()[i] - b->parameters()[i]).abs().max().item<float>();
    EXPECT_LT(diff, 1e-5f) << "parameter tensor " << i;
  }
}

TEST(LmmTraining, TrainsAllThreeAndTheControllerRunsOnTheRetrainedNets) {
  const std::string dir = temp_dir("all");
  LmmTrainOptions o = small_options(300);
  const auto reports = train_lmm(source(), o, dir, {}, false);
  ASSERT_EQ(reports.size(), 3u);
  for (const LmmTrainReport& r : reports) {
    EXPECT_EQ(r.iterations, 300);
    // The loss falls by a clear margin in 300 iterations.
    EXPECT_LT(r.final_loss, 0.6 * r.first_loss) << lmm_network_name(r.network);
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + lmm_network_name(r.network) + "_loss.csv"));
  }
  // The folder has the reference layout: our runtime loads it...
  const LmmNets nets = load_lmm_nets(dir);
  EXPECT_EQ(nets.bones, source().num_bones);
  EXPECT_EQ(nets.features, 27);
  EXPECT_EQ(nets.latent, 32);
  EXPECT_EQ(read_holden_latent(dir + "/latent.bin").frames, source().num_frames);
  EXPECT_EQ(read_holden_features(dir + "/features.bin").frames, source().num_frames);
  // ... and drives the character along the recorded human steering.
  LmmController lmm(nets, source().skeleton.parents, LmmOptions{});
  const ControlTrajectory c = load_recorded_control(kRef + "/simulation_walk.bin");
  float worst_len = 0.0f;
  for (int k = 0; k < c.num_frames(); ++k) {
    const Pose& p = lmm.step(c.inputs[k]);
    for (int b = 0; b < p.num_bones(); ++b) {
      ASSERT_TRUE(p.positions[b].allFinite() && p.rotations[b].coeffs().allFinite()) << "frame " << k << " bone " << b;
    }
    for (int b = 2; b < p.num_bones(); ++b) {
      const float len = source().skeleton.offsets[b].norm();
      if (len > 1e-3f) worst_len = std::max(worst_len, std::abs(p.positions[b].norm() - len) / len);
    }
  }
  EXPECT_LT(worst_len, 0.02f);
  RecordProperty("transitions", lmm.transitions());
  RecordProperty("recoveries", lmm.recoveries());
  std::filesystem::remove_all(dir);
}

TEST(LmmTraining, ResumeGivesTheSameBytesAsAStraightRun) {
  // Per network, in training order: 40 straight steps against 20, then a
  // resume to 40 (the stepper and projector train on the decompressor's
  // latent, identical in both folders by then).
  const std::string straight = temp_dir("straight"), split = temp_dir("split");
  for (LmmNetwork n : {LmmNetwork::kDecompressor, LmmNetwork::kStepper, LmmNetwork::kProjector}) {
    train_lmm(source(), small_options(40), straight, {n}, false);
    train_lmm(source(), small_options(20), split, {n}, false);
    train_lmm(source(), small_options(40), split, {n}, true);
    const std::string name = lmm_network_name(n);
    EXPECT_TRUE(bytes_of(straight + "/" + name + ".bin") == bytes_of(split + "/" + name + ".bin")) << name;
    const Checkpoint a = load_checkpoint(straight + "/" + name + ".ckpt"), b = load_checkpoint(split + "/" + name + ".ckpt");
    EXPECT_EQ(a.step, 40);
    EXPECT_EQ(b.step, 40);
    EXPECT_TRUE(a.parameters == b.parameters) << name;
    EXPECT_TRUE(a.optimizer_state.m == b.optimizer_state.m && a.optimizer_state.v == b.optimizer_state.v) << name;
    EXPECT_EQ(a.rng_state, b.rng_state) << name;
  }
  EXPECT_TRUE(bytes_of(straight + "/latent.bin") == bytes_of(split + "/latent.bin"));
  std::filesystem::remove_all(straight);
  std::filesystem::remove_all(split);
}

TEST(LmmTraining, ResumeRefusesACheckpointOfOtherSettings) {
  const std::string dir = temp_dir("refuse");
  train_lmm(source(), small_options(5), dir, {LmmNetwork::kDecompressor}, false);
  LmmTrainOptions o = small_options(10);
  o.schedule.lr = 5e-4f;
  try {
    train_lmm(source(), o, dir, {LmmNetwork::kDecompressor}, true);
    FAIL() << "resumed under another learning rate";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("other settings"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(LmmTraining, ANonFiniteLossStopsWithTheStepAndTermAndKeepsTheLastCheckpoint) {
  const std::string dir = temp_dir("nan");
  LmmTrainOptions o = small_options(200);
  o.schedule.lr = 1e9f;  // diverges within a few steps
  o.checkpoint_every = 1;
  try {
    train_lmm(source(), o, dir, {LmmNetwork::kDecompressor}, false);
    FAIL() << "a diverging run did not stop";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("lmm decompressor: step "), std::string::npos) << m;
    EXPECT_NE(m.find("loss term '"), std::string::npos) << m;
    EXPECT_NE(m.find("last good checkpoint"), std::string::npos) << m;
  }
  // The checkpoint on disk is the last finite state (the loader refuses
  // non-finite parameters).
  const Checkpoint c = load_checkpoint(dir + "/decompressor.ckpt");
  EXPECT_GE(c.step, 1);
  EXPECT_LT(c.step, 200);
  std::filesystem::remove_all(dir);
}

TEST(LmmTraining, TheStepperNeedsTheDecompressorsLatent) {
  const std::string dir = temp_dir("order");
  try {
    train_lmm(source(), small_options(5), dir, {LmmNetwork::kStepper}, false);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("latent.bin"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

TEST(BatchNearest, AgreesWithTheKdTreeOnNoisyQueries) {
  const FeatureMatrix f = build_features(source(), FeatureSchema::defaults());
  std::vector<uint32_t> all(static_cast<size_t>(f.frames));
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<uint32_t>(i);
  const FeatureIndex index(f, all);
  const BatchNearest batch(index);
  Random rng(11);
  const int n = 500;
  std::vector<float> q(static_cast<size_t>(n) * f.dims);
  for (int i = 0; i < n; ++i) {
    const float* x = f.row(rng.index(f.frames));
    const float sigma = static_cast<float>(rng.uniform()) * 2.0f;  // near and far queries
    for (int c = 0; c < f.dims; ++c) q[static_cast<size_t>(i) * f.dims + c] = x[c] + sigma * static_cast<float>(rng.normal());
  }
  std::vector<SearchResult> got;
  batch.search(q.data(), n, got);
  for (int i = 0; i < n; ++i) {
    const SearchResult kd = index.search(q.data() + static_cast<size_t>(i) * f.dims);
    EXPECT_EQ(got[i].cost, kd.cost) << "query " << i;  // exact: the same float cost
    if (got[i].frame != kd.frame) {
      EXPECT_EQ(index.cost(q.data() + static_cast<size_t>(i) * f.dims, got[i].frame), kd.cost);  // a tie
    }
  }
}

}  // namespace
}  // namespace trajaug
