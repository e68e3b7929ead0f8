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
# Foot-skating thresholds (Eq. 5) are measured from the imported source: the
# floor and each foot joint's planted height from its velocity-detected
# contacts, capped below the swinging foot (docs/DECISIONS.md "Foot-skating
# thresholds that fit the skeleton"). The old hand-set 3.5 / 10 cm counted
# most swing frames of real CMU captures as contacts (FS 0.064 m/frame on the
# Xia takes; calibrated: 0.014). height_m below is only the fallback for a
# joint with too few planted frames to measure (a take under ~1 s): what
# calibration finds on the three Xia takes together, rounded.
contact_thresholds: calibrate
contact_calibration: {floor_percentile: 5, planted_percentile: 95, margin_m: 0.01, swing_speed_mps: 1.0,
                      swing_percentile: 5, min_planted_frames: 30}
contacts:
  - {joint: LeftToeBase, height_m: 0.012, detect: true}
  - {joint: RightToeBase, height_m: 0.012, detect: true}
  - {joint: LeftFoot, height_m: 0.048}
  - {joint: RightFoot, height_m: 0.048}
mirror:
  prefixes: [Left, Right, L, R]
contact_detection: {speed_mps: 0.15, filter_frames: 6}
root_smoothing: {position_s: 0.5, direction_s: 1.0}
gait_labels: {idle_below_mps: 0.3, run_above_mps: 2.6, forward_within_deg: 45, backward_beyond_deg: 135}
