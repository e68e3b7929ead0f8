// train_lmm(): the Learned Motion Matching training loops in LibTorch
// (declared in train/lmm_trainer.h; losses in docs/TRAINING.md).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include "control/feature_search.h"
#include "control/features.h"
#include "models/nnet.h"
#include "models/torch/lmm_modules.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "motion/random.h"
#include "train/checkpoint.h"
#include "train/column_stats.h"
#include "train/lmm_trainer.h"
#include "train/torch/distributed.h"
#include "train/torch/train_loop.h"
#include "train/torch/lmm_fused_step.h"

namespace trajaug {

namespace {

using torch::Tensor;

// Per-frame training data. Column blocks of Y (per frame), in order: local
// positions, 6-D rotations, velocities, angular velocities of bones 1.. (the
// per-bone blocks of the pose layout, at its offsets); the same four in
// character space (the simulation bone's frame, so the data is invariant to
// where a clip stands and faces); the root's local velocity and angular
// velocity; contacts (the pose layout's root blocks): together the
// compressor's input. Then the character-space rotation matrices (for the
// character-space rotation loss).
struct LmmData {
  LmmSizes sizes;
  LmmPoseLayout pose;  // the decompressor's output
  int nb = 0;  // bones - 1
  float dt = 1.0f / 60.0f;
  std::vector<int> parents;
  int o_lpos = 0, o_ltxy = 0, o_lvel = 0, o_lang = 0, o_cpos = 0, o_ctxy = 0, o_cvel = 0, o_cang = 0;
  int o_rvel = 0, o_rang = 0, o_con = 0, o_cxfm = 0, cols = 0;
  std::vector<float> y;  // [frames * cols]
  FeatureMatrix features;
  int frames = 0;
  std::vector<ClipRange> ranges;
  uint32_t fingerprint = 0;
  Tensor Y;  // a view of y

