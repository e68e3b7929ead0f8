#include "train/torch/train_loop.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/progress.h"
#include "train/torch/distributed.h"
#include "train/torch/flat_parameters.h"

namespace trajaug {

namespace {

using torch::Tensor;

std::string csv_text(const std::vector<std::string>& columns, const std::vector<float>& log) {
  std::string s = fmt::format("{}\n", fmt::join(columns, ","));
  const size_t n = columns.size();
  for (size_t r = 0; r + n <= log.size(); r += n) {
    for (size_t c = 0; c < n; ++c) s += fmt::format(c == 0 ? "{:.0f}" : ",{:.7g}", log[r + c]);
    s += '\n';
  }
  return s;
}

}  // namespace

EpochOrder::EpochOrder(int64_t items, int batch, uint64_t seed, uint64_t stream)
    : batch_(batch), per_epoch_(items / batch), seed_(seed), stream_(stream), order_(static_cast<size_t>(items)) {
  if (per_epoch_ < 1) fail("training: {} items, fewer than one batch of {}", items, batch);
}

const int64_t* EpochOrder::batch(int64_t step) {
  const int64_t epoch = step / per_epoch_;
  if (epoch != epoch_) {
    for (size_t i = 0; i < order_.size(); ++i) order_[i] = static_cast<int64_t>(i);
    Random shuffle(mix_seed(seed_, stream_ + static_cast<uint64_t>(epoch)));
    for (size_t i = order_.size() - 1; i > 0; --i) {
      std::swap(order_[i], order_[static_cast<size_t>(shuffle.index(static_cast<int>(i + 1)))]);
    }
    epoch_ = epoch;
  }
  return order_.data() + (step % per_epoch_) * batch_;
}

void use_train_schedule(TrainLoopSpec& spec, const TrainSchedule& schedule, int64_t batches_per_epoch) {
  spec.iterations = schedule.total_iterations(batches_per_epoch);
  spec.checkpoint_every = schedule.checkpoint_every;
  spec.log_every = schedule.log_every;
  spec.optimizer.kind = OptimizerKind::kAdamW;
  spec.optimizer.amsgrad = false;
  spec.optimizer.weight_decay = schedule.weight_decay;
  spec.learning_rate = [schedule, batches_per_epoch](int64_t step) {
    return schedule.learning_rate_at(step, batches_per_epoch);
  };
}

TrainLoopResult run_train_loop(TrainLoopSpec& spec, const std::string& out_dir, bool resume) {
  const std::string& name = spec.name;
  const std::string& label = spec.label;
  const std::string ckpt_path = out_dir + "/" + name + ".ckpt";
  const std::string csv_path = out_dir + "/" + name + "_loss.csv";
  const int64_t total = spec.iterations;
  if (total < 1 || spec.log_every < 1 || spec.checkpoint_every < 1) fail("{}: iterations, log and checkpoint intervals must be positive", label);
  // Data parallel (train/torch/distributed.h): the step's loss terms ride
  // behind the gradients in one all-reduce; only rank 0 touches the files.
  ProcessGroup& group = process_group();
  const size_t nt = spec.terms.size();
  FlatParameters flat(spec.parameters, group.distributed() ? nt : 0);
  FusedOptimizer opt(spec.optimizer, flat.size());
  Random rng(spec.seed);
  std::vector<std::string> columns = {"step", "lr", "loss"};
  columns.insert(columns.end(), spec.terms.begin(), spec.terms.end());
  std::vector<float> log;
  int64_t step = 0;
  if (group.is_root() && resume && std::filesystem::exists(ckpt_path)) {
    const Checkpoint c = load_checkpoint(ckpt_path);
    if (c.network != name) fail("{}: a checkpoint of '{}', expected '{}'", ckpt_path, c.network, name);
    if (c.signature != spec.signature) {
      fail("{}: written under other settings or data; refusing to resume.\n  checkpoint: {}\n  now:        {}", ckpt_path,
           c.signature, spec.signature);
    }
    if (c.log_columns != columns) fail("{}: its loss log has other columns", ckpt_path);
    if (c.optimizer != spec.optimizer.kind) fail("{}: written with optimizer {}", ckpt_path, optimizer_kind_name(c.optimizer));
    try {
      flat.set_values(c.parameters);
      opt.set_state(c.optimizer_state);
    } catch (const Error& e) {
      fail("{}: {}", ckpt_path, e.what());
    }
    if (!rng.set_state(c.rng_state)) fail("{}: corrupt RNG state", ckpt_path);
    step = c.step;
    log = c.log;
    if (step > total) fail("{}: already at step {}, past the {} iterations asked for", ckpt_path, step, total);
    spdlog::info("{}: resuming from {} at step {}", label, ckpt_path, step);
  }
  if (group.distributed()) {
    // Every rank starts from rank 0's weights, optimizer state, step and batch
    // RNG (a checkpoint holds no rank state, so any world size may resume it).
    const std::string what = label + ": start: broadcast of rank 0's state";
    int64_t start[2] = {step, static_cast<int64_t>(step > 0 || !log.empty())};
    group.broadcast(start, sizeof start, what);
    step = start[0];
    if (start[1] != 0) {
      std::string rng_state = rng.state();
      OptimizerState st = opt.state();
      group.broadcast(rng_state, what);
      group.broadcast(&st.step, sizeof st.step, what);
      group.broadcast(st.m, what);
      group.broadcast(st.v, what);
      group.broadcast(st.vmax, what);
      if (!group.is_root()) {
        if (!rng.set_state(rng_state)) fail("{}: corrupt RNG state from rank 0", what);
        opt.set_state(std::move(st));
      }
    }
    group.broadcast(flat.values(), flat.size() * sizeof(float), what);
  }
  const int64_t first_step = step;
  auto save = [&] {
    if (!group.is_root()) return;
    Checkpoint c;
    c.network = name;
    c.signature = spec.signature;
    c.step = step;
    c.rng_state = rng.state();
    c.parameters = flat.copy_values();
    c.optimizer = spec.optimizer.kind;
    c.optimizer_state = opt.state();
    c.buffers = spec.buffers;
    c.log_columns = columns;
    c.log = log;
    save_checkpoint(ckpt_path, c);
    const std::string csv = csv_text(columns, log);
    write_file_atomic(csv_path, csv);
  };
  std::vector<double> sums(nt, 0.0);
  std::vector<float> term_values(nt);
  int64_t in_row = 0;
  Progress progress(label, total, "it");
  progress.set_done(step);
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  double t_forward = 0.0, t_backward = 0.0, t_update = 0.0, t_allreduce = 0.0;
  const float inv_world = 1.0f / static_cast<float>(group.world_size());
  auto seconds_since = [](Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); };
  while (step < total) {
    auto tick = Clock::now();  // the gradient is zero here: the update consumes it
    const Tensor terms = spec.step(rng, step);
    const Tensor local = terms.detach().contiguous();
    std::copy_n(local.data_ptr<float>(), nt, term_values.data());
    t_forward += seconds_since(tick);
    tick = Clock::now();
    if (spec.backward) {
      spec.backward();
    } else {
      terms.sum().backward();
    }
    t_backward += seconds_since(tick);
    // Each rank's terms and gradient are means over its equal shard of the
    // global batch: their average over the ranks is the global batch's.
    const float* v = term_values.data();
    if (group.distributed()) {
      tick = Clock::now();
      std::copy_n(v, nt, flat.extra());
      const size_t n = flat.size() + nt;
      group.allreduce_sum(flat.grads(), n, fmt::format("{}: step {}: gradient all-reduce", label, step + 1));
      float* g = flat.grads();
      for (size_t i = 0; i < n; ++i) g[i] *= inv_world;
      v = flat.extra();
      t_allreduce += seconds_since(tick);
    }
    for (size_t t = 0; t < nt; ++t) {
      if (!std::isfinite(v[t])) {
        fail("{}: step {}: loss term '{}' is {}; training stopped. The last good checkpoint is {} (step {})", label,
             step + 1, spec.terms[t], v[t], std::filesystem::exists(ckpt_path) ? ckpt_path : std::string("(none yet)"),
             std::filesystem::exists(ckpt_path) ? load_checkpoint(ckpt_path).step : 0);
      }
      sums[t] += v[t];
    }
    tick = Clock::now();
    const float lr = spec.learning_rate(step);
    opt.step(flat.values(), flat.grads(), lr);
    t_update += seconds_since(tick);
    ++step;
    ++in_row;
    if (step % spec.log_every == 0 || step == total) {
      double loss = 0.0;
      for (double s : sums) loss += s / in_row;
      log.push_back(static_cast<float>(step));
      log.push_back(lr);
      log.push_back(static_cast<float>(loss));
      std::string detail = fmt::format("loss {:.4g}", loss);
      for (size_t t = 0; t < nt; ++t) {
        log.push_back(static_cast<float>(sums[t] / in_row));
        detail += fmt::format(" {} {:.3g}", spec.terms[t], sums[t] / in_row);
      }
      progress.set_detail(detail);
      std::fill(sums.begin(), sums.end(), 0.0);
      in_row = 0;
    }
    if (step % spec.checkpoint_every == 0 || step == total) save();
    progress.add(1);
  }
  progress.finish();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  TrainLoopResult r;
  r.iterations = step - first_step;
  r.seconds = secs;
  if (r.iterations > 0) {
    const double per = 1e3 / static_cast<double>(r.iterations);
    r.ms_per_iteration = secs * per;
    r.ms_forward = t_forward * per;
    r.ms_backward = t_backward * per;
    r.ms_update = t_update * per;
    r.ms_allreduce = t_allreduce * per;
  }
  const size_t nc = columns.size();
  if (log.size() >= nc) {
    r.first_loss = log[2];
    r.final_loss = log[log.size() - nc + 2];
  }
  return r;
}


}  // namespace trajaug
