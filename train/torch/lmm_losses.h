#pragma once
// The LMM training losses (docs/TRAINING.md "Losses") with their gradients,
// fused: plain loops over the batch instead of an op graph. At batch 32 the
// decompressor's graph is ~200 small LibTorch ops forward and as many
// backward, each a dispatch and an allocation; here it is one pass that
// writes the weighted terms and dL/d(network output). The functions are the
// same as the op-graph formulation up to float rounding (sums run in double);
// tests/train/torch/test_lmm_fused.cpp checks values and gradients against it.
//
// The L1 gradient at a zero difference is 0, as LibTorch's abs backward.

#include <cstdint>
#include <vector>

#include "models/lmm_pose_layout.h"

namespace trajaug {

// Decompressor + compressor on B two-frame windows (rows 2b, 2b + 1 of a
// batch of N = 2B frames). Offsets are columns of one row.
struct DecompressorLossLayout {
  int nb = 0;                // bones 1..
  int latent = 0;            // columns of z
  std::vector<int> parents;  // of every bone (parents[0] = -1, parents[j] < j)
  float dt = 1.0f / 60.0f;   // s between the window's frames
  // The decompressor's output (the pose layout).
  int out_cols = 0, out_pos = 0, out_txy = 0, out_vel = 0, out_ang = 0, out_rvel = 0, out_rang = 0, out_con = 0;
  // Sets out_* from the pose layout the decompressor writes.
  void set_outputs(const LmmPoseLayout& pl) {
    out_cols = pl.size();
    out_pos = pl.positions().offset;
    out_txy = pl.rotations().offset;
    out_vel = pl.velocities().offset;
    out_ang = pl.angular_velocities().offset;
    out_rvel = pl.root_velocity().offset;
    out_rang = pl.root_angular_velocity().offset;
    out_con = pl.contacts().offset;
  }
  // The ground truth in a row of Y (local, character space, root, contacts,
  // character-space rotation matrices [nb*9]).
  int y_cols = 0, y_lpos = 0, y_ltxy = 0, y_lvel = 0, y_lang = 0, y_cpos = 0, y_cvel = 0, y_cang = 0, y_rvel = 0,
      y_rang = 0, y_con = 0, y_cxfm = 0;
  void validate() const;  // throws Error
};

// The 18 weighted terms, in this order (the trainer's loss-log columns).
inline constexpr int kDecompressorTerms = 18;
extern const char* const kDecompressorTermNames[kDecompressorTerms];

class DecompressorLoss {
 public:
  explicit DecompressorLoss(DecompressorLossLayout layout);
  // out [2B, out_cols] the decompressor's raw output, y [2B, y_cols] the
  // ground truth, z [2B, latent] the compressor's latent (all row-major,
  // contiguous) -> terms [18]; grad_out [2B, out_cols] and grad_z [2B, latent]
  // are overwritten with dL/dout and dL/dz of L = the sum of the terms (the
  // latent regularisers only: the decompressor's input gradient is added by
  // the caller). Allocates nothing after the first call of a batch size.
  void evaluate(const float* out, const float* y, const float* z, int B, float* terms, float* grad_out, float* grad_z);
  const DecompressorLossLayout& layout() const { return layout_; }

 private:
  DecompressorLossLayout layout_;
  // Per frame of a window: orthonormalised rotations and their Gram-Schmidt
  // intermediates, FK outputs and adjoints.
  std::vector<float> xfm_[2], gram_[2], cx_[2], cp_[2], cv_[2], ca_[2];
  std::vector<float> gcx_[2], gcp_[2], gcv_[2], gca_[2], glx_, glp_, glv_, gla_;
};

// Stepper rollouts: states T [W, B, S] (step-major; T[0] is the data's
// first frame) against the data G [W, B, S], S = nf + nl (features then
// latent) -> terms [4] (xval, zval, xvel, zvel) and grad [W, B, S] = dL/dT.
void stepper_loss(const float* T, const float* G, int W, int B, int nf, int nl, float dt, float* terms, float* grad);

// Projector: queries xhat [B, nf], its output out [B, nf + nl] (features then
// latent), the nearest frame's features and latent target [B, nf + nl] and
// the query-to-nearest distance [B] -> terms [3] (xval, zval, dist: L1 of
// |xhat - out's features|, sqrt(. + 1e-12), to the distance) and grad
// [B, nf + nl] = dL/dout.
void projector_loss(const float* xhat, const float* out, const float* target, const float* distance, int B, int nf,
                    int nl, float* terms, float* grad);

}  // namespace trajaug
