// train_mann(): the phase-based MANN training loop (declared in train/mann_trainer.h).

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "models/mann_dataset.h"
#include "models/torch/mann_module.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "train/column_stats.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"
#include "train/torch/distributed.h"
#include "train/torch/train_loop.h"

namespace trajaug {

namespace {

using torch::Tensor;

// Per-column mean and std (a still column: std 1).
void column_stats(const std::vector<float>& v, int cols, Eigen::VectorXf& mean, Eigen::VectorXf& std_dev) {
  const ColumnStats st = trajaug::column_stats(v.data(), static_cast<int64_t>(v.size() / cols), cols, cols, 1e-5);
  mean = Eigen::Map<const Eigen::VectorXf>(st.mean.data(), cols);
  std_dev = Eigen::Map<const Eigen::VectorXf>(st.std.data(), cols);
}

Tensor normalised(std::vector<float>& v, int cols, const Eigen::VectorXf& mean, const Eigen::VectorXf& std_dev) {
  const size_t rows = v.size() / cols;
  for (size_t r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) v[r * cols + c] = (v[r * cols + c] - mean[c]) / std_dev[c];
  }
  return torch::from_blob(v.data(), {static_cast<int64_t>(rows), cols}, torch::kFloat32);
}

Tensor to_tensor(const Eigen::VectorXf& v) {
  return torch::from_blob(const_cast<float*>(v.data()), {v.size()}, torch::kFloat32).clone();
}

}  // namespace

