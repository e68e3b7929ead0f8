# CMU-style skeletons (as in the Xia style captures of shared/reference/xia-bvh):
# 31 joints, lengths in the CMU unit (1/0.45 inch = 0.056444 m), rest offsets in
# a world-aligned T-pose facing +Z, 120 Hz.
name: cmu
units_to_m: 0.056444
time_scale: 1.0
roles:
  hips: Hips
  root_position: Spine1
  root_direction: Hips
  root_direction_axis: [0, 0, 1]
  left_foot: LeftFoot
  right_foot: RightFoot
  left_toe: LeftToeBase
  right_toe: RightToeBase
contacts:
  - {joint: LeftToeBase, height_m: 0.035, detect: true}
  - {joint: RightToeBase, height_m: 0.035, detect: true}
  - {joint: LeftFoot, height_m: 0.10}
  - {joint: RightFoot, height_m: 0.10}
mirror:
  prefixes: [Left, Right, L, R]
contact_detection: {speed_mps: 0.15, filter_frames: 6}
root_smoothing: {position_s: 0.5, direction_s: 1.0}
gait_labels: {idle_below_mps: 0.3, run_above_mps: 2.6, forward_within_deg: 45, backward_beyond_deg: 135}
