#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "motion/error.h"
#include "motion/random.h"
#include "motion/yaml_config.h"
#include "train/checkpoint.h"
#include "train/lmm_trainer.h"
#include "train/optimizer.h"

namespace trajaug {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("trajaug_train_" + std::to_string(::getpid()) + "_" + name)).string();
}

// A textbook AdamW/RAdam step in double, written from the papers' equations:
// the oracle for the fused float loop.
struct Reference {
  double m = 0, v = 0, vmax = 0;
  int t = 0;
  double step(double p, double g, double lr, const OptimizerOptions& o) {
    ++t;
    p *= 1.0 - lr * o.weight_decay;
    m = o.beta1 * m + (1 - o.beta1) * g;
    v = o.beta2 * v + (1 - o.beta2) * g * g;
    const double mhat = m / (1 - std::pow(o.beta1, t));
    if (o.kind == OptimizerKind::kAdamW) {
      vmax = std::max(vmax, v);
      const double vv = o.amsgrad ? vmax : v;
      return p - lr * mhat / (std::sqrt(vv / (1 - std::pow(o.beta2, t))) + o.eps);
    }
    const double rinf = 2 / (1 - o.beta2) - 1;
    const double rt = rinf - 2 * t * std::pow(o.beta2, t) / (1 - std::pow(o.beta2, t));
    if (rt <= 5) return p - lr * mhat;
    const double r = std::sqrt((rt - 4) * (rt - 2) * rinf / ((rinf - 4) * (rinf - 2) * rt));
    const double vhat = std::sqrt(v) / std::sqrt(1 - std::pow(o.beta2, t));
    // torch adds eps to sqrt(v) before the bias correction: eps / sqrt(bc2) here.
    return p - lr * mhat * r / (vhat + o.eps / std::sqrt(1 - std::pow(o.beta2, t)));
  }
};

void check_against_reference(OptimizerOptions o) {
  const size_t n = 7;
  FusedOptimizer opt(o, n);
  std::vector<float> p(n), g(n);
  std::vector<double> pd(n);
  std::vector<Reference> ref(n);
  Random rng(5);
  for (size_t i = 0; i < n; ++i) pd[i] = p[i] = static_cast<float>(rng.uniform(-1, 1));
  for (int s = 0; s < 40; ++s) {
    for (size_t i = 0; i < n; ++i) g[i] = static_cast<float>(rng.normal() * (i + 1) * 0.1);
    const std::vector<float> used = g;
    opt.step(p.data(), g.data(), 1e-2f);
    for (size_t i = 0; i < n; ++i) pd[i] = ref[i].step(pd[i], used[i], 1e-2, o);
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(g[i], 0.0f) << "the step consumes the gradient";
  }
  for (size_t i = 0; i < n; ++i) EXPECT_NEAR(p[i], pd[i], 1e-5) << optimizer_kind_name(o.kind) << " parameter " << i;
  EXPECT_EQ(opt.state().step, 40);
}

TEST(FusedOptimizer, AdamWAmsgradMatchesTheEquations) {
  OptimizerOptions o;
  o.kind = OptimizerKind::kAdamW;
  o.amsgrad = true;
  check_against_reference(o);
}

TEST(FusedOptimizer, AdamWWithoutAmsgradMatchesTheEquations) {
  OptimizerOptions o;
  o.kind = OptimizerKind::kAdamW;
  o.amsgrad = false;
  o.weight_decay = 0.0f;
  check_against_reference(o);
}

TEST(FusedOptimizer, RAdamMatchesTheEquationsThroughTheRectificationSwitch) {
  // beta2 0.999: rho_t passes 5 at step 6, so 40 steps cover both branches.
  OptimizerOptions o;
  o.kind = OptimizerKind::kRAdam;
  check_against_reference(o);
}

TEST(FusedOptimizer, RAdamFirstStepIsMomentumSgd) {
  OptimizerOptions o;
  o.kind = OptimizerKind::kRAdam;
  o.weight_decay = 0.0f;
  FusedOptimizer opt(o, 1);
  float p = 1.0f;
  float g = 0.5f;
  opt.step(&p, &g, 0.1f);
  EXPECT_FLOAT_EQ(p, 1.0f - 0.1f * 0.5f);  // bias-corrected m = g
}

