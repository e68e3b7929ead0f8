#pragma once
// Training the four Learned Motion Matching networks (Holden et al. 2020) on a
// motion database: compressor + decompressor on two-frame windows, then the
// stepper on 20-frame rollouts, then the projector on noisy queries with the
// nearest neighbour as target (docs/TRAINING.md has the losses). This header
// is LibTorch-free; train_lmm() lives in train/torch/ and exists only in
// builds with LibTorch (TRAJAUG_WITH_TORCH).
//
// Outputs in the folder (the layout of shared/reference/holden-lmm, so
// load_lmm_nets() and the reference demo read it): decompressor.bin,
// stepper.bin, projector.bin (nnet .bin), features_norm.txt, features.bin,
// latent.bin; plus NET.ckpt checkpoints and NET_loss.csv loss logs.

#include <cstdint>
#include <string>
#include <vector>

#include "models/lmm_architecture.h"
#include "motion/database.h"
#include "train/optimizer.h"

namespace trajaug {

class YamlMap;

enum class LmmNetwork { kDecompressor, kStepper, kProjector };  // the decompressor trains with the compressor
const char* lmm_network_name(LmmNetwork n);
LmmNetwork parse_lmm_network(const std::string& name, const std::string& where);

struct LmmTrainOptions {
  std::string preset = "paper";
  LmmArchitecture architecture = LmmArchitecture::preset("paper");
  OptimizerOptions optimizer;  // RAdam (the paper); `adamw` + amsgrad is the reference's
  StepDecaySchedule schedule;  // 1e-3 x 0.99 every 1000 iterations
  int batch_size = 32;
  int64_t iterations[3] = {500000, 500000, 500000};  // per LmmNetwork
  int64_t checkpoint_every = 10000;
  int log_every = 100;  // loss-log rows average this many iterations
  int stepper_window = 20;
  uint64_t seed = 1234;
  int threads = 1;  // LibTorch intra-op threads (1 is fastest here; docs/PERFORMANCE.md)

  // Section `lmm:` with keys preset, width, latent, layers {compressor,
  // decompressor, stepper, projector}, optimizer, learning_rate, lr_decay,
  // lr_decay_every, weight_decay, amsgrad, batch_size, iterations
  // {decompressor, stepper, projector}, checkpoint_every, log_every,
  // stepper_window, seed.
  static LmmTrainOptions from_yaml(const YamlMap& m, LmmTrainOptions defaults);
  void validate() const;
  // Everything that shapes the weights of `net` (not the iteration count or
  // the checkpoint interval, so a run can be extended and resumed).
  std::string signature(LmmNetwork net) const;
};

struct LmmTrainReport {
  LmmNetwork network = LmmNetwork::kDecompressor;
  int64_t iterations = 0;   // done in this call
  double first_loss = 0.0;  // mean of the first loss-log row
  double final_loss = 0.0;  // mean of the last loss-log row
  double seconds = 0.0;
  double ms_per_iteration = 0.0;
  // Where an iteration's time goes: batch + forward + losses, backward, update.
  double ms_forward = 0.0, ms_backward = 0.0, ms_update = 0.0;
  double ms_allreduce = 0.0;  // data parallel (docs/DISTRIBUTED.md): the gradient all-reduce
};

// Trains `only` (or all three in order when empty) into `out_dir`. With
// `resume`, a network whose checkpoint exists continues from it (refusing one
// written under another signature). Throws Error on bad input and on a
// non-finite loss (naming the step and the term; the last checkpoint is kept).
std::vector<LmmTrainReport> train_lmm(const MotionDatabase& db, const LmmTrainOptions& options,
                                      const std::string& out_dir, const std::vector<LmmNetwork>& only, bool resume);

}  // namespace trajaug
