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