  // First frames of every window of `w` frames inside one range.
  std::vector<int> window_starts(int w) const {
    std::vector<int> s;
    for (const ClipRange& r : ranges) {
      for (int f = r.start; f + w <= r.stop; ++f) s.push_back(f);
    }
    return s;
  }
};

LmmData build_data(const MotionDatabase& db, int latent) {
  db.validate();
  LmmData d;
  const int J = db.num_bones;
  if (J < 2) fail("lmm: the database has {} bones; it needs the simulation bone and at least one more", J);
  if (db.num_contacts() != 2) {
    fail("lmm: the database has {} contact joints; the LMM runtime needs 2 (left and right toe)", db.num_contacts());
  }
  d.sizes = LmmSizes{27, latent, J, 2};
  d.pose = d.sizes.pose();
  d.nb = d.pose.moving_bones();
  d.dt = 1.0f / db.fps;
  d.parents = db.skeleton.parents;
  for (int j = 1; j < J; ++j) {
    if (d.parents[j] < 0 || d.parents[j] >= j) fail("lmm: bone {} has parent {}; parents must precede children", j, d.parents[j]);
  }
  d.frames = db.num_frames;
  d.ranges = db.ranges;
  const int nb = d.nb;
  const LmmPoseLayout& pl = d.pose;
  int c = 0;
  auto block = [&c](int n) { const int o = c; c += n; return o; };
  d.o_lpos = block(pl.positions().size);
  d.o_ltxy = block(pl.rotations().size);
  d.o_lvel = block(pl.velocities().size);
  d.o_lang = block(pl.angular_velocities().size);
  d.o_cpos = block(pl.positions().size);
  d.o_ctxy = block(pl.rotations().size);
  d.o_cvel = block(pl.velocities().size);
  d.o_cang = block(pl.angular_velocities().size);
  d.o_rvel = block(pl.root_velocity().size);
  d.o_rang = block(pl.root_angular_velocity().size);
  d.o_con = block(pl.contacts().size);
  d.o_cxfm = block(9 * nb);
  d.cols = c;
  d.y.assign(static_cast<size_t>(d.frames) * d.cols, 0.0f);
  std::vector<Mat3> R(J);
  std::vector<Vec3> P(J), V(J), A(J);
  for (int f = 0; f < d.frames; ++f) {
    float* row = d.y.data() + static_cast<size_t>(f) * d.cols;
    const Quat q0 = db.bone_rotations[db.index(f, 0)];
    const Vec3 rvel = q0.conjugate() * db.bone_velocities[db.index(f, 0)];
    const Vec3 rang = q0.conjugate() * db.bone_angular_velocities[db.index(f, 0)];
    R[0] = Mat3::Identity();
    P[0] = Vec3::Zero();
    V[0] = rvel;
    A[0] = rang;
    for (int j = 1; j < J; ++j) {
      const size_t i = db.index(f, j);
      const int p = d.parents[j];
      const Mat3 lr = db.bone_rotations[i].toRotationMatrix();
      const Vec3& lp = db.bone_positions[i];
      const Vec3 rp = R[p] * lp;
      R[j] = R[p] * lr;
      P[j] = rp + P[p];
      V[j] = V[p] + R[p] * db.bone_velocities[i] + A[p].cross(rp);
      A[j] = R[p] * db.bone_angular_velocities[i] + A[p];
      const int b = j - 1;
      for (int k = 0; k < 3; ++k) {
        row[d.o_lpos + 3 * b + k] = lp[k];
        row[d.o_lvel + 3 * b + k] = db.bone_velocities[i][k];
        row[d.o_lang + 3 * b + k] = db.bone_angular_velocities[i][k];
        row[d.o_cpos + 3 * b + k] = P[j][k];
        row[d.o_cvel + 3 * b + k] = V[j][k];
        row[d.o_cang + 3 * b + k] = A[j][k];
        for (int m = 0; m < 2; ++m) {
          // 3x2 row-major: the first two columns (the decompressor's layout).
          row[d.o_ltxy + 6 * b + 2 * k + m] = lr(k, m);
          row[d.o_ctxy + 6 * b + 2 * k + m] = R[j](k, m);
        }
        for (int m = 0; m < 3; ++m) row[d.o_cxfm + 9 * b + 3 * k + m] = R[j](k, m);
      }
    }
    for (int k = 0; k < 3; ++k) {
      row[d.o_rvel + k] = rvel[k];
      row[d.o_rang + k] = rang[k];
    }
    row[d.o_con] = db.contact(f, 0) ? 1.0f : 0.0f;
    row[d.o_con + 1] = db.contact(f, 1) ? 1.0f : 0.0f;
  }
  // The 27-D motion-matching features the LMM runtime queries with, under the
  // normalisation the database stores (computed when it stores none).
  d.features = build_features(db, FeatureSchema::defaults());
  d.fingerprint = crc32(d.y.data(), d.y.size() * sizeof(float),
                        crc32(d.features.values.data(), d.features.values.size() * sizeof(float)));
  d.Y = torch::from_blob(d.y.data(), {d.frames, d.cols}, torch::kFloat32);
  return d;
}

void append(std::vector<float>& to, const std::vector<float>& from) { to.insert(to.end(), from.begin(), from.end()); }

Tensor to_tensor(const std::vector<float>& v) {
  return torch::from_blob(const_cast<float*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kFloat32).clone();
}

std::vector<float> to_vector(const Tensor& t) {
  const Tensor c = t.detach().contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

void set_normalisation(Mlp& net, const std::vector<float>& in_mean, const std::vector<float>& in_std,
                       const std::vector<float>& out_mean, const std::vector<float>& out_std) {
  torch::NoGradGuard no_grad;
  for (float s : in_std) {
    if (!(s > 0.0f)) fail("lmm: an input block of the training data has zero variance (a constant feature)");
  }
  net->input_mean.copy_(to_tensor(in_mean));
  net->input_std.copy_(to_tensor(in_std));
  net->output_mean.copy_(to_tensor(out_mean));
  net->output_std.copy_(to_tensor(out_std));
}

std::vector<float> normalisation_buffers(Mlp& net) {
  std::vector<float> v;
  for (const Tensor* t : {&net->input_mean, &net->input_std, &net->output_mean, &net->output_std}) append(v, to_vector(*t));
  return v;
}

void loop_basics(TrainLoopSpec& spec, const LmmTrainOptions& o, LmmNetwork n) {
  spec.name = lmm_network_name(n);
  spec.label = std::string("lmm ") + spec.name;
  spec.iterations = o.iterations[static_cast<int>(n)];
  spec.checkpoint_every = o.checkpoint_every;
  spec.log_every = o.log_every;
  spec.seed = mix_seed(o.seed, 100 + static_cast<int>(n));
  spec.optimizer = o.optimizer;
  const StepDecaySchedule schedule = o.schedule;
  spec.learning_rate = [schedule](int64_t step) { return schedule.at(step); };
}

LmmTrainReport report_of(LmmNetwork n, const TrainLoopResult& t) {
  LmmTrainReport r;
  r.network = n;
  r.iterations = t.iterations;
  r.first_loss = t.first_loss;
  r.final_loss = t.final_loss;
  r.seconds = t.seconds;
  r.ms_per_iteration = t.ms_per_iteration;
  r.ms_forward = t.ms_forward;
  r.ms_backward = t.ms_backward;
  r.ms_update = t.ms_update;
  r.ms_allreduce = t.ms_allreduce;
  return r;
}

std::vector<Tensor> parameters_of(std::initializer_list<Mlp*> nets) {
  std::vector<Tensor> p;
  for (Mlp* n : nets) {
    for (const Tensor& t : (*n)->parameters()) p.push_back(t);
  }
  return p;
}


// ---- the three networks ----

LmmTrainReport train_decompressor(const LmmData& d, const LmmTrainOptions& o, const std::string& out_dir, bool resume) {
  torch::manual_seed(mix_seed(o.seed, 1));
  Mlp compressor = make_lmm_compressor(o.architecture, d.sizes);
  Mlp decompressor = make_lmm_decompressor(o.architecture, d.sizes);
  const int nb = d.nb, din = d.sizes.compressor_inputs(), nf = d.features.dims;
  const LmmPoseLayout& pl = d.pose;
  const int npos = pl.positions().size, ntxy = pl.rotations().size, nvel = pl.velocities().size;
  const int nang = pl.angular_velocities().size;
  // Compressor input: per-column means, one std per block (as the reference).
  const ColumnStats all = column_stats(d.y.data(), d.frames, din, d.cols);
  std::vector<float> cin_std;
  for (auto [off, n] : {std::pair{d.o_lpos, npos}, std::pair{d.o_ltxy, ntxy}, std::pair{d.o_lvel, nvel},
                        std::pair{d.o_lang, nang}, std::pair{d.o_cpos, npos}, std::pair{d.o_ctxy, ntxy},
                        std::pair{d.o_cvel, nvel}, std::pair{d.o_cang, nang},
                        std::pair{d.o_rvel, pl.root_velocity().size},
                        std::pair{d.o_rang, pl.root_angular_velocity().size},
                        std::pair{d.o_con, pl.contacts().size}}) {
    float s = column_stats(d.y.data() + off, d.frames, n, d.cols).group_std;
    if (!(s > 0.0f)) s = 1.0f;  // a constant block (e.g. contacts never change): left unscaled
    cin_std.insert(cin_std.end(), static_cast<size_t>(n), s);
  }
  set_normalisation(compressor, all.mean, cin_std, std::vector<float>(d.sizes.latent, 0.0f),
                    std::vector<float>(d.sizes.latent, 1.0f));
  // Decompressor: identity input (features are normalised already), per-column output.
  std::vector<float> out_mean, out_std;
  // In the pose layout's order: Y's local per-bone blocks, then its root blocks.
  for (auto [off, n] : {std::pair{d.o_lpos, pl.bone_blocks().size}, std::pair{d.o_rvel, pl.root_blocks().size}}) {
    const ColumnStats s = column_stats(d.y.data() + off, d.frames, n, d.cols);
    append(out_mean, s.mean);
    append(out_std, s.std);
  }
  set_normalisation(decompressor, std::vector<float>(d.sizes.state(), 0.0f), std::vector<float>(d.sizes.state(), 1.0f),
                    out_mean, out_std);

  const std::vector<int> starts = d.window_starts(2);
  if (starts.empty()) fail("lmm decompressor: no range has 2 frames");
  // Data parallel: every rank draws the global batch's windows from the same
  // RNG and trains on its slice (train/torch/distributed.h).
  ProcessGroup& group = process_group();
  const BatchShard shard = batch_shard(group, o.batch_size, "lmm decompressor");
  const int B = shard.size, nl = d.sizes.latent;
  TrainLoopSpec spec;
  loop_basics(spec, o, LmmNetwork::kDecompressor);
  spec.terms.assign(kDecompressorTermNames, kDecompressorTermNames + kDecompressorTerms);
  spec.parameters = parameters_of({&compressor, &decompressor});
  spec.buffers = {{"compressor", normalisation_buffers(compressor)}, {"decompressor", normalisation_buffers(decompressor)}};
  spec.signature = o.signature(LmmNetwork::kDecompressor) + fmt::format(" frames={} data={:08x}", d.frames, d.fingerprint);
  // One iteration without an op graph (train/torch/lmm_fused_step.h,
  // docs/PERFORMANCE.md): the loop calls the fused backward.
  DecompressorLossLayout ll;
  ll.nb = nb;
  ll.latent = nl;
  ll.parents = d.parents;
  ll.dt = d.dt;
  ll.set_outputs(pl);
  ll.y_cols = d.cols;
  ll.y_lpos = d.o_lpos;
  ll.y_ltxy = d.o_ltxy;
  ll.y_lvel = d.o_lvel;
  ll.y_lang = d.o_lang;
  ll.y_cpos = d.o_cpos;
  ll.y_cvel = d.o_cvel;
  ll.y_cang = d.o_cang;
  ll.y_rvel = d.o_rvel;
  ll.y_rang = d.o_rang;
  ll.y_con = d.o_con;
  ll.y_cxfm = d.o_cxfm;
  DecompressorStep fused(compressor, decompressor, ll, B, din, nf);
  spec.step = [&](Random& rng, int64_t) {
    float* yb = fused.y();
    float* xb = fused.x();
    for (int g = 0; g < shard.global; ++g) {
      const int s = starts[rng.index(static_cast<int>(starts.size()))];
      const int b = g - shard.begin;
      if (b < 0 || b >= B) continue;
      for (int w = 0; w < 2; ++w) {
        const int n = 2 * b + w;
        std::copy_n(d.y.data() + static_cast<size_t>(s + w) * d.cols, d.cols, yb + static_cast<size_t>(n) * d.cols);
        std::copy_n(d.features.row(s + w), nf, xb + static_cast<size_t>(n) * fused.x_stride());
      }
    }
    return fused.forward();
  };
  spec.backward = [&] { fused.backward(); };
  spdlog::info("lmm decompressor: {} frames, {} windows, compressor {} -> {}, decompressor {} -> {}", d.frames,
               starts.size(), din, d.sizes.latent, d.sizes.state(), d.sizes.decompressor_outputs());
  const LmmTrainReport r = report_of(LmmNetwork::kDecompressor, run_train_loop(spec, out_dir, resume));
  if (!group.is_root()) return r;  // only rank 0 writes

  // The latent of every frame, the features, and the nets in Holden's formats.
  torch::NoGradGuard no_grad;
  HoldenLatent lat;
  lat.frames = d.frames;
  lat.dims = d.sizes.latent;
  lat.values.reserve(static_cast<size_t>(d.frames) * lat.dims);
  for (int f = 0; f < d.frames; f += 8192) {
    const int n = std::min(8192, d.frames - f);
    append(lat.values, to_vector(compressor->forward(d.Y.narrow(0, f, n).narrow(1, 0, din))));
  }
  for (float z : lat.values) {
    if (!std::isfinite(z)) fail("lmm decompressor: the compressor gives a non-finite latent");
  }
  HoldenFeatures hf;
  hf.frames = d.frames;
  hf.dims = nf;
  hf.values = d.features.values;
  hf.offset = d.features.offset;
  hf.scale = d.features.scale;
  write_holden_features(out_dir + "/features.bin", hf);
  write_holden_latent(out_dir + "/latent.bin", lat);
  write_file_atomic(out_dir + "/features_norm.txt", fmt::format("{:.9g}\n{:.9g}\n", fmt::join(hf.offset, " "),
                                                                fmt::join(hf.scale, " ")));
  write_nnet(out_dir + "/decompressor.bin", to_flat_net(decompressor));
  return r;
}

HoldenLatent read_latent_for(const LmmData& d, const std::string& out_dir, const char* who) {
  const std::string path = out_dir + "/latent.bin";
  if (!std::filesystem::exists(path)) {
    fail("lmm {}: {} is missing: train the decompressor first (it writes the latent)", who, path);
  }
  HoldenLatent z = read_holden_latent(path);
  if (z.frames != d.frames || z.dims != d.sizes.latent) {
    fail("{}: {} frames x {} latent, the database and config need {} x {}", path, z.frames, z.dims, d.frames,
         d.sizes.latent);
  }
  return z;
}

// Rank 0 reads OUT/latent.bin and sends it to the other ranks (which touch no
// file in OUT).
HoldenLatent load_latent_for(const LmmData& d, const std::string& out_dir, const char* who) {
  ProcessGroup& group = process_group();
  HoldenLatent z;
  if (group.is_root()) z = read_latent_for(d, out_dir, who);
  if (group.distributed()) {
    const std::string what = fmt::format("lmm {}: broadcast of the latent", who);
    int32_t dims[2] = {z.frames, z.dims};
    group.broadcast(dims, sizeof dims, what);
    z.frames = dims[0];
    z.dims = dims[1];
    group.broadcast(z.values, what);
  }
  return z;
}

LmmTrainReport train_stepper(const LmmData& d, const LmmTrainOptions& o, const std::string& out_dir, bool resume) {
  HoldenLatent lat = load_latent_for(d, out_dir, "stepper");
  torch::manual_seed(mix_seed(o.seed, 2));
  Mlp stepper = make_lmm_stepper(o.architecture, d.sizes);
  const int nf = d.features.dims, nl = d.sizes.latent, W = o.stepper_window;
  const std::vector<int> starts = d.window_starts(W);
  if (starts.empty()) fail("lmm stepper: no range has the {} frames of a stepper window", W);
  // Input: per-column mean, one std for the features and one for the latent;
  // output: per-column statistics of the finite differences inside ranges.
  std::vector<float> state(static_cast<size_t>(d.frames) * (nf + nl));
  for (int f = 0; f < d.frames; ++f) {
    std::copy(d.features.row(f), d.features.row(f) + nf, state.begin() + static_cast<size_t>(f) * (nf + nl));
    std::copy(lat.values.begin() + static_cast<size_t>(f) * nl, lat.values.begin() + static_cast<size_t>(f + 1) * nl,
              state.begin() + static_cast<size_t>(f) * (nf + nl) + nf);
  }
  const ColumnStats in = column_stats(state.data(), d.frames, nf + nl, nf + nl);
  std::vector<float> in_std(nf, column_stats(state.data(), d.frames, nf, nf + nl).group_std);
  in_std.resize(nf + nl, column_stats(state.data() + nf, d.frames, nl, nf + nl).group_std);
  std::vector<float> deltas;
  for (const ClipRange& r : d.ranges) {
    for (int f = r.start; f + 1 < r.stop; ++f) {
      for (int c = 0; c < nf + nl; ++c) {
        deltas.push_back((state[static_cast<size_t>(f + 1) * (nf + nl) + c] - state[static_cast<size_t>(f) * (nf + nl) + c]) / d.dt);
      }
    }
  }
  const ColumnStats out = column_stats(deltas.data(), static_cast<int64_t>(deltas.size() / (nf + nl)), nf + nl, nf + nl);
  set_normalisation(stepper, in.mean, in_std, out.mean, out.std);

  ProcessGroup& group = process_group();
  const BatchShard shard = batch_shard(group, o.batch_size, "lmm stepper");  // as the decompressor's
  const int B = shard.size, S = nf + nl;
  TrainLoopSpec spec;
  loop_basics(spec, o, LmmNetwork::kStepper);
  spec.terms = {"xval", "zval", "xvel", "zvel"};
  spec.parameters = parameters_of({&stepper});
  spec.buffers = {{"stepper", normalisation_buffers(stepper)}};
  spec.signature = o.signature(LmmNetwork::kStepper) +
                   fmt::format(" frames={} data={:08x} latent={:08x}", d.frames, d.fingerprint,
                               crc32(lat.values.data(), lat.values.size() * sizeof(float)));
  // The rollout without an op graph (train/torch/lmm_fused_step.h); its
  // states are step-major [W, B, S].
  StepperRollout rollout(stepper, B, W, nf, nl, d.dt);
  spec.step = [&](Random& rng, int64_t) {
    float* g = rollout.truth();
    for (int i = 0; i < shard.global; ++i) {
      const int s = starts[rng.index(static_cast<int>(starts.size()))];
      const int b = i - shard.begin;
      if (b < 0 || b >= B) continue;
      for (int w = 0; w < W; ++w) {
        float* row = g + (static_cast<size_t>(w) * B + b) * S;
        std::copy_n(d.features.row(s + w), nf, row);
        std::copy_n(lat.values.data() + static_cast<size_t>(s + w) * nl, nl, row + nf);
      }
    }
    return rollout.forward();
  };
  spec.backward = [&] { rollout.backward(); };
  spdlog::info("lmm stepper: {} windows of {} frames, {} -> {}", starts.size(), W, nf + nl, nf + nl);
  const LmmTrainReport r = report_of(LmmNetwork::kStepper, run_train_loop(spec, out_dir, resume));
  if (group.is_root()) write_nnet(out_dir + "/stepper.bin", to_flat_net(stepper));
  return r;
}

LmmTrainReport train_projector(const LmmData& d, const LmmTrainOptions& o, const std::string& out_dir, bool resume) {
  HoldenLatent lat = load_latent_for(d, out_dir, "projector");
  torch::manual_seed(mix_seed(o.seed, 3));
  Mlp projector = make_lmm_projector(o.architecture, d.sizes);
  const int nf = d.features.dims, nl = d.sizes.latent;
  const ColumnStats xs = column_stats(d.features.values.data(), d.frames, nf, nf);
  const ColumnStats zs = column_stats(lat.values.data(), d.frames, nl, nl);
  std::vector<float> out_mean = xs.mean, out_std = xs.std;
  append(out_mean, zs.mean);
  append(out_std, zs.std);
  set_normalisation(projector, xs.mean, std::vector<float>(nf, xs.group_std), out_mean, out_std);
  std::vector<float> noise_std(nf);
  for (int c = 0; c < nf; ++c) noise_std[c] = xs.std[c] + 1.0f;
  std::vector<uint32_t> all(static_cast<size_t>(d.frames));
  std::iota(all.begin(), all.end(), 0u);
  const FeatureIndex index(d.features, all);

  ProcessGroup& group = process_group();
  const BatchShard shard = batch_shard(group, o.batch_size, "lmm projector");  // as the decompressor's
  const int B = shard.size;
  std::vector<SearchResult> found(static_cast<size_t>(B));
  TrainLoopSpec spec;
  loop_basics(spec, o, LmmNetwork::kProjector);
  spec.terms = {"xval", "zval", "dist"};
  spec.parameters = parameters_of({&projector});
  spec.buffers = {{"projector", normalisation_buffers(projector)}};
  spec.signature = o.signature(LmmNetwork::kProjector) +
                   fmt::format(" frames={} data={:08x} latent={:08x}", d.frames, d.fingerprint,
                               crc32(lat.values.data(), lat.values.size() * sizeof(float)));
  ProjectorStep fused(projector, B, nf, nl);  // no op graph (train/torch/lmm_fused_step.h)
  spec.step = [&](Random& rng, int64_t) {
    // A frame's features plus noise of a random size; the target is the
    // database's exact nearest frame to the noisy query, from the box tree
    // (control/feature_search.h; ~6x a brute-force matrix product over every
    // frame for these far queries, docs/PERFORMANCE.md).
    float* xhat = fused.query();
    for (int i = 0; i < shard.global; ++i) {
      const float* x = d.features.row(rng.index(d.frames));
      const float sigma = static_cast<float>(rng.uniform());
      const int b = i - shard.begin;
      if (b < 0 || b >= B) {
        for (int c = 0; c < nf; ++c) (void)rng.normal();  // another rank's item: the same draws
        continue;
      }
      float* q = xhat + static_cast<size_t>(b) * nf;
      for (int c = 0; c < nf; ++c) q[c] = x[c] + noise_std[c] * sigma * static_cast<float>(rng.normal());
    }
    for (int b = 0; b < B; ++b) found[static_cast<size_t>(b)] = index.search(xhat + static_cast<size_t>(b) * nf);
    float* target = fused.target();
    float* dist = fused.distance();
    for (int b = 0; b < B; ++b) {
      const int f = static_cast<int>(found[b].frame);
      dist[b] = static_cast<float>(std::sqrt(found[b].cost));
      std::copy_n(d.features.row(f), nf, target + static_cast<size_t>(b) * (nf + nl));
      std::copy_n(lat.values.data() + static_cast<size_t>(f) * nl, nl, target + static_cast<size_t>(b) * (nf + nl) + nf);
    }
    return fused.forward();
  };
  spec.backward = [&] { fused.backward(); };
  spdlog::info("lmm projector: {} frames, {} -> {}", d.frames, nf, nf + nl);
  const LmmTrainReport r = report_of(LmmNetwork::kProjector, run_train_loop(spec, out_dir, resume));
  if (group.is_root()) write_nnet(out_dir + "/projector.bin", to_flat_net(projector));
  return r;
}

}  // namespace

std::vector<LmmTrainReport> train_lmm(const MotionDatabase& db, const LmmTrainOptions& options,
                                      const std::string& out_dir, const std::vector<LmmNetwork>& only, bool resume) {
  options.validate();
  batch_shard(process_group(), options.batch_size, "lmm");  // refuses a batch the ranks cannot split
  if (process_group().is_root()) std::filesystem::create_directories(out_dir);
  torch::set_num_threads(std::max(1, options.threads));
  const LmmData data = build_data(db, options.architecture.latent);
  const std::vector<LmmNetwork> nets =
      only.empty() ? std::vector<LmmNetwork>{LmmNetwork::kDecompressor, LmmNetwork::kStepper, LmmNetwork::kProjector} : only;
  std::vector<LmmTrainReport> reports;
  for (LmmNetwork n : nets) {
    switch (n) {
      case LmmNetwork::kDecompressor: reports.push_back(train_decompressor(data, options, out_dir, resume)); break;
      case LmmNetwork::kStepper: reports.push_back(train_stepper(data, options, out_dir, resume)); break;
      case LmmNetwork::kProjector: reports.push_back(train_projector(data, options, out_dir, resume)); break;
    }
    const LmmTrainReport& r = reports.back();
    spdlog::info(
        "lmm {}: {} iterations in {:.1f} s ({:.2f} ms/it: forward {:.2f}, backward {:.2f}, all-reduce {:.2f}, update "
        "{:.2f}), loss {:.4g} -> {:.4g}",
        lmm_network_name(n), r.iterations, r.seconds, r.ms_per_iteration, r.ms_forward, r.ms_backward, r.ms_allreduce,
        r.ms_update, r.first_loss, r.final_loss);
  }
  return reports;
}

}  // namespace trajaug
