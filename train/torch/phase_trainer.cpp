// label_phases(): trains the DeepPhase periodic autoencoder on a database and
// writes the phases of every frame (declared in train/phase_trainer.h).

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "models/torch/pae.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/random.h"
#include "train/column_stats.h"
#include "train/phase_trainer.h"
#include "train/torch/distributed.h"
#include "train/torch/train_loop.h"

namespace trajaug {

namespace {

using torch::Tensor;

// Root-local joint velocities (world velocity of bones 1.. in the simulation
// bone's frame), normalised per channel: [frames, 3 (bones - 1)].
std::vector<float> joint_velocities(const MotionDatabase& db, std::vector<float>& mean, std::vector<float>& std_dev) {
  const int J = db.num_bones, D = 3 * (J - 1);
  std::vector<float> v(static_cast<size_t>(db.num_frames) * D);
  std::vector<Vec3> wp(J), wv(J), wa(J);
  std::vector<Quat> wr(J);
  for (int f = 0; f < db.num_frames; ++f) {
    database_world(db, f, wp.data(), wr.data(), wv.data(), wa.data());
    const Quat inv = wr[0].conjugate();
    for (int j = 1; j < J; ++j) {
      const Vec3 l = inv * wv[j];
      for (int k = 0; k < 3; ++k) v[static_cast<size_t>(f) * D + 3 * (j - 1) + k] = l[k];
    }
  }
  const ColumnStats st = column_stats(v.data(), db.num_frames, D, D, 1e-6);  // a still channel stays unscaled
  mean = st.mean;
  std_dev = st.std;
  for (int f = 0; f < db.num_frames; ++f) {
    for (int c = 0; c < D; ++c) {
      float& x = v[static_cast<size_t>(f) * D + c];
      x = (x - mean[c]) / std_dev[c];
    }
  }
  return v;
}

// The window's frames for every frame: T samples `stride` frames apart,
// centred, clamped to the frame's range.
std::vector<int64_t> window_indices(const MotionDatabase& db, int T, int stride) {
  std::vector<int64_t> idx(static_cast<size_t>(db.num_frames) * T);
  const int h = T / 2;
  for (const ClipRange& r : db.ranges) {
    for (int f = r.start; f < r.stop; ++f) {
      for (int t = 0; t < T; ++t) {
        idx[static_cast<size_t>(f) * T + t] = std::clamp(f + (t - h) * stride, r.start, r.stop - 1);
      }
    }
  }
  return idx;
}

}  // namespace

PhaseReport label_phases(MotionDatabase& db, const PhaseOptions& o, const std::string& work_dir, bool resume) {
  o.validate();
  db.validate();
  if (db.num_bones < 2) fail("phases: the database has no joints besides the root");
  const int T = o.window_samples(db.fps), stride = o.stride(db.fps);
  // Data parallel: the epoch order is the global batch's; a rank trains on
  // its slice of it (train/torch/distributed.h).
  ProcessGroup& group = process_group();
  const BatchShard shard = batch_shard(group, o.schedule.batch_size, "phases");
  const int B = shard.size;
  if (db.num_frames < shard.global) fail("phases: {} frames, fewer than one batch of {}", db.num_frames, shard.global);
  if (group.is_root()) std::filesystem::create_directories(work_dir);
  torch::set_num_threads(std::max(1, o.threads));
  std::vector<float> mean, std_dev;
  std::vector<float> vel = joint_velocities(db, mean, std_dev);
  const int D = 3 * (db.num_bones - 1);
  const Tensor V = torch::from_blob(vel.data(), {db.num_frames, D}, torch::kFloat32);
  std::vector<int64_t> windows = window_indices(db, T, stride);
  const Tensor W = torch::from_blob(windows.data(), {db.num_frames, T}, torch::kInt64);
  auto batch_of = [&](const Tensor& frames) {  // [B] -> [B, D, T]
    const Tensor idx = W.index_select(0, frames).reshape({-1});
    return V.index_select(0, idx).view({frames.size(0), T, D}).permute({0, 2, 1}).contiguous();
  };

  PaeOptions po;
  po.input_channels = D;
  po.phase_channels = o.channels;
  po.window = T;
  po.sample_dt = static_cast<float>(stride) / db.fps;
  torch::manual_seed(mix_seed(o.seed, 7));
  Pae pae(po);

  // Epoch e visits the frames in a shuffle seeded by (seed, 1000 + e).
  EpochOrder order(db.num_frames, shard.global, o.seed, 1000);
  const int64_t per_epoch = order.batches_per_epoch();
  TrainLoopSpec spec;
  spec.name = "pae";
  spec.label = "phases pae";
  use_train_schedule(spec, o.schedule, per_epoch);
  spec.seed = mix_seed(o.seed, 8);
  spec.terms = {"reconstruction"};
  spec.parameters = pae->parameters();
  std::vector<float> norm = mean;
  norm.insert(norm.end(), std_dev.begin(), std_dev.end());
  spec.buffers = {{"input", norm}};
  spec.signature = o.signature() + fmt::format(" frames={} data={:08x}", db.num_frames,
                                               crc32(vel.data(), vel.size() * sizeof(float)));
  spec.step = [&](Random&, int64_t step) {
    const Tensor frames = torch::from_blob(const_cast<int64_t*>(order.batch(step)) + shard.begin, {B}, torch::kInt64);
    const Tensor x = batch_of(frames);
    const PaeOutput out = pae->forward(x);
    return torch::stack({(out.reconstruction - x).square().mean()});
  };
  spdlog::info("phases: {} frames, {} channels of joint velocity, window {} samples every {} frames ({:.2f} s), {} phase "
               "channels, {} iterations of batch {}",
               db.num_frames, D, T, stride, T * po.sample_dt, o.channels, spec.iterations, B);
  const TrainLoopResult r = run_train_loop(spec, work_dir, resume);

  // Label every frame from its centred window.
  torch::NoGradGuard no_grad;
  pae->eval();
  PhaseData ph;
  ph.channels = o.channels;
  ph.window_s = T * po.sample_dt;
  const size_t m = static_cast<size_t>(db.num_frames) * o.channels;
  ph.phase.reserve(m);
  auto append = [](std::vector<float>& to, const Tensor& t) {
    const Tensor c = t.contiguous();
    to.insert(to.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  for (int f = 0; f < db.num_frames; f += 512) {
    const int n = std::min(512, db.num_frames - f);
    const PaeOutput out = pae->encode(batch_of(torch::arange(f, f + n, torch::kInt64)));
    append(ph.phase, out.phase - torch::floor(out.phase));  // (-0.5, 0.5] -> [0, 1)
    append(ph.frequency, out.frequency);
    append(ph.amplitude, out.amplitude);
    append(ph.offset, out.offset);
  }
  for (float& p : ph.phase) {
    if (!(p < 1.0f)) p = 0.0f;  // floor's rounding at -0
  }
  ph.compute_manifold();
  db.phases = std::move(ph);
  db.validate();
  PhaseReport rep;
  rep.iterations = r.iterations;
  rep.total_iterations = spec.iterations;
  rep.epochs = static_cast<double>(spec.iterations) / static_cast<double>(per_epoch);
  rep.first_loss = r.first_loss;
  rep.final_loss = r.final_loss;
  rep.ms_per_iteration = r.ms_per_iteration;
  spdlog::info("phases: {} iterations ({:.1f} ms/it), reconstruction loss {:.4g} -> {:.4g}", r.iterations,
               r.ms_per_iteration, r.first_loss, r.final_loss);
  return rep;
}

}  // namespace trajaug
