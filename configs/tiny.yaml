# tiny: the whole chain in seconds, for tests and CI.
synth:
  seed: 1
  minutes: 1.0
  standing_take_s: 8.0
import:
  fps: 60
  mirror: true
controls:
  window_min_frames: 120
  window_max_frames: 600
augment:
  seed: 1
  size_multiplier: 1.0
  segment_frames: 1800
lmm:
  # The reference nets' shapes, a few hundred iterations: the mechanics in CI.
  preset: holden
  iterations: {decompressor: 300, stepper: 300, projector: 300}
  log_every: 10
  checkpoint_every: 100
phases:
  epochs: 3
  restart_epochs: 3
  learning_rate: 0.001
  log_every: 20
mann:
  # Narrow experts and a few epochs: the mechanics in CI.
  width: 128
  epochs: 6
  restart_epochs: 6
  log_every: 20
  checkpoint_every: 1000
