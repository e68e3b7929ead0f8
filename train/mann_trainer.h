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

namespace trajaug {

class YamlMap;

struct MannTrainOptions {
  int experts = 8;
  int gating_hidden = 128;
  std::vector<int> hidden = {512, 512};  // three motion layers
  float dropout = 0.3f;
  int epochs = 250;
  // > 0: train exactly this many batches instead of `epochs` passes (one
  // budget for datasets of different sizes); the cosine schedule is then one
  // decay over the run (no warm restarts).
  int64_t iterations = 0;
  int batch_size = 32;
  float learning_rate = 1e-3f;
  float weight_decay = 1e-4f;
  int restart_epochs = 10;
  float restart_mult = 2.0f;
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
  int rollout_frames = 4;
  int64_t checkpoint_every = 5000;
  int log_every = 100;
  uint64_t seed = 1234;
  int threads = 1;

  // Section `mann:` with keys experts, gating_hidden, width, layers, dropout,
  // epochs, iterations, batch_size, learning_rate, weight_decay, restart_epochs,
  // restart_mult, foot_skating_weight, bone_length_weight,
  // gating_phase_noise, gating_amplitude_noise, pose_noise, rollout_frames,
  // checkpoint_every,
  // log_every, seed.
  static MannTrainOptions from_yaml(const YamlMap& m, MannTrainOptions defaults);
  void validate() const;
  std::string signature() const;
};

struct MannTrainReport {
  int64_t iterations = 0;
  double first_loss = 0.0, final_loss = 0.0, ms_per_iteration = 0.0;
  int pairs = 0;
};

MannTrainReport train_mann(const MotionDatabase& db, const MannTrainOptions& options, const std::string& out_dir,
                           bool resume);

}  // namespace trajaug