TEST(FusedOptimizer, StateSizesAreChecked) {
  OptimizerOptions o;
  o.kind = OptimizerKind::kAdamW;
  FusedOptimizer opt(o, 3);
  OptimizerState s = opt.state();
  s.vmax.clear();
  EXPECT_THROW(opt.set_state(s), Error);
  s = opt.state();
  s.m.push_back(0.0f);
  EXPECT_THROW(opt.set_state(s), Error);
  EXPECT_NO_THROW(opt.set_state(opt.state()));
}

TEST(StepDecaySchedule, DecaysEveryInterval) {
  StepDecaySchedule s;
  EXPECT_FLOAT_EQ(s.at(0), 1e-3f);
  EXPECT_FLOAT_EQ(s.at(999), 1e-3f);
  EXPECT_FLOAT_EQ(s.at(1000), 0.99e-3f);
  EXPECT_NEAR(s.at(500000) / (1e-3 * std::pow(0.99, 500)), 1.0, 1e-5);  // float lr and gamma
}

TEST(Random, StateRoundTripsAndContinuesTheSameStream) {
  Random a(42);
  for (int i = 0; i < 100; ++i) a.uniform();
  Random b(7);
  ASSERT_TRUE(b.set_state(a.state()));
  for (int i = 0; i < 100; ++i) ASSERT_EQ(a.uniform(), b.uniform());
  EXPECT_FALSE(b.set_state("not a state"));
}

TEST(Random, NormalHasUnitMoments) {
  Random r(3);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
}

Checkpoint sample_checkpoint() {
  Checkpoint c;
  c.network = "stepper";
  c.signature = "net=stepper lr=0x1p-10";
  c.step = 1234;
  Random r(1);
  r.uniform();
  c.rng_state = r.state();
  c.parameters = {1.0f, -2.0f, 3.5f};
  c.optimizer = OptimizerKind::kAdamW;
  c.optimizer_state.step = 1234;
  c.optimizer_state.m = {0.1f, 0.2f, 0.3f};
  c.optimizer_state.v = {0.01f, 0.02f, 0.03f};
  c.optimizer_state.vmax = {0.02f, 0.02f, 0.04f};
  c.buffers = {{"stepper", {0.0f, 1.0f}}};
  c.log_columns = {"step", "lr", "loss"};
  c.log = {100.0f, 1e-3f, 2.5f, 200.0f, 1e-3f, 1.5f};
  return c;
}

TEST(Checkpoint, RoundTripsEveryField) {
  const std::string path = temp_path("a.ckpt");
  const Checkpoint c = sample_checkpoint();
  save_checkpoint(path, c);
  const Checkpoint d = load_checkpoint(path);
  EXPECT_EQ(d.network, c.network);
  EXPECT_EQ(d.signature, c.signature);
  EXPECT_EQ(d.step, c.step);
  EXPECT_EQ(d.rng_state, c.rng_state);
  EXPECT_EQ(d.parameters, c.parameters);
  EXPECT_EQ(d.optimizer, c.optimizer);
  EXPECT_EQ(d.optimizer_state.step, c.optimizer_state.step);
  EXPECT_EQ(d.optimizer_state.m, c.optimizer_state.m);
  EXPECT_EQ(d.optimizer_state.v, c.optimizer_state.v);
  EXPECT_EQ(d.optimizer_state.vmax, c.optimizer_state.vmax);
  ASSERT_EQ(d.buffers.size(), 1u);
  EXPECT_EQ(d.buffers[0].name, "stepper");
  EXPECT_EQ(d.buffers[0].values, c.buffers[0].values);
  EXPECT_EQ(d.log_columns, c.log_columns);
  EXPECT_EQ(d.log, c.log);
  std::filesystem::remove(path);
}

