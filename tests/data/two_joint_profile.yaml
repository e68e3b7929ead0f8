# A profile for the two-joint test skeleton of tests/cli/test_cli.cpp (Hips -> Leg).
name: two_joint
units_to_m: 0.01
roles:
  hips: Hips
  root_position: Hips
  root_direction: Hips
  root_direction_axis: [0, 0, 1]
  left_foot: Leg
  right_foot: Leg
  left_toe: Leg
  right_toe: Leg
contacts:
  - {joint: Leg, height_m: 0.05, detect: true}
