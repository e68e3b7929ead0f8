# tiny: the whole chain in about a minute of CPU, for tests and CI (every
# stage kind; the tests that run it twice, the stage-by-stage and the Slurm
# chain among them, use it as it is).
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
  # The reference nets' shapes, a hundred iterations: the mechanics in CI.
  preset: holden
  iterations: {decompressor: 100, stepper: 100, projector: 100}
  log_every: 10
  checkpoint_every: 100
phases:
  # The same number of epochs for every dataset, one cosine decay over the run.
  epochs: 0.1
  restart_epochs: 0.1
  learning_rate: 0.001
  log_every: 20
mann:
  # Narrow experts and a few epochs: the mechanics in CI.
  width: 128
  epochs: 3
  restart_epochs: 3
  log_every: 20
  checkpoint_every: 1000
reproduce:
  # The whole chain of `trajaug reproduce` in a few minutes (a CI test checks
  # that every cell of the table is finite). Paths are relative to this file.
  seeds: [1]
  controllers: [mann, lmm, mm]
  test_sets: [walk, strafe, run]
  recorded_walk: ../data/holden-lmm/simulation_walk.bin
  recorded_run: ../data/holden-lmm/simulation_run.bin
  manual_mirror: false
  coverage_samples: 500
  # The learning curve's mechanics: every net also after half its budget.
  budget_fractions: [0.5, 1.0]
