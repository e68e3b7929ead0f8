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
#include "train/train_schedule.h"

namespace trajaug {

class YamlMap;

struct PhaseOptions {
  int channels = 5;         // C latent curves / phase channels
  float window_s = 2.0f;    // the window, centred on the frame
  float sample_fps = 30.0f; // the window's sampling rate (a stride over the database's frames)
  // Epochs over the frames, batches, AdamW with cosine warm restarts,
  // checkpoint and log intervals (train/train_schedule.h): 30 epochs at lr
  // 1e-4, batch 32, weight decay 1e-4, restarts after 10 epochs, each next 2x
  // longer; a checkpoint every 1000 iterations, a loss row every 50.
  TrainSchedule schedule = [] {
    TrainSchedule s;
    s.epochs = 30;
    s.learning_rate = 1e-4f;
    s.checkpoint_every = 1000;
    s.log_every = 50;
    return s;
  }();
  uint64_t seed = 1234;
  int threads = 1;

  // Section `phases:` with keys channels, window_s, sample_fps, the
  // schedule's (epochs, iterations, batch_size, learning_rate, weight_decay,
  // restart_epochs, restart_mult, checkpoint_every, log_every), seed.
  static PhaseOptions from_yaml(const YamlMap& m, PhaseOptions defaults);
  void validate() const;
  int stride(float fps) const;           // database frames between samples (>= 1)
  int window_samples(float fps) const;   // odd
  std::string signature() const;
};

struct PhaseReport {
  int64_t iterations = 0;  // done in this call
  int64_t total_iterations = 0;
  double epochs = 0.0;     // total_iterations in epochs over the frames
  double first_loss = 0.0, final_loss = 0.0, ms_per_iteration = 0.0;
};

// Trains in `work_dir` (pae.ckpt, pae_loss.csv; `resume` continues from the
// checkpoint) and labels every frame of `db` (db.phases replaced).
PhaseReport label_phases(MotionDatabase& db, const PhaseOptions& options, const std::string& work_dir, bool resume);

}  // namespace trajaug