TEST(Checkpoint, RefusesCorruptTruncatedAndForeignFiles) {
  const std::string path = temp_path("b.ckpt");
  save_checkpoint(path, sample_checkpoint());
  std::vector<char> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto write = [&](const std::vector<char>& b) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(b.data(), static_cast<std::streamsize>(b.size()));
  };
  auto message = [&] {
    try {
      load_checkpoint(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  std::vector<char> flipped = bytes;
  flipped[40] ^= 0x10;
  write(flipped);
  EXPECT_NE(message().find("CRC"), std::string::npos) << message();
  write(std::vector<char>(bytes.begin(), bytes.end() - 9));
  EXPECT_NE(message().find("truncated"), std::string::npos) << message();
  std::vector<char> other = bytes;
  other[0] = 'X';
  write(other);
  EXPECT_NE(message().find("magic"), std::string::npos) << message();
  std::vector<char> version = bytes;
  version[4] = 9;
  write(version);
  EXPECT_NE(message().find("version 9"), std::string::npos) << message();
  std::filesystem::remove(path);
  EXPECT_NE(message().find(path), std::string::npos);  // a missing file is named
}

TEST(LmmTrainOptions, PresetsGiveTheDocumentedLayerCounts) {
  const LmmArchitecture p = LmmArchitecture::preset("paper");
  EXPECT_EQ(p.compressor.size(), 5u);
  EXPECT_EQ(p.decompressor.size(), 3u);
  EXPECT_EQ(p.stepper.size(), 4u);
  EXPECT_EQ(p.projector.size(), 6u);
  EXPECT_EQ(p.decompressor[0], 512);
  // The shipped reference nets, and the compressor of the script that trained
  // them (orangeduck/Motion-Matching train_decompressor.py: 3 hidden layers).
  const LmmArchitecture h = LmmArchitecture::preset("holden");
  EXPECT_EQ(h.compressor.size(), 3u);
  EXPECT_EQ(h.decompressor.size(), 1u);
  EXPECT_EQ(h.stepper.size(), 2u);
  EXPECT_EQ(h.projector.size(), 4u);
  EXPECT_EQ(h.latent, 32);
  EXPECT_THROW(LmmArchitecture::preset("huge"), Error);
  const LmmSizes s;  // the reference's 23 bones, 27 features, 32 latent
  EXPECT_EQ(s.decompressor_outputs(), 338);
  EXPECT_EQ(s.state(), 59);
}

TEST(LmmTrainOptions, ParsesAConfigAndRefusesUnknownKeys) {
  const LmmTrainOptions o = LmmTrainOptions::from_yaml(
      YamlMap::load_string("preset: holden\nwidth: 64\noptimizer: adamw\niterations: {decompressor: 10, stepper: 20}\n"
                           "layers: {stepper: 3}\n",
                           "t.yaml"),
      LmmTrainOptions{});
  EXPECT_EQ(o.architecture.decompressor, std::vector<int>({64}));
  EXPECT_EQ(o.architecture.stepper, std::vector<int>({64, 64, 64}));
  EXPECT_EQ(o.optimizer.kind, OptimizerKind::kAdamW);
  EXPECT_EQ(o.iterations[0], 10);
  EXPECT_EQ(o.iterations[1], 20);
  EXPECT_EQ(o.iterations[2], 500000);
  EXPECT_THROW(LmmTrainOptions::from_yaml(YamlMap::load_string("iteration: 5\n", "t.yaml"), {}), Error);
  EXPECT_THROW(LmmTrainOptions::from_yaml(YamlMap::load_string("optimizer: sgd\n", "t.yaml"), {}), Error);
  EXPECT_THROW(LmmTrainOptions::from_yaml(YamlMap::load_string("preset: big\n", "t.yaml"), {}), Error);
  EXPECT_THROW(LmmTrainOptions::from_yaml(YamlMap::load_string("batch_size: 0\n", "t.yaml"), {}), Error);
}

TEST(LmmTrainOptions, SignatureIgnoresIterationsButNotTheOptimizer) {
  LmmTrainOptions a, b;
  b.iterations[1] = 7;
  b.checkpoint_every = 3;
  EXPECT_EQ(a.signature(LmmNetwork::kStepper), b.signature(LmmNetwork::kStepper));
  b.schedule.lr = 2e-3f;
  EXPECT_NE(a.signature(LmmNetwork::kStepper), b.signature(LmmNetwork::kStepper));
}

}  // namespace
}  // namespace trajaug
