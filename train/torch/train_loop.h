#pragma once
// The training loop every trainer shares: batches from a step function, the
// fused optimizer over one flat buffer, a learning-rate schedule, the loss log,
// atomic checkpoints every N iterations and at the end, bit-identical resume,
// the non-finite-loss guard, progress with the loss terms, and per-phase
// timing. A trainer supplies the parameters, the loss terms of one batch and
// a signature of everything that shapes the weights.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "motion/random.h"
#include "train/checkpoint.h"
#include "train/optimizer.h"
#include "train/train_schedule.h"

namespace trajaug {

struct TrainLoopSpec {
  std::string name;        // file stem (NAME.ckpt, NAME_loss.csv) and progress label
  std::string label;       // progress/log prefix, e.g. "lmm stepper"
  std::string signature;   // a resume must match it
  int64_t iterations = 0;  // total, counting those a checkpoint already did
  int64_t checkpoint_every = 1000;
  int log_every = 100;
  uint64_t seed = 0;  // of the batch RNG stream
  OptimizerOptions optimizer;
  std::function<float(int64_t)> learning_rate;  // of the step (0-based)
  std::vector<std::string> terms;
  std::vector<torch::Tensor> parameters;
  std::vector<NamedBuffer> buffers;  // saved with the checkpoint (normalisation)
  // The weighted loss terms [terms] of one batch; the loop sums and backprops.
  std::function<torch::Tensor(Random&, int64_t step)> step;
  // When set, the trainer computes the gradient of the summed terms itself:
  // the loop calls this after `step` instead of terms.sum().backward(), and
  // it adds dL/dparameter to the parameters' .grad (views into the flat
  // gradient buffer). `step` then returns the terms without a graph.
  std::function<void()> backward;
};

struct TrainLoopResult {
  int64_t iterations = 0;  // done in this call
  double first_loss = 0.0, final_loss = 0.0;  // first and last loss-log rows
  double seconds = 0.0, ms_per_iteration = 0.0;
  double ms_forward = 0.0, ms_backward = 0.0, ms_update = 0.0;
  double ms_allreduce = 0.0;  // data parallel: the gradient all-reduce (0 in one process)
};

// Epoch-based batches that a resume continues exactly: epoch e visits the
// items in the order of a Fisher-Yates shuffle seeded by mix_seed(seed,
// stream + e), so the batch of a step is a function of the step alone.
class EpochOrder {
 public:
  EpochOrder(int64_t items, int batch, uint64_t seed, uint64_t stream);
  int64_t batches_per_epoch() const { return per_epoch_; }
  // The `batch` item indices of training step `step`.
  const int64_t* batch(int64_t step);

 private:
  int batch_;
  int64_t per_epoch_;
  uint64_t seed_, stream_;
  std::vector<int64_t> order_;
  int64_t epoch_ = -1;
};

// The PAE's and MANN's schedule for epochs of `batches_per_epoch` batches:
// the iteration count (schedule.iterations, else that many epochs), the
// checkpoint and log intervals, and AdamW (no AMSGrad) with the schedule's
// weight decay under cosine annealing with warm restarts
// (TrainSchedule::learning_rate_at). The batch RNG seed is the trainer's.
void use_train_schedule(TrainLoopSpec& spec, const TrainSchedule& schedule, int64_t batches_per_epoch);

// Trains in `out_dir`; with `resume`, continues from OUT/NAME.ckpt when it
// exists. Data parallel under process_group() (train/torch/distributed.h):
// `step` computes the means over this rank's shard of the global batch; the
// loop starts every rank from rank 0's state, averages the gradient and the
// terms over the ranks before the update, and only rank 0 reads and writes
// OUT/NAME.ckpt and the loss log. Throws Error on a non-finite loss (naming the step and term) and on
// a checkpoint of other settings.
TrainLoopResult run_train_loop(TrainLoopSpec& spec, const std::string& out_dir, bool resume);

}  // namespace trajaug
