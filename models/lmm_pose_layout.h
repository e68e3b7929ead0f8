#pragma once
// The layout of the Learned Motion Matching pose vector: the decompressor's
// output, and the local half of the compressor's input. One flat float vector,
// in this order (nb = num_bones - 1: the simulation bone's own motion is the
// root block, bones 1.. have a block each):
//
//   positions              3 nb   local (parent frame), metres
//   rotations              6 nb   the first two columns of the local rotation
//                                 matrix, row-major 3x2 per bone ("txy")
//   velocities             3 nb   parent frame, m/s
//   angular velocities     3 nb   parent frame, rad/s
//   root velocity          3      in the simulation bone's frame, m/s
//   root angular velocity  3      in the simulation bone's frame, rad/s
//   contacts               num_contacts   0/1 per contact joint (left, right toe)
//
// size() = 15 nb + 6 + num_contacts (338 for the reference's 23 bones and 2
// contacts). LibTorch-free: the run-time controller and the trainers share it.

#include <string>

namespace trajaug {

// A span [offset, offset + size) of the pose vector.
struct LmmPoseBlock {
  int offset = 0;
  int size = 0;
  int end() const { return offset + size; }
};

struct LmmPoseLayout {
  static constexpr int kPerBone = 3 + 6 + 3 + 3;  // position, txy, velocity, angular velocity
  static constexpr int kRoot = 3 + 3;             // root velocity, root angular velocity

  int num_bones = 0;     // simulation bone included
  int num_contacts = 2;  // the run-time controller reads 2 (left, right toe)

  // The layout of `bones` bones (simulation bone included). Throws Error
  // unless bones >= 2 and contacts >= 0.
  static LmmPoseLayout from_bones(int bones, int contacts = 2);
  // The layout whose size() is `size` (e.g. a decompressor's output count).
  // Throws Error naming the size, what a layout's size must be, and the
  // nearest valid sizes when `size` is none.
  static LmmPoseLayout from_size(int size, int contacts = 2);
  // Throws Error when num_bones < 2 or num_contacts < 0.
  void validate() const;

  int moving_bones() const { return num_bones - 1; }  // nb
  int size() const { return kPerBone * moving_bones() + kRoot + num_contacts; }

  LmmPoseBlock positions() const { return {0, 3 * moving_bones()}; }
  LmmPoseBlock rotations() const { return {positions().end(), 6 * moving_bones()}; }
  LmmPoseBlock velocities() const { return {rotations().end(), 3 * moving_bones()}; }
  LmmPoseBlock angular_velocities() const { return {velocities().end(), 3 * moving_bones()}; }
  LmmPoseBlock root_velocity() const { return {angular_velocities().end(), 3}; }
  LmmPoseBlock root_angular_velocity() const { return {root_velocity().end(), 3}; }
  LmmPoseBlock contacts() const { return {root_angular_velocity().end(), num_contacts}; }
  // The per-bone blocks together (positions .. angular velocities, 15 nb) and
  // the rest (root velocity .. contacts).
  LmmPoseBlock bone_blocks() const { return {0, kPerBone * moving_bones()}; }
  LmmPoseBlock root_blocks() const { return {bone_blocks().end(), kRoot + num_contacts}; }
};

}  // namespace trajaug
