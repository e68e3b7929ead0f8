#pragma once
// One training iteration of the LMM decompressor + compressor, the stepper
// and the projector without an op graph: the nets run on tapes
// (train/torch/lmm_mlp_tape.h), the losses and their gradients are fused
// loops (train/torch/lmm_losses.h). forward() returns the weighted loss terms
// (a tensor without a graph, reused across calls); backward() adds dL/dθ of
// their sum to the parameters' .grad. Buffers are allocated once; the caller
// fills the batch in place before forward(). The same functions as the
// autograd formulation up to float rounding
// (tests/train/torch/test_lmm_fused.cpp).

#include <torch/torch.h>

#include "models/torch/mlp.h"
#include "train/torch/lmm_losses.h"
#include "train/torch/lmm_mlp_tape.h"

namespace trajaug {

// z = compressor(Y[:, :din]), out = decompressor([X, z]), the losses of
// DecompressorLoss on B two-frame windows (rows 2b, 2b + 1).
class DecompressorStep {
 public:
  DecompressorStep(Mlp& compressor, Mlp& decompressor, const DecompressorLossLayout& layout, int B, int din,
                   int features);
  float* y() { return y_.data_ptr<float>(); }  // [2B, layout.y_cols], filled by the caller
  float* x() { return x_.data_ptr<float>(); }  // [2B, features + latent], the first `features` columns
  int x_stride() const { return features_ + latent_; }
  const torch::Tensor& forward();  // terms [kDecompressorTerms]
  void backward();
  const torch::Tensor& latent() const { return z_; }  // [2B, latent], after forward()
  const torch::Tensor& output() const { return out_; }

 private:
  DecompressorLoss loss_;
  MlpTape comp_, deco_;
  int B_, din_, features_, latent_;
  torch::Tensor y_, x_, terms_, g_out_, g_z_, g_in_, z_, out_;
};

// The stepper's rollout of W frames: S_0 = G[0], S_w = S_{w-1} + dt *
// stepper(S_{w-1}), and stepper_loss against G [W, B, nf + nl] (step-major).
class StepperRollout {
 public:
  StepperRollout(Mlp& stepper, int B, int W, int features, int latent, float dt);
  float* truth() { return G_.data_ptr<float>(); }  // G, filled by the caller
  const torch::Tensor& forward();                  // terms [4]
  void backward();
  const torch::Tensor& states() const { return T_; }  // [W, B, S], after forward()

 private:
  MlpTape tape_;
  int B_, W_, nf_, nl_;
  float dt_;
  torch::Tensor T_, G_, gT_, gS_, gx_, gy_, terms_;
};

// The projector on B noisy queries: out = projector(xhat), projector_loss
// against the nearest frame's features and latent and the query's distance to it.
class ProjectorStep {
 public:
  ProjectorStep(Mlp& projector, int B, int features, int latent);
  float* query() { return xhat_.data_ptr<float>(); }     // [B, features], filled by the caller
  float* target() { return target_.data_ptr<float>(); }  // [B, features + latent]
  float* distance() { return dist_.data_ptr<float>(); }  // [B]
  const torch::Tensor& forward();                        // terms [3]
  void backward();

 private:
  MlpTape tape_;
  int B_, nf_, nl_;
  torch::Tensor xhat_, target_, dist_, g_out_, terms_, out_;
};

}  // namespace trajaug
