# stages_mini: configs/tiny.yaml with smaller budgets (half the capture, no
# mirror, 60 LMM iterations, 1 MANN epoch, 0.05 PAE epochs, one test set, the
# walk recording only), for the tests that run the whole chain twice: the plan
# and --stage path against the single run (tests/cli/test_cli.cpp) and the
# chain through a real local Slurm (tests/slurm/run_slurm_test.sh). Every stage
# kind of the tiny chain is here (source, Manual, TrajAug, phases, MANN with a
# snapshot, LMM with a learning-curve stage, evaluation of mann, lmm and mm).
# Made from configs/tiny.yaml with:
#   sed -e 's#\.\./data/#../../data/#' -e 's/minutes: 1.0/minutes: 0.5/' \
#     -e 's/mirror: true/mirror: false/' -e 's/: 300/: 60/g' \
#     -e 's/epochs: 0.7/epochs: 0.05/' -e 's/  epochs: 3/  epochs: 1/; s/restart_epochs: 3/restart_epochs: 1/' \
#     -e 's/\[walk, strafe, run\]/[walk]/' -e '/recorded_run:/d' -e 's/coverage_samples: 2000/coverage_samples: 500/' \
#     configs/tiny.yaml | sed 1d   (and this comment on top)
synth:
  seed: 1
  minutes: 0.5
  standing_take_s: 8.0
import:
  fps: 60
  mirror: false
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
  iterations: {decompressor: 60, stepper: 60, projector: 60}
  log_every: 10
  checkpoint_every: 100
phases:
  # The same number of epochs for every dataset, one cosine decay over the run.
  epochs: 0.05
  restart_epochs: 0.05
  learning_rate: 0.001
  log_every: 20
mann:
  # Narrow experts and a few epochs: the mechanics in CI.
  width: 128
  epochs: 1
  restart_epochs: 1
  log_every: 20
  checkpoint_every: 1000
reproduce:
  # The whole chain of `trajaug reproduce` in a few minutes (a CI test checks
  # that every cell of the table is finite). Paths are relative to this file.
  seeds: [1]
  controllers: [mann, lmm, mm]
  test_sets: [walk]
  recorded_walk: ../../data/holden-lmm/simulation_walk.bin
  manual_mirror: false
  coverage_samples: 500
  # The learning curve's mechanics: every net also after half its budget.
  budget_fractions: [0.5, 1.0]
