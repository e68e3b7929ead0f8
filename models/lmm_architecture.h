#pragma once
// The shapes of the four Learned Motion Matching networks (LibTorch-free, so
// configs are checked in every build). Layer widths per network, and the
// input/output sizes that follow from the database:
//   compressor   [local pos, 6-D rot, vel, ang vel; the same in character
//                 space] of bones 1.., root local velocity and angular
//                 velocity, contacts  ->  latent          (ELU)
//   decompressor [features, latent] -> [local pos, 6-D rot, vel, ang vel of
//                 bones 1.., root velocity, root angular velocity, contacts]
//   stepper      [features, latent] -> d[features, latent]/dt
//   projector    features -> [features, latent]             (ReLU)

#include <string>
#include <vector>

#include "models/lmm_pose_layout.h"

namespace trajaug {

struct LmmArchitecture {
  std::vector<int> compressor, decompressor, stepper, projector;  // hidden widths
  int latent = 32;
  // `paper`: compressor 5, decompressor 3, stepper 4, projector 6 hidden
  // layers (DESIGN.md); `holden`: the shipped reference nets (decompressor 1,
  // stepper 2, projector 4) and the compressor of the script that trained
  // them (3; orangeduck/Motion-Matching train_decompressor.py). Throws on an
  // unknown name.
  static LmmArchitecture preset(const std::string& name, int width = 512);
};

struct LmmSizes {
  int features = 27, latent = 32, bones = 23, contacts = 2;  // bones include the simulation bone
  int state() const { return features + latent; }
  // The decompressor's output (models/lmm_pose_layout.h); throws Error when
  // bones < 2.
  LmmPoseLayout pose() const { return LmmPoseLayout::from_bones(bones, contacts); }
  // The pose's per-bone blocks in the parent frame, the same four in
  // character space, then the root blocks and contacts.
  int compressor_inputs() const { return pose().size() + pose().bone_blocks().size; }
  int decompressor_outputs() const { return pose().size(); }
};

}  // namespace trajaug
