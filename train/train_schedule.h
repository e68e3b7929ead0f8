#pragma once
// The training schedule the epoch-based trainers share (the DeepPhase PAE,
// `phases:`, and MANN, `mann:`): how many batches, of what size, AdamW's
// learning rate and weight decay under cosine annealing with warm restarts
// (SGDR), and the checkpoint and loss-log intervals. One YAML reader, one
// validate(), one schedule (train/torch/train_loop.h use_train_schedule()).
// LibTorch-free.

#include <cstdint>
#include <string>

namespace trajaug {

class YamlMap;

struct TrainSchedule {
  // Passes over the shuffled items (fractions allowed: 0.5 is half the
  // items' worth of batches); every dataset gets the same number.
  double epochs = 30.0;
  // > 0: train exactly this many batches instead of `epochs` passes (one
  // budget for datasets of different sizes); the cosine schedule is then one
  // decay over the run (no warm restarts).
  int64_t iterations = 0;
  int batch_size = 32;
  float learning_rate = 1e-4f;
  float weight_decay = 1e-4f;  // AdamW's, decoupled
  double restart_epochs = 10.0;  // cosine warm restarts: the first period, in epochs
  float restart_mult = 2.0f;   // each period this much longer than the last
  int64_t checkpoint_every = 1000;  // iterations
  int log_every = 50;               // loss-log rows average this many iterations

  // The keys read by from_yaml(), for the section's expect_keys list (which
  // names them with the section's own keys, so an unknown key's message lists
  // every key of the section).
  static constexpr const char* kKeys[] = {"epochs",       "iterations",       "batch_size", "learning_rate",
                                          "weight_decay", "restart_epochs",   "restart_mult",
                                          "checkpoint_every", "log_every"};

  // Reads the keys of kKeys from `m` (a `phases:` or `mann:` section; absent
  // keys keep `defaults`), each range-checked with an error naming the file,
  // the key and its line: epochs [0.001, 2^20], iterations [0, 2^40],
  // batch_size [1, 2^16], learning_rate [1e-12, 10], weight_decay [0, 1],
  // restart_epochs [0.001, 2^20], restart_mult [1, 100], checkpoint_every
  // [1, 2^40], log_every [1, 2^24]. Other keys are the caller's.
  static TrainSchedule from_yaml(const YamlMap& m, TrainSchedule defaults);
  // Throws Error, prefixed by `who` ("mann", "phases"), naming the key and
  // the value when one is unusable (for schedules filled in code): counts and
  // intervals below 1, a negative iteration budget, a learning rate that is
  // not positive and finite, a weight decay outside [0, 1], a restart
  // multiplier below 1.
  void validate(const std::string& who) const;

  // With `batches_per_epoch` batches in an epoch: the iterations of the run
  // (`iterations`, else `epochs` epochs rounded to the nearest batch, at
  // least one), the first restart period in iterations and the period multiplier (with `iterations`, one period of
  // the whole run), and the learning rate of step `step` (0-based).
  int64_t total_iterations(int64_t batches_per_epoch) const;
  int64_t first_period(int64_t batches_per_epoch) const;
  float period_mult() const;
  float learning_rate_at(int64_t step, int64_t batches_per_epoch) const;
};

// Cosine annealing with warm restarts (SGDR): lr0/2 (1 + cos(pi t / P_i)),
// periods P_0 = first iterations, P_{i+1} = mult P_i. Stateless.
float cosine_restart_lr(float lr0, int64_t step, int64_t first_period, float mult);

}  // namespace trajaug
