#pragma once
// Training the phase-based MANN (`trajaug train mann`): gating network over the
// phase manifold, 8 experts of a 3-layer ELU motion network with dropout,
// loss = L1 on normalised outputs + 0.1 foot skating + 0.001 bone length,
// AdamW with cosine warm restarts (docs/TRAINING.md). LibTorch-free header;
// train_mann() exists only in builds with LibTorch.
//
// Output folder: mann.bin (the run-time net, models/mann.h), mann.ckpt,
// mann_loss.csv.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/database.h"
#include "train/train_schedule.h"

namespace trajaug {

class YamlMap;

struct MannTrainOptions {
  int experts = 8;
  int gating_hidden = 128;
  std::vector<int> hidden = {512, 512};  // three motion layers
  float dropout = 0.3f;
  // Epochs, batches, AdamW with cosine warm restarts, checkpoint and log
  // intervals (train/train_schedule.h): the paper's 250 epochs at lr 1e-3,
  // batch 32, weight decay 1e-4, restarts after 10 epochs, each next 2x longer.
  TrainSchedule schedule = [] {
    TrainSchedule s;
    s.epochs = 250;
    s.learning_rate = 1e-3f;
    s.checkpoint_every = 5000;
    s.log_every = 100;
    return s;
  }();
  float foot_skating_weight = 0.1f;
  float bone_length_weight = 0.001f;
  // Training-side robustness (issue 11): the run-time controller feeds the
  // net its own predictions, so it must cope with inputs a little off the
  // data. Each batch (deterministic in the step) perturbs, before the
  // network sees them:
  //  - the gating input: each sample's phase channel c is rotated by
  //    N(0, gating_phase_noise) cycles and its amplitude scaled by
  //    exp(N(0, gating_amplitude_noise)), the same for the 13 window samples
  //    (a phase that runs a little ahead or behind, a stride a little larger);
  //  - the pose input: N(0, pose_noise) added to each normalised pose column.
  // 0 disables each. The defaults are the measured ones of
  // docs/DECISIONS.md ("MANN training for its own feedback").
  float gating_phase_noise = 0.05f;
  float gating_amplitude_noise = 0.3f;
  float pose_noise = 0.0f;
  // > 1: each batch item is a run of this many consecutive frames; the net
  // predicts them one after another, fed its own predicted pose (as at run
  // time; the gradient flows through the feedback), and the loss is the mean
  // over the run. 1: teacher forcing (each pair alone, the paper's). Costs K
  // forward and backward passes per iteration.
  // An epoch is as many predictions as there are pairs: with rollouts of K
  // frames, pairs / (batch_size K) iterations, so `epochs` means the same
  // amount of data for any K.
  int rollout_frames = 4;
  uint64_t seed = 1234;
  int threads = 1;
  // Learning-curve snapshots: for each fraction f in (0, 1), the net after
  // round(f x iterations) updates is written to OUT/snapshot_dir(f)/mann.bin
  // (not part of the signature: they do not change the weights). A resumed
  // run writes only the snapshots still ahead of it.
  std::vector<double> snapshot_fractions;

  // Section `mann:` with keys experts, gating_hidden, width, layers, dropout,
  // the schedule's (epochs, iterations, batch_size, learning_rate,
  // weight_decay, restart_epochs, restart_mult, checkpoint_every, log_every),
  // foot_skating_weight, bone_length_weight, gating_phase_noise,
  // gating_amplitude_noise, pose_noise, rollout_frames, seed.
  static MannTrainOptions from_yaml(const YamlMap& m, MannTrainOptions defaults);
  void validate() const;
  std::string signature() const;
};

// "p25" for 0.25: the folder of a learning-curve snapshot (MANN and LMM).
std::string snapshot_dir(double fraction);

struct MannTrainReport {
  int64_t iterations = 0;   // done in this call
  int64_t total_iterations = 0;
  double epochs = 0.0;      // total_iterations in epochs (see rollout_frames)
  double first_loss = 0.0, final_loss = 0.0, ms_per_iteration = 0.0;
  int pairs = 0;
};

MannTrainReport train_mann(const MotionDatabase& db, const MannTrainOptions& options, const std::string& out_dir,
                           bool resume);

}  // namespace trajaug
