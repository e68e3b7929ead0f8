#pragma once
// DeepPhase phases for a motion database (`trajaug phases`): trains the
// periodic autoencoder (models/torch/pae.h) on centred windows of root-local
// joint velocities, then writes each frame's phase, frequency, amplitude,
// offset and phase manifold per channel into the database (db.phases).
// LibTorch-free header; label_phases() exists only in builds with LibTorch.

#include <cstdint>
#include <string>

#include "motion/database.h"
#include "train/optimizer.h"

namespace trajaug {

class YamlMap;

struct PhaseOptions {
  int channels = 5;         // C latent curves / phase channels
  float window_s = 2.0f;    // the window, centred on the frame
  float sample_fps = 30.0f; // the window's sampling rate (a stride over the database's frames)
  int epochs = 30;
  // > 0: train exactly this many batches instead of `epochs` passes (one
  // budget for datasets of different sizes); the cosine schedule is then one
  // decay over the run (no warm restarts).
  int64_t iterations = 0;
  int batch_size = 32;
  float learning_rate = 1e-4f;
  float weight_decay = 1e-4f;
  int restart_epochs = 10;  // cosine warm restarts: the first period, in epochs
  float restart_mult = 2.0f;  // each period this much longer than the last
  int64_t checkpoint_every = 1000;
  int log_every = 50;
  uint64_t seed = 1234;
  int threads = 1;

  // Section `phases:` with keys channels, window_s, sample_fps, epochs, iterations, batch_size,
  // learning_rate, weight_decay, restart_epochs, restart_mult,
  // checkpoint_every, log_every, seed.
  static PhaseOptions from_yaml(const YamlMap& m, PhaseOptions defaults);
  void validate() const;
  int stride(float fps) const;           // database frames between samples (>= 1)
  int window_samples(float fps) const;   // odd
  std::string signature() const;
};

// Cosine annealing with warm restarts (SGDR): lr0/2 (1 + cos(pi t / P_i)),
// periods P_0 = first iterations, P_{i+1} = mult P_i. Stateless.
float cosine_restart_lr(float lr0, int64_t step, int64_t first_period, float mult);

struct PhaseReport {
  int64_t iterations = 0;
  double first_loss = 0.0, final_loss = 0.0, ms_per_iteration = 0.0;
};

// Trains in `work_dir` (pae.ckpt, pae_loss.csv; `resume` continues from the
// checkpoint) and labels every frame of `db` (db.phases replaced).
PhaseReport label_phases(MotionDatabase& db, const PhaseOptions& options, const std::string& work_dir, bool resume);

}  // namespace trajaug