MannTrainReport train_mann(const MotionDatabase& db, const MannTrainOptions& o, const std::string& out_dir, bool resume) {
  o.validate();
  // Data parallel: the epoch order is the global batch's; a rank trains on
  // its slice of it (train/torch/distributed.h).
  ProcessGroup& group = process_group();
  const BatchShard shard = batch_shard(group, o.schedule.batch_size, "mann");
  if (group.is_root()) std::filesystem::create_directories(out_dir);
  torch::set_num_threads(std::max(1, o.threads));
  // The pairs are the same bytes for any thread count: use every core.
  MannDataset data = build_mann_dataset(db, static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  const MannLayout& l = data.layout;
  if (data.size() < o.schedule.batch_size) {
    fail("mann: {} training pairs, fewer than one batch of {}", data.size(), o.schedule.batch_size);
  }
  MannNet net;
  net.layout = l;
  net.fps = db.fps;
  net.skeleton_parents = db.skeleton.parents;
  net.contact_bones = db.contact_bones;
  for (int j = 0; j < db.num_bones; ++j) net.bone_lengths.push_back(j == 0 ? 0.0f : db.skeleton.offsets[j].norm());
  net.gait_amplitude = mann_gait_amplitudes(db);
  column_stats(data.x, l.x_size(), net.x_mean, net.x_std);
  column_stats(data.g, l.g_size(), net.g_mean, net.g_std);
  column_stats(data.y, l.y_size(), net.y_mean, net.y_std);
  const uint32_t fingerprint = crc32(data.y.data(), data.y.size() * sizeof(float),
                                     crc32(data.x.data(), data.x.size() * sizeof(float)));
  const Tensor X = normalised(data.x, l.x_size(), net.x_mean, net.x_std);
  const Tensor G = normalised(data.g, l.g_size(), net.g_mean, net.g_std);
  const Tensor Y = normalised(data.y, l.y_size(), net.y_mean, net.y_std);
  const Tensor y_mean = to_tensor(net.y_mean), y_std = to_tensor(net.y_std);

  MannModuleOptions mo;
  mo.x_size = l.x_size();
  mo.g_size = l.g_size();
  mo.y_size = l.y_size();
  mo.experts = o.experts;
  mo.gating_hidden = o.gating_hidden;
  mo.hidden = o.hidden;
  mo.dropout = o.dropout;
  torch::manual_seed(mix_seed(o.seed, 21));
  MannModule mann(mo);
  mann->train();
  // The rollout's K uses of each expert layer share one weight-gradient product.
  mann->set_defer_weight_gradients(true);

  // Auxiliary losses on the denormalised predicted pose: the speed of the
  // contact joints the ground truth has planted, and bone lengths.
  const int nb = l.bones - 1;
  std::vector<int64_t> contact_index, parent_index;
  for (int b : db.contact_bones) contact_index.push_back(b - 1);
  for (int j = 1; j < l.bones; ++j) parent_index.push_back(db.skeleton.parents[j]);  // into [root, bones 1..]
  const Tensor contact_idx = torch::tensor(contact_index, torch::kInt64);
  const Tensor parent_idx = torch::tensor(parent_index, torch::kInt64);
  std::vector<float> lengths(net.bone_lengths.begin() + 1, net.bone_lengths.end());
  const Tensor bone_len = torch::tensor(lengths);

  const int B = shard.size;
  // With rollouts the batch items are runs of K consecutive pairs in one
  // range: pair i starts one when frames i .. i + K - 1 follow each other.
  const int K = o.rollout_frames;
  std::vector<int64_t> starts;
  for (int i = 0; i + K <= data.size(); ++i) {
    if (data.frames[static_cast<size_t>(i + K - 1)] == data.frames[static_cast<size_t>(i)] + K - 1) starts.push_back(i);
  }
  if (static_cast<int64_t>(starts.size()) < shard.global) {
    fail("mann: {} runs of {} consecutive training pairs (rollout_frames), fewer than one batch of {}", starts.size(), K,
         shard.global);
  }
  const Tensor start_pair = torch::tensor(starts, torch::kInt64);
  EpochOrder order(static_cast<int64_t>(starts.size()), shard.global, o.seed, 2000);  // epoch e: a shuffle seeded by (seed, 2000 + e)
  // An epoch: as many predictions as pairs (MannTrainOptions::rollout_frames).
  const int64_t per_epoch =
      K == 1 ? order.batches_per_epoch() : std::max<int64_t>(1, static_cast<int64_t>(data.size()) / (int64_t{shard.global} * K));
  TrainLoopSpec spec;
  spec.name = "mann";
  spec.label = "mann";
  use_train_schedule(spec, o.schedule, per_epoch);
  spec.seed = mix_seed(o.seed, 22);
  spec.terms = {"l1", "foot_skating", "bone_length"};
  spec.parameters = mann->parameters();
  spec.signature = o.signature() + fmt::format(" pairs={} data={:08x}", data.size(), fingerprint);
  const float fs_w = o.foot_skating_weight, bl_w = o.bone_length_weight;
  const int yc = l.y_contacts();
  // The training-side perturbations (MannTrainOptions); identity when off.
  const Tensor g_mean = to_tensor(net.g_mean), g_std = to_tensor(net.g_std);
  const int C = l.channels;
  auto perturb_gating = [&](Tensor g) {
    if (o.gating_phase_noise <= 0.0f && o.gating_amplitude_noise <= 0.0f) return g;
    const Tensor raw = (g * g_std + g_mean).view({B, MannLayout::kSamples, C, 2});
    const Tensor s = raw.select(3, 0), c = raw.select(3, 1);  // A sin, A cos
    const Tensor delta = torch::randn({B, 1, C}) * (o.gating_phase_noise * 2.0f * static_cast<float>(M_PI));
    const Tensor scale = (torch::randn({B, 1, C}) * o.gating_amplitude_noise).exp();
    const Tensor cd = delta.cos(), sd = delta.sin();
    const Tensor out = torch::stack({scale * (s * cd + c * sd), scale * (c * cd - s * sd)}, 3);
    return (out.view({B, l.g_size()}) - g_mean) / g_std;
  };
  const int64_t pose_at = static_cast<int64_t>(l.x_size() - l.pose_size());
  auto perturb_pose = [&](Tensor x) {
    if (o.pose_noise <= 0.0f) return x;
    return torch::cat({x.narrow(1, 0, pose_at), x.narrow(1, pose_at, l.pose_size()) +
                                                    torch::randn({B, l.pose_size()}) * o.pose_noise},
                      1);
  };
  // The fed-back pose: the predicted next pose, normalised as an input.
  const Tensor pose_y_mean = y_mean.narrow(0, 0, l.pose_size()), pose_y_std = y_std.narrow(0, 0, l.pose_size());
  const Tensor x_mean = to_tensor(net.x_mean), x_std = to_tensor(net.x_std);
  const Tensor pose_x_mean = x_mean.narrow(0, pose_at, l.pose_size()), pose_x_std = x_std.narrow(0, pose_at, l.pose_size());
  auto loss_terms = [&](const Tensor& yp, const Tensor& yt) {
    const Tensor raw = yp * y_std + y_mean;
    const Tensor pose = raw.narrow(1, 0, 12 * nb).view({B, nb, 12});
    const Tensor pos = pose.narrow(2, 0, 3), vel = pose.narrow(2, 9, 3);
    const Tensor planted = (yt.narrow(1, yc, l.contacts) * y_std.narrow(0, yc, l.contacts) +
                            y_mean.narrow(0, yc, l.contacts)) > 0.5f;
    const Tensor speed = vel.index_select(1, contact_idx).square().sum(2).add(1e-12).sqrt();  // [B, K]
    const Tensor fs = (speed * planted.to(torch::kFloat32)).sum(1).mean();
    const Tensor with_root = torch::cat({torch::zeros({B, 1, 3}), pos}, 1);
    const Tensor len = (pos - with_root.index_select(1, parent_idx)).square().sum(2).add(1e-12).sqrt();
    const Tensor bl = (len - bone_len).abs().mean();
    return torch::stack({(yp - yt).abs().mean(), fs_w * fs, bl_w * bl});
  };
  // Learning-curve snapshots, taken before the update of their step.
  std::vector<std::pair<int64_t, std::string>> snapshots;
  for (double f : o.snapshot_fractions) {
    snapshots.emplace_back(std::llround(f * static_cast<double>(spec.iterations)), snapshot_dir(f));
  }
  auto write_net = [&](const std::string& dir) {
    if (!group.is_root()) return;  // only rank 0 writes
    std::filesystem::create_directories(dir);
    mann->eval();
    mann->export_weights(net);
    write_mann(dir + "/mann.bin", net);
    mann->train();
  };
  Tensor graph_terms;  // the step's terms, whose graph spec.backward runs
  spec.backward = [&] {
    graph_terms.sum().backward();
    graph_terms = Tensor();
    mann->add_deferred_gradients();
  };
  spec.step = [&](Random&, int64_t step) {
    for (const auto& [at, dir] : snapshots) {
      if (at == step) write_net(out_dir + "/" + dir);
    }
    // Dropout masks and noise from the step; rank r > 0 draws its own (so a
    // run with dropout or noise equals one process in distribution, not
    // bit for bit; docs/DISTRIBUTED.md).
    const uint64_t step_seed = mix_seed(o.seed, 1000000 + static_cast<uint64_t>(step));
    torch::manual_seed(group.rank() == 0 ? step_seed : mix_seed(step_seed, static_cast<uint64_t>(group.rank())));
    const Tensor first = start_pair.index_select(
        0, torch::from_blob(const_cast<int64_t*>(order.batch(step)) + shard.begin, {B}, torch::kInt64));
    // Step k of the rollout sees pair first + k with the pose the net itself
    // predicted at step k - 1 (the gradient flows through the feedback); the
    // trajectory and gating inputs stay the data's. K = 1: teacher forcing.
    Tensor terms, fed_pose;
    for (int k = 0; k < K; ++k) {
      const Tensor idx = first + k;
      Tensor x = X.index_select(0, idx);
      x = k == 0 ? perturb_pose(x) : torch::cat({x.narrow(1, 0, pose_at), fed_pose}, 1);
      const Tensor yp = mann->forward(x, perturb_gating(G.index_select(0, idx)));
      const Tensor t = loss_terms(yp, Y.index_select(0, idx));
      terms = k == 0 ? t : terms + t;
      if (k + 1 < K) fed_pose = (yp.narrow(1, 0, l.pose_size()) * pose_y_std + pose_y_mean - pose_x_mean) / pose_x_std;
    }
    graph_terms = K == 1 ? terms : terms / static_cast<float>(K);
    return graph_terms;
  };
  spdlog::info("mann: {} pairs, X {} G {} Y {}, {} experts, {} iterations ({:.1f} epochs of {} batches)", data.size(),
               l.x_size(), l.g_size(), l.y_size(), o.experts, spec.iterations,
               static_cast<double>(spec.iterations) / per_epoch, per_epoch);
  const TrainLoopResult r = run_train_loop(spec, out_dir, resume);
  write_net(out_dir);
  MannTrainReport rep;
  rep.iterations = r.iterations;
  rep.total_iterations = spec.iterations;
  rep.epochs = static_cast<double>(spec.iterations) / static_cast<double>(per_epoch);
  rep.first_loss = r.first_loss;
  rep.final_loss = r.final_loss;
  rep.ms_per_iteration = r.ms_per_iteration;
  rep.pairs = data.size();
  spdlog::info(
      "mann: {} iterations ({:.2f} ms/it: forward {:.2f}, backward {:.2f}, all-reduce {:.2f}, update {:.2f}), loss "
      "{:.4g} -> {:.4g}; wrote {}/mann.bin",
      r.iterations, r.ms_per_iteration, r.ms_forward, r.ms_backward, r.ms_allreduce, r.ms_update, r.first_loss,
      r.final_loss, out_dir);
  return rep;
}

}  // namespace trajaug
