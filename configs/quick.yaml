# quick: what scripts/run.sh runs on the embedded procedural capture.
synth:
  seed: 1
  minutes: 8.0
import:
  fps: 60
  mirror: true
controls:
  w: 1.0
  window_min_frames: 120
  window_max_frames: 1200
motion_matching:
  search_interval_s: 0.1
  inertialization_halflife_s: 0.1
augment:
  seed: 1
  size_multiplier: 5.0
  include_original: true
  segment_frames: 7200
  # What the windows ask for is decided by what the source lacks: source +
  # synthesized frames approach uniform directions of travel within walk and
  # run, with these gait shares (docs/AUGMENTATION.md). The paper's fixed mix
  # is `sampling: parts` with the parts below uncommented.
  sampling: coverage
  target:
    direction_bins: 12
    gait_shares: {idle: 0.1, walk: 0.45, run: 0.45}
  # parts:
  #   # The paper composes a fully balanced part and a forward-biased part (section 5.1).
  #   - name: balanced
  #     fraction: 0.6
  #     class_weights: {idle_forward: 1, idle_strafe: 1, walk_forward: 1, walk_strafe: 1, run_forward: 1, run_strafe: 1}
  #   - name: forward
  #     fraction: 0.4
  #     class_weights: {idle_forward: 1, idle_strafe: 0, walk_forward: 1, walk_strafe: 0, run_forward: 1, run_strafe: 0}
lmm:
  # The reference nets' shapes, trained briefly (docs/TRAINING.md has the rates).
  preset: holden
  optimizer: radam
  iterations: {decompressor: 10000, stepper: 5000, projector: 5000}
  log_every: 100
  checkpoint_every: 1000
phases:
  channels: 5
  window_s: 2.0
  # The same epochs for every dataset (TrajAug is 6x the source), one cosine
  # decay over the run: a quarter pass over each dataset's frames.
  epochs: 0.25
  restart_epochs: 0.25
  learning_rate: 0.001
mann:
  experts: 8
  width: 512
  # The same epochs for every dataset, one cosine decay: an epoch is as many
  # predictions as the dataset has pairs (runs of 8 frames fed their own
  # predicted pose; docs/TRAINING.md).
  epochs: 1.5
  restart_epochs: 1.5
  rollout_frames: 8
reproduce:
  # `scripts/run.sh`: Table 1 on the embedded procedural capture. Paths are
  # relative to this file.
  seeds: [1]
  controllers: [mann, lmm, mm]
  test_sets: [walk, strafe, run, recorded-walk, recorded-run]
  recorded_walk: ../data/holden-lmm/simulation_walk.bin
  recorded_run: ../data/holden-lmm/simulation_run.bin
  manual_mirror: true
  # The learning curve: every MANN and LMM also after a quarter and half of its budget.
  budget_fractions: [0.25, 0.5, 1.0]
