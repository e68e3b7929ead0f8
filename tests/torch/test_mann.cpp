#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "augment/recorded_control.h"
#include "models/mann.h"
#include "models/mann_controller.h"
#include "models/mann_dataset.h"
#include "models/torch/mann_module.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "motion/synth/synth_capture.h"
#include "train/checkpoint.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"

namespace trajaug {
namespace {

const std::string kRef = std::string(TRAJAUG_SHARED_DIR) + "/reference/holden-lmm";

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("trajaug_mann_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

// A one-minute capture with (briefly trained) phases.
const MotionDatabase& phased() {
  static const MotionDatabase db = [] {
    Progress::set_enabled(false);
    SynthOptions s;
    s.minutes = 1.0;
    s.standing_take_s = 8.0;
    MotionDatabase d = capture_database(generate_capture(s), ImportOptions{});
    PhaseOptions p;
    p.epochs = 1;
    p.restart_epochs = 1;
    p.learning_rate = 1e-3f;
    const std::string dir = temp_dir("pae");
    label_phases(d, p, dir, false);
    std::filesystem::remove_all(dir);
    return d;
  }();
  return db;
}

MannTrainOptions small_options(int epochs) {
  MannTrainOptions o;
  o.hidden = {128, 128};
  o.epochs = epochs;
  o.restart_epochs = 8;
  o.log_every = 20;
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

TEST(Mann, TrainsAndTheControllerFollowsTheRecordedSteering) {
  const MotionDatabase& db = phased();
  const std::string dir = temp_dir("train");
  const MannTrainReport r = train_mann(db, small_options(8), dir, false);
  EXPECT_LT(r.final_loss, 0.6 * r.first_loss);
  const MannNet net = read_mann(dir + "/mann.bin");
  // The amplitude floor off: this 8-epoch net on half a minute of capture with
  // made-up phases is driven off its data by it (mean bone-length error 0.67
  // with the floor, 0.02 without, measured); the floor is a run-time prop for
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
  const ControlTrajectory c = load_recorded_control(kRef + "/simulation_walk.bin");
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

}  // namespace
}  // namespace trajaug
