#pragma once
// The inputs and outputs of the phase-based Mode-Adaptive Neural Network (paper
// section 4.2.1; DESIGN.md "MANN"), shared by the training data (from a
// database) and the run-time controller, so both encode the same vectors.
//
// Motion input X, in the current root (simulation bone) frame:
//   13 trajectory samples (6 past, current, 6 future, 10 frames apart):
//   position (x, z), facing direction (x, z), velocity (x, z)         78
//   the gait one-hot (6 classes: idle/walk/run x forward/strafe) per sample 78
//   the pose of bones 1..: position 3, two-column rotation 6, velocity 3   12 (J-1)
// Gating input G: the phase manifold (A sin 2 pi phi, A cos 2 pi phi) of the
// C channels at 13 samples 2 frames apart: the past and current from the
// phases themselves, the future extrapolated from the current frequency
// (phi + f t), so training and run time see the same kind of signal.
// Output Y, in the next frame's root frame:
//   the next pose (as the input pose)                                     12 (J-1)
//   the future trajectory, samples 1..6 (position, direction, velocity xz) 36
//   the root's motion to the next frame in the current root frame:
//   dx, dz (m) and dyaw (rad)                                              3
//   the next phase manifold (2C) and frequencies (C)                       3C
//   the next contacts (one per database contact joint)                     K

#include <array>
#include <vector>

#include "motion/math.h"

namespace trajaug {

struct MannLayout {
  int bones = 23;     // with the simulation bone
  int channels = 5;   // phase channels
  int contacts = 2;
  static constexpr int kSamples = 13, kPast = 6, kTrajectoryStride = 10, kPhaseStride = 2, kGaitClasses = 6;

  int pose_size() const { return 12 * (bones - 1); }
  int x_size() const { return kSamples * 6 + kSamples * kGaitClasses + pose_size(); }
  int g_size() const { return kSamples * 2 * channels; }
  int y_size() const { return pose_size() + kPast * 6 + 3 + 3 * channels + contacts; }
  // Output offsets.
  int y_trajectory() const { return pose_size(); }
  int y_root() const { return y_trajectory() + kPast * 6; }
  int y_phase() const { return y_root() + 3; }
  int y_contacts() const { return y_phase() + 3 * channels; }
};

// A pose in the root frame (bones 1..; index b = bone - 1).
struct MannPose {
  std::vector<Vec3> position, velocity;
  std::vector<Mat32> rotation;  // the first two columns of the rotation matrix
  void resize(int n) {
    position.assign(n, Vec3::Zero());
    velocity.assign(n, Vec3::Zero());
    rotation.assign(n, Mat32::Identity());
  }
};

// Everything X and G are built from, already in the current root frame.
struct MannInputState {
  std::array<Vec3, MannLayout::kSamples> traj_pos, traj_dir, traj_vel;  // y ignored
  std::array<int, MannLayout::kSamples> traj_gait{};                   // 0..5
  MannPose pose;
  std::vector<float> manifold;  // [sample * 2C + 2c + {0, 1}]
};

void encode_mann_input(const MannLayout& l, const MannInputState& s, float* x, float* g);

struct MannOutputState {
  MannPose pose;
  std::array<Vec3, MannLayout::kPast> traj_pos, traj_dir, traj_vel;  // samples 1..6
  float dx = 0, dz = 0, dyaw = 0;
  std::vector<float> manifold;   // [2C]
  std::vector<float> frequency;  // [C]
  std::vector<float> contacts;   // [K]
};

void encode_mann_output(const MannLayout& l, const MannOutputState& s, float* y);
void decode_mann_output(const MannLayout& l, const float* y, MannOutputState& s);

// The future gating samples: the manifold of channel phases advanced by
// frequency * seconds, at the current amplitude.
void extrapolate_manifold(const float* phase, const float* frequency, const float* amplitude, int channels,
                          float seconds, float* manifold2c);

}  // namespace trajaug
