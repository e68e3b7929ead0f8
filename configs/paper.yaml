# paper: LaFAN1 (walk1, run1, pushAndStumble1 of subject 5, mirrored; import with
# --profile lafan1). The augmented dataset is a balanced part plus a
# forward-biased part plus the original data (section 5.1).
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
  size_multiplier: 10.0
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
  #   - name: balanced
  #     fraction: 0.5
  #     class_weights: {idle_forward: 1, idle_strafe: 1, walk_forward: 1, walk_strafe: 1, run_forward: 1, run_strafe: 1}
  #   - name: forward
  #     fraction: 0.5
  #     class_weights: {idle_forward: 1, idle_strafe: 0, walk_forward: 1, walk_strafe: 0, run_forward: 1, run_strafe: 0}
lmm:
  # DESIGN.md / the paper: compressor 5, decompressor 3, stepper 4, projector 6
  # hidden layers of 512; latent 32; RAdam, lr 1e-3 x 0.99 every 1000 iterations.
  preset: paper
  optimizer: radam
  learning_rate: 0.001
  lr_decay: 0.99
  lr_decay_every: 1000
  batch_size: 32
  iterations: {decompressor: 500000, stepper: 500000, projector: 500000}
  log_every: 100
  checkpoint_every: 10000
phases:
  # DeepPhase: 5 channels over a 2 s window; AdamW with cosine warm restarts.
  channels: 5
  window_s: 2.0
  epochs: 30
  learning_rate: 0.0001
  weight_decay: 0.0001
  restart_epochs: 10
  restart_mult: 2.0
mann:
  # Section 4.2.1: gating 128 over 8 experts, 3 layers of 512, ELU, dropout 0.3;
  # L1 + 0.1 foot skating + 0.001 bone length; AdamW with warm restarts, lr 1e-3,
  # batch 32, 250 epochs.
  experts: 8
  gating_hidden: 128
  width: 512
  layers: 3
  dropout: 0.3
  epochs: 250
  batch_size: 32
  learning_rate: 0.001
  weight_decay: 0.0001
  restart_epochs: 10
  restart_mult: 2.0
  foot_skating_weight: 0.1
  bone_length_weight: 0.001
reproduce:
  # trajaug --config configs/paper.yaml reproduce --source-bvh LAFAN1_DIR --profile lafan1 --out DIR
  # The paper's sizes (epochs, not an iteration budget) and its two test sets
  # plus the forward-running one and the held-out recordings.
  seeds: [1]
  controllers: [mann, lmm]
  test_sets: [walk, strafe, run, recorded-walk, recorded-run]
  recorded_walk: ../data/holden-lmm/simulation_walk.bin
  recorded_run: ../data/holden-lmm/simulation_run.bin
  manual_mirror: true
