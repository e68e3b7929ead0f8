# LaFAN1 (Ubisoft La Forge): 22 joints, centimetres, ZYX Euler, 30 Hz.
name: lafan1
units_to_m: 0.01
# The LMM reference speeds LaFAN1 up by 10% on import; set 1.1 to do the same.
time_scale: 1.0
roles:
  hips: Hips
  root_position: Spine2
  root_direction: Hips
  root_direction_axis: [0, 1, 0]   # the hips' local +Y points forward in LaFAN1
  left_foot: LeftFoot
  right_foot: RightFoot
  left_toe: LeftToe
  right_toe: RightToe
# The paper's foot-skating thresholds for LaFAN1 (section 5.2), kept exactly.
contact_thresholds: profile
contacts:
  - {joint: LeftToe, height_m: 0.022, detect: true}
  - {joint: RightToe, height_m: 0.022, detect: true}
  - {joint: LeftFoot, height_m: 0.087}
  - {joint: RightFoot, height_m: 0.087}
mirror:
  prefixes: [Left, Right]
contact_detection: {speed_mps: 0.15, filter_frames: 6}
root_smoothing: {position_s: 0.5, direction_s: 1.0}
gait_labels: {idle_below_mps: 0.3, run_above_mps: 2.6, forward_within_deg: 45, backward_beyond_deg: 135}
