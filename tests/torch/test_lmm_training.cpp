#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <unistd.h>

#include "control/recorded_control.h"
#include "models/lmm_controller.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "motion/synth/synth_capture.h"
#include "models/nnet.h"
#include "train/checkpoint.h"
#include "train/column_stats.h"
#include "train/lmm_trainer.h"
#include "train/optimizer.h"
#include "train/torch/flat_parameters.h"
#include "control/features.h"
#include "motion/random.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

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
    return test_fixture::procedural_database(1.0, 8.0, test_fixture::Mirror::kYes);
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

// All three networks trained once for the suite (300 iterations each): this
// test and the quality checks below read the folder, removed at exit.
struct TrainedLmm {
  std::string dir = temp_dir("trained");
  std::vector<LmmTrainReport> reports = train_lmm(source(), small_options(300), dir, {}, false);
  ~TrainedLmm() { std::filesystem::remove_all(dir); }
};
const TrainedLmm& trained() {
  static const TrainedLmm t;
  return t;
}

TEST(LmmTraining, TrainsAllThreeAndTheControllerRunsOnTheRetrainedNets) {
  const std::string& dir = trained().dir;
  const std::vector<LmmTrainReport>& reports = trained().reports;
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
  const ControlTrajectory c = load_recorded_control(test_fixture::recording("simulation_walk.bin"));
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

// ---- what the trained networks do, and each loss term by hand (issue 12)

namespace trajaug {
namespace {

// One net evaluation on the flat runtime (models/nnet.h).
std::vector<float> eval_net(const FlatNet& net, const std::vector<float>& in) {
  std::vector<float> out(net.outputs());
  std::vector<Eigen::VectorXf> scratch;
  net.evaluate(in.data(), out.data(), scratch);
  return out;
}

std::vector<float> row_of(const std::vector<float>& values, int dims, int frame) {
  return std::vector<float>(values.begin() + static_cast<size_t>(frame) * dims,
                            values.begin() + static_cast<size_t>(frame + 1) * dims);
}

// [features, latent] of a frame: the stepper's state and the decompressor's input.
std::vector<float> state_of(const HoldenFeatures& x, const HoldenLatent& z, int frame) {
  std::vector<float> s = row_of(x.values, x.dims, frame);
  const std::vector<float> l = row_of(z.values, z.dims, frame);
  s.insert(s.end(), l.begin(), l.end());
  return s;
}

// The pose vector of docs/TRAINING.md (the decompressor's output), for nb =
// bones - 1: local positions [3 nb], local rotations as the first two columns
// of the matrix [6 nb, row-major 3x2], local velocities [3 nb], angular
// velocities [3 nb], root velocity [3] and angular velocity [3] in the
// simulation bone's frame, two contacts.
struct PoseVector {
  std::vector<Vec3> lpos, lvel, lang;
  std::vector<Mat3> ltxy;  // columns 0 and 1 used (column 2 zero)
  Vec3 rvel = Vec3::Zero(), rang = Vec3::Zero();
  float con[2] = {0.0f, 0.0f};
};

PoseVector decode_pose(const std::vector<float>& v, int nb) {
  PoseVector p;
  for (int b = 0; b < nb; ++b) {
    p.lpos.push_back(Vec3(v[3 * b], v[3 * b + 1], v[3 * b + 2]));
    Mat3 t = Mat3::Zero();
    for (int k = 0; k < 3; ++k) {
      for (int m = 0; m < 2; ++m) t(k, m) = v[3 * nb + 6 * b + 2 * k + m];
    }
    p.ltxy.push_back(t);
    p.lvel.push_back(Vec3(v[9 * nb + 3 * b], v[9 * nb + 3 * b + 1], v[9 * nb + 3 * b + 2]));
    p.lang.push_back(Vec3(v[12 * nb + 3 * b], v[12 * nb + 3 * b + 1], v[12 * nb + 3 * b + 2]));
  }
  p.rvel = Vec3(v[15 * nb], v[15 * nb + 1], v[15 * nb + 2]);
  p.rang = Vec3(v[15 * nb + 3], v[15 * nb + 4], v[15 * nb + 5]);
  p.con[0] = v[15 * nb + 6];
  p.con[1] = v[15 * nb + 7];
  return p;
}

// A database frame as that pose (its rotations exact 3x3 in ltxy).
PoseVector pose_of_frame(const MotionDatabase& db, int f) {
  PoseVector p;
  const Quat q0 = db.bone_rotations[db.index(f, 0)];
  for (int j = 1; j < db.num_bones; ++j) {
    const size_t i = db.index(f, j);
    p.lpos.push_back(db.bone_positions[i]);
    p.ltxy.push_back(db.bone_rotations[i].toRotationMatrix());
    p.lvel.push_back(db.bone_velocities[i]);
    p.lang.push_back(db.bone_angular_velocities[i]);
  }
  p.rvel = q0.conjugate() * db.bone_velocities[db.index(f, 0)];
  p.rang = q0.conjugate() * db.bone_angular_velocities[db.index(f, 0)];
  p.con[0] = db.contact(f, 0) ? 1.0f : 0.0f;
  p.con[1] = db.contact(f, 1) ? 1.0f : 0.0f;
  return p;
}

// Gram-Schmidt of the two columns: c0 = a/|a|, c2 = a x b/|a x b|, c1 = c2 x c0.
Mat3 rotation_of_txy(const Mat3& t) {
  const Vec3 a = t.col(0), b = t.col(1);
  const Vec3 c0 = a.normalized(), c2 = a.cross(b).normalized();
  Mat3 r;
  r.col(0) = c0;
  r.col(1) = c2.cross(c0).normalized();
  r.col(2) = c2;
  return r;
}

// Character space (the simulation bone's frame) by forward kinematics, the
// root motion given: R_j = R_p L_j, P_j = R_p l_j + P_p,
// V_j = V_p + R_p v_j + A_p x (R_p l_j), A_j = R_p a_j + A_p, bones 1.. out.
struct Character {
  std::vector<Mat3> xfm;
  std::vector<Vec3> pos, vel, ang;
};

Character character_of(const std::vector<Mat3>& lrot, const PoseVector& p, const Vec3& rvel, const Vec3& rang,
                       const std::vector<int>& parents) {
  const int J = static_cast<int>(parents.size());
  std::vector<Mat3> R(J);
  std::vector<Vec3> P(J), V(J), A(J);
  R[0] = Mat3::Identity();
  P[0] = Vec3::Zero();
  V[0] = rvel;
  A[0] = rang;
  Character c;
  for (int j = 1; j < J; ++j) {
    const int q = parents[j], b = j - 1;
    const Vec3 rp = R[q] * p.lpos[b];
    R[j] = R[q] * lrot[b];
    P[j] = rp + P[q];
    V[j] = V[q] + R[q] * p.lvel[b] + A[q].cross(rp);
    A[j] = R[q] * p.lang[b] + A[q];
    c.xfm.push_back(R[j]);
    c.pos.push_back(P[j]);
    c.vel.push_back(V[j]);
    c.ang.push_back(A[j]);
  }
  return c;
}

// Sum and count of |a - b| over elements.
struct L1 {
  double sum = 0.0;
  long n = 0;
  void add(double a, double b) {
    sum += std::abs(a - b);
    ++n;
  }
  void add(const Vec3& a, const Vec3& b) {
    for (int k = 0; k < 3; ++k) add(a[k], b[k]);
  }
  void add_columns(const Mat3& a, const Mat3& b, int cols) {
    for (int k = 0; k < 3; ++k) {
      for (int m = 0; m < cols; ++m) add(a(k, m), b(k, m));
    }
  }
  double mean() const { return n ? sum / n : 0.0; }
};

// The mean joint position error (m) in character space between two poses,
// rotations from their txy columns.
double joint_error(const PoseVector& a, const PoseVector& b, const std::vector<int>& parents) {
  auto positions = [&](const PoseVector& p) {
    std::vector<Mat3> r;
    for (const Mat3& t : p.ltxy) r.push_back(rotation_of_txy(t));
    return character_of(r, p, Vec3::Zero(), Vec3::Zero(), parents).pos;
  };
  const std::vector<Vec3> pa = positions(a), pb = positions(b);
  double e = 0.0;
  for (size_t i = 0; i < pa.size(); ++i) e += (pa[i] - pb[i]).norm();
  return e / pa.size();
}

// The trained decompressor, fed each frame's features and latent, gives back
// the frame: the mean joint error in character space is a small fraction of
// the error of its mean pose (the per-column output mean it was normalised
// with: what a net that ignores its input gives).
TEST(LmmTraining, TheDecompressorReconstructsItsTrainingFrames) {
  const std::string& dir = trained().dir;
  const MotionDatabase& db = source();
  const FlatNet dec = read_nnet(dir + "/decompressor.bin");
  const HoldenFeatures x = read_holden_features(dir + "/features.bin");
  const HoldenLatent z = read_holden_latent(dir + "/latent.bin");
  const int nb = db.num_bones - 1;
  const std::vector<float> mean(dec.output_mean.data(), dec.output_mean.data() + dec.outputs());
  const PoseVector mean_pose = decode_pose(mean, nb);
  double err = 0.0, base = 0.0;
  int n = 0;
  for (int f = 0; f < db.num_frames; f += 7) {
    const PoseVector truth = pose_of_frame(db, f);
    err += joint_error(decode_pose(eval_net(dec, state_of(x, z, f)), nb), truth, db.skeleton.parents);
    base += joint_error(mean_pose, truth, db.skeleton.parents);
    ++n;
  }
  RecordProperty("mean_joint_error_m", std::to_string(err / n));
  RecordProperty("mean_pose_joint_error_m", std::to_string(base / n));
  std::printf("decompressor: mean joint error %.4f m, the mean pose's %.4f m\n", err / n, base / n);
  // Measured after 300 iterations of the 64-wide nets: 3.6 cm, 0.34 of the mean pose's 10.8 cm.
  EXPECT_LT(err / n, 0.05);
  EXPECT_LT(err / n, 0.5 * base / n);
}

// The trained stepper, integrated from a frame's features and latent for a
// 20-frame window (as it was trained), stays closer to the data than holding
// the first frame does, for the features and for the latent.
TEST(LmmTraining, StepperRolloutsBeatHoldingTheFirstFrame) {
  const std::string& dir = trained().dir;
  const MotionDatabase& db = source();
  const FlatNet stepper = read_nnet(dir + "/stepper.bin");
  const HoldenFeatures x = read_holden_features(dir + "/features.bin");
  const HoldenLatent z = read_holden_latent(dir + "/latent.bin");
  const int W = 20, nf = x.dims;
  const float dt = 1.0f / db.fps;
  L1 roll_x, hold_x, roll_z, hold_z;
  for (const ClipRange& r : db.ranges) {
    for (int s = r.start; s + W <= r.stop; s += 41) {
      std::vector<float> S = state_of(x, z, s);
      const std::vector<float> first = S;
      for (int k = 1; k < W; ++k) {
        const std::vector<float> d = eval_net(stepper, S);
        for (size_t c = 0; c < S.size(); ++c) S[c] += dt * d[c];
        const std::vector<float> truth = state_of(x, z, s + k);
        for (size_t c = 0; c < S.size(); ++c) {
          (static_cast<int>(c) < nf ? roll_x : roll_z).add(S[c], truth[c]);
          (static_cast<int>(c) < nf ? hold_x : hold_z).add(first[c], truth[c]);
        }
      }
    }
  }
  RecordProperty("rollout_feature_l1", std::to_string(roll_x.mean()));
  RecordProperty("hold_feature_l1", std::to_string(hold_x.mean()));
  RecordProperty("rollout_latent_l1", std::to_string(roll_z.mean()));
  RecordProperty("hold_latent_l1", std::to_string(hold_z.mean()));
  std::printf("stepper: features %.4f (hold %.4f), latent %.4f (hold %.4f)\n", roll_x.mean(), hold_x.mean(),
              roll_z.mean(), hold_z.mean());
  // Measured: 0.55 (features) and 0.21 (latent) of holding.
  EXPECT_LT(roll_x.mean(), 0.7 * hold_x.mean());
  EXPECT_LT(roll_z.mean(), 0.7 * hold_z.mean());
}

// The trained projector maps a noisy query (noise as in training) near the
// database's true nearest frame (brute force): its features are closer to
// that frame's than the query is and much closer than a random frame is, and
// its latent much closer to that frame's than the mean latent.
TEST(LmmTraining, TheProjectorLandsNearTheTrueNearestFrame) {
  const std::string& dir = trained().dir;
  const FlatNet projector = read_nnet(dir + "/projector.bin");
  const HoldenFeatures x = read_holden_features(dir + "/features.bin");
  const HoldenLatent z = read_holden_latent(dir + "/latent.bin");
  const int nf = x.dims, nl = z.dims;
  std::vector<double> mean_z(nl, 0.0);
  for (int f = 0; f < z.frames; ++f) {
    for (int c = 0; c < nl; ++c) mean_z[c] += z.values[static_cast<size_t>(f) * nl + c] / z.frames;
  }
  // Queries as in training: a frame plus noise of a random size, U(0, 1) x (the column's std + 1).
  const ColumnStats xs = column_stats(x.values.data(), x.frames, nf, nf);
  Random rng(21);
  double out_x = 0.0, query_x = 0.0, out_z = 0.0, mean_zd = 0.0, other_x = 0.0;
  const int queries = 200;
  for (int i = 0; i < queries; ++i) {
    std::vector<float> q = row_of(x.values, nf, rng.index(x.frames));
    const float sigma = static_cast<float>(rng.uniform());
    for (int c = 0; c < nf; ++c) q[c] += (xs.std[c] + 1.0f) * sigma * static_cast<float>(rng.normal());
    const int other = rng.index(x.frames);
    int best = 0;
    double best_d = 1e30;
    for (int f = 0; f < x.frames; ++f) {
      double d = 0.0;
      for (int c = 0; c < nf; ++c) d += std::pow(q[c] - x.values[static_cast<size_t>(f) * nf + c], 2);
      if (d < best_d) best_d = d, best = f;
    }
    const std::vector<float> out = eval_net(projector, q);
    double dx = 0.0, dz = 0.0, dm = 0.0, dr = 0.0;
    for (int c = 0; c < nf; ++c) {
      dx += std::pow(out[c] - x.values[static_cast<size_t>(best) * nf + c], 2);
      dr += std::pow(x.values[static_cast<size_t>(other) * nf + c] - x.values[static_cast<size_t>(best) * nf + c], 2);
    }
    for (int c = 0; c < nl; ++c) {
      dz += std::pow(out[nf + c] - z.values[static_cast<size_t>(best) * nl + c], 2);
      dm += std::pow(mean_z[c] - z.values[static_cast<size_t>(best) * nl + c], 2);
    }
    out_x += std::sqrt(dx) / queries;
    query_x += std::sqrt(best_d) / queries;
    out_z += std::sqrt(dz) / queries;
    mean_zd += std::sqrt(dm) / queries;
    other_x += std::sqrt(dr) / queries;
  }
  RecordProperty("output_to_nearest", std::to_string(out_x));
  RecordProperty("query_to_nearest", std::to_string(query_x));
  RecordProperty("latent_to_nearest", std::to_string(out_z));
  RecordProperty("mean_latent_to_nearest", std::to_string(mean_zd));
  std::printf("projector: features %.4f from the nearest (the query %.4f, a random frame %.4f), latent %.4f (the mean "
              "latent %.4f)\n",
              out_x, query_x, other_x, out_z, mean_zd);
  // Measured after 300 iterations: the features 0.73 of the query's distance
  // and 0.42 of a random frame's, the latent 0.49 of the mean latent's.
  EXPECT_LT(out_x, 0.85 * query_x);
  EXPECT_LT(out_x, 0.5 * other_x);
  EXPECT_LT(out_z, 0.65 * mean_zd);
}

// The first loss-log row of NET_loss.csv, by column name.
std::map<std::string, double> first_loss_row(const std::string& csv_path) {
  std::ifstream in(csv_path);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  std::map<std::string, double> out;
  std::stringstream h(header), r(row);
  for (std::string name, cell; std::getline(h, name, ',') && std::getline(r, cell, ',');) out[name] = std::stod(cell);
  return out;
}

// Each logged loss term against a value computed here from the formulas and
// weights of docs/TRAINING.md, on the first batch of a tiny run: batch 2, one
// iteration per network at learning rate 0, so the nets and latent written
// after the step hold the weights the step used. The trainer's loss terms are
// lambdas inside train_lmm() (train/torch/lmm_trainer.cpp), not functions, so
// this goes through train_lmm() and NET_loss.csv, and draws each batch as the
// trainer does: Random(mix_seed(seed, 100 + network)), per item a window start
// (a frame, a noise size and a normal per feature for the projector).
TEST(LmmTraining, EachLossTermMatchesAHandComputedValueOnATinyBatch) {
  const MotionDatabase& db = source();
  const std::string dir = temp_dir("terms");
  LmmTrainOptions o = small_options(1);
  o.batch_size = 2;
  o.stepper_window = 4;
  o.log_every = 1;
  o.schedule.lr = 0.0f;
  train_lmm(db, o, dir, {}, false);
  const int B = o.batch_size, nb = db.num_bones - 1;
  const double dt = 1.0 / db.fps;
  const HoldenFeatures x = read_holden_features(dir + "/features.bin");
  const HoldenLatent z = read_holden_latent(dir + "/latent.bin");
  const int nf = x.dims, nl = z.dims;
  auto window_starts = [&](int w) {
    std::vector<int> s;
    for (const ClipRange& r : db.ranges) {
      for (int f = r.start; f + w <= r.stop; ++f) s.push_back(f);
    }
    return s;
  };
  auto expect_terms = [](const std::map<std::string, double>& logged, const std::map<std::string, double>& mine,
                         const char* net) {
    double total = 0.0;
    for (const auto& [name, value] : mine) {
      ASSERT_TRUE(logged.count(name)) << net << ": no column " << name;
      EXPECT_NEAR(logged.at(name), value, 1e-3 * std::abs(value) + 1e-7) << net << " term " << name;
      total += value;
    }
    EXPECT_NEAR(logged.at("loss"), total, 1e-3 * total) << net;
    EXPECT_EQ(logged.size(), mine.size() + 3) << net;  // step, lr, loss and the terms
  };

  {  // Decompressor (with the compressor's latent) on B two-frame windows.
    const FlatNet dec = read_nnet(dir + "/decompressor.bin");
    const std::vector<int> starts = window_starts(2);
    Random rng(mix_seed(o.seed, 100));
    L1 lpos, ltxy, lvel, lang, rvel, rang, con, cpos, cxfm, cvel, cang, fd_lpos, fd_ltxy, fd_cpos, fd_cxfm, vreg;
    double sreg = 0.0, lreg = 0.0;
    for (int b = 0; b < B; ++b) {
      const int s = starts[rng.index(static_cast<int>(starts.size()))];
      PoseVector g[2], p[2];
      Character gc[2], pc[2];
      for (int w = 0; w < 2; ++w) {
        const int f = s + w;
        g[w] = pose_of_frame(db, f);
        p[w] = decode_pose(eval_net(dec, state_of(x, z, f)), nb);
        gc[w] = character_of(g[w].ltxy, g[w], g[w].rvel, g[w].rang, db.skeleton.parents);
        std::vector<Mat3> prot;
        for (const Mat3& t : p[w].ltxy) prot.push_back(rotation_of_txy(t));
        pc[w] = character_of(prot, p[w], g[w].rvel, g[w].rang, db.skeleton.parents);  // the root from the data
        for (int i = 0; i < nb; ++i) {
          lpos.add(g[w].lpos[i], p[w].lpos[i]);
          ltxy.add_columns(g[w].ltxy[i], p[w].ltxy[i], 2);
          lvel.add(g[w].lvel[i], p[w].lvel[i]);
          lang.add(g[w].lang[i], p[w].lang[i]);
          cpos.add(gc[w].pos[i], pc[w].pos[i]);
          cxfm.add_columns(gc[w].xfm[i], pc[w].xfm[i], 3);
          cvel.add(gc[w].vel[i], pc[w].vel[i]);
          cang.add(gc[w].ang[i], pc[w].ang[i]);
        }
        rvel.add(g[w].rvel, p[w].rvel);
        rang.add(g[w].rang, p[w].rang);
        for (int k = 0; k < 2; ++k) con.add(g[w].con[k], p[w].con[k]);
        for (int c = 0; c < nl; ++c) {
          const double v = z.values[static_cast<size_t>(f) * nl + c];
          sreg += std::abs(v) / (2.0 * B * nl);
          lreg += v * v / (2.0 * B * nl);
        }
      }
      // Finite differences across the window.
      const float h = static_cast<float>(dt);
      for (int i = 0; i < nb; ++i) {
        fd_lpos.add((g[1].lpos[i] - g[0].lpos[i]) / h, (p[1].lpos[i] - p[0].lpos[i]) / h);
        fd_ltxy.add_columns((g[1].ltxy[i] - g[0].ltxy[i]) / h, (p[1].ltxy[i] - p[0].ltxy[i]) / h, 2);
        fd_cpos.add((gc[1].pos[i] - gc[0].pos[i]) / h, (pc[1].pos[i] - pc[0].pos[i]) / h);
        fd_cxfm.add_columns((gc[1].xfm[i] - gc[0].xfm[i]) / h, (pc[1].xfm[i] - pc[0].xfm[i]) / h, 3);
      }
      for (int c = 0; c < nl; ++c) {
        vreg.add((z.values[static_cast<size_t>(s + 1) * nl + c] - z.values[static_cast<size_t>(s) * nl + c]) / dt, 0.0);
      }
    }
    expect_terms(first_loss_row(dir + "/decompressor_loss.csv"),
                 {{"loc_pos", 75 * lpos.mean()}, {"loc_txy", 10 * ltxy.mean()}, {"loc_vel", 10 * lvel.mean()},
                  {"loc_ang", 1.25 * lang.mean()}, {"loc_rvel", 2 * rvel.mean()}, {"loc_rang", 2 * rang.mean()},
                  {"loc_con", 2 * con.mean()}, {"chr_pos", 15 * cpos.mean()}, {"chr_xfm", 5 * cxfm.mean()},
                  {"chr_vel", 2 * cvel.mean()}, {"chr_ang", 0.75 * cang.mean()}, {"lvel_pos", 10 * fd_lpos.mean()},
                  {"lvel_rot", 1.75 * fd_ltxy.mean()}, {"cvel_pos", 2 * fd_cpos.mean()},
                  {"cvel_rot", 0.75 * fd_cxfm.mean()}, {"sreg", 0.1 * sreg}, {"lreg", 0.1 * lreg},
                  {"vreg", 0.01 * vreg.mean()}},
                 "decompressor");
  }

  {  // Stepper: rollouts of W frames from the first frame's state, S += dt * stepper(S).
    const FlatNet stepper = read_nnet(dir + "/stepper.bin");
    const int W = o.stepper_window;
    const std::vector<int> starts = window_starts(W);
    Random rng(mix_seed(o.seed, 101));
    L1 xval, zval, xvel, zvel;
    for (int b = 0; b < B; ++b) {
      const int s = starts[rng.index(static_cast<int>(starts.size()))];
      std::vector<std::vector<float>> roll = {state_of(x, z, s)}, truth = {state_of(x, z, s)};
      for (int w = 1; w < W; ++w) {
        std::vector<float> S = roll.back();
        const std::vector<float> d = eval_net(stepper, S);
        for (size_t c = 0; c < S.size(); ++c) S[c] += static_cast<float>(dt) * d[c];
        roll.push_back(S);
        truth.push_back(state_of(x, z, s + w));
      }
      for (int w = 0; w < W; ++w) {
        for (int c = 0; c < nf + nl; ++c) (c < nf ? xval : zval).add(truth[w][c], roll[w][c]);
      }
      for (int w = 0; w + 1 < W; ++w) {
        for (int c = 0; c < nf + nl; ++c) {
          (c < nf ? xvel : zvel).add((truth[w + 1][c] - truth[w][c]) / dt, (roll[w + 1][c] - roll[w][c]) / dt);
        }
      }
    }
    expect_terms(first_loss_row(dir + "/stepper_loss.csv"),
                 {{"xval", 2 * xval.mean()}, {"zval", 15 * zval.mean()}, {"xvel", 0.2 * xvel.mean()},
                  {"zvel", 1.5 * zvel.mean()}},
                 "stepper");
  }

  {  // Projector: noisy queries, the exact nearest frame as the target.
    const FlatNet projector = read_nnet(dir + "/projector.bin");
    const ColumnStats xs = column_stats(x.values.data(), x.frames, nf, nf);
    Random rng(mix_seed(o.seed, 102));
    L1 xval, zval, dist;
    for (int b = 0; b < B; ++b) {
      const int f = rng.index(x.frames);
      const float sigma = static_cast<float>(rng.uniform());
      std::vector<float> q = row_of(x.values, nf, f);
      for (int c = 0; c < nf; ++c) q[c] += (xs.std[c] + 1.0f) * sigma * static_cast<float>(rng.normal());
      int best = 0;
      double best_d = 1e30;
      for (int g = 0; g < x.frames; ++g) {
        double d = 0.0;
        for (int c = 0; c < nf; ++c) d += std::pow(q[c] - x.values[static_cast<size_t>(g) * nf + c], 2);
        if (d < best_d) best_d = d, best = g;
      }
      const std::vector<float> out = eval_net(projector, q);
      double dt_out = 0.0;
      for (int c = 0; c < nf; ++c) {
        xval.add(x.values[static_cast<size_t>(best) * nf + c], out[c]);
        dt_out += std::pow(q[c] - out[c], 2);
      }
      for (int c = 0; c < nl; ++c) zval.add(z.values[static_cast<size_t>(best) * nl + c], out[nf + c]);
      dist.add(std::sqrt(best_d), std::sqrt(dt_out));
    }
    expect_terms(first_loss_row(dir + "/projector_loss.csv"),
                 {{"xval", 1 * xval.mean()}, {"zval", 9 * zval.mean()}, {"dist", 0.2 * dist.mean()}}, "projector");
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace trajaug
