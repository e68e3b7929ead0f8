#include "train/torch/lmm_fused_step.h"

#include <algorithm>

#include "motion/error.h"

namespace trajaug {

using torch::Tensor;

DecompressorStep::DecompressorStep(Mlp& compressor, Mlp& decompressor, const DecompressorLossLayout& layout, int B,
                                   int din, int features)
    : loss_(layout),
      comp_(compressor, 2 * B, 1),
      deco_(decompressor, 2 * B, 1),
      B_(B),
      din_(din),
      features_(features),
      latent_(layout.latent) {
  const int N = 2 * B;
  if (compressor->options().inputs != din || compressor->options().outputs != latent_ ||
      decompressor->options().inputs != features + latent_ || decompressor->options().outputs != layout.out_cols ||
      din > layout.y_cols) {
    fail("lmm decompressor step: the nets' sizes do not fit the loss layout");
  }
  y_ = torch::empty({N, layout.y_cols});
  x_ = torch::empty({N, features + latent_});
  terms_ = torch::empty({kDecompressorTerms});
  g_out_ = torch::empty({N, layout.out_cols});
  g_z_ = torch::empty({N, latent_});
  g_in_ = torch::empty({N, features + latent_});
}

const Tensor& DecompressorStep::forward() {
  z_ = comp_.forward(0, y_.narrow(1, 0, din_));
  x_.narrow(1, features_, latent_).copy_(z_);
  out_ = deco_.forward(0, x_);
  loss_.evaluate(out_.data_ptr<float>(), y_.data_ptr<float>(), z_.data_ptr<float>(), B_, terms_.data_ptr<float>(),
                 g_out_.data_ptr<float>(), g_z_.data_ptr<float>());
  return terms_;
}

void DecompressorStep::backward() {
  // The latent gets the regularisers' gradient and the decompressor's input gradient.
  deco_.backward(0, g_out_, &g_in_);
  g_z_.add_(g_in_.narrow(1, features_, latent_));
  comp_.backward(0, g_z_, nullptr);
  comp_.accumulate_parameter_grads(1);
  deco_.accumulate_parameter_grads(1);
}

StepperRollout::StepperRollout(Mlp& stepper, int B, int W, int features, int latent, float dt)
    : tape_(stepper, B, W - 1), B_(B), W_(W), nf_(features), nl_(latent), dt_(dt) {
  const int S = features + latent;
  if (stepper->options().inputs != S || stepper->options().outputs != S) {
    fail("lmm stepper rollout: the stepper is {} -> {}, the state has {} columns", stepper->options().inputs,
         stepper->options().outputs, S);
  }
  T_ = torch::empty({W, B, S});
  G_ = torch::empty({W, B, S});
  gT_ = torch::empty({W, B, S});
  gS_ = torch::empty({B, S});
  gx_ = torch::empty({B, S});
  gy_ = torch::empty({B, S});
  terms_ = torch::empty({4});
}

const Tensor& StepperRollout::forward() {
  const size_t bs = static_cast<size_t>(B_) * (nf_ + nl_);
  const float* g = G_.data_ptr<float>();
  float* t = T_.data_ptr<float>();
  std::copy_n(g, bs, t);
  for (int w = 1; w < W_; ++w) {
    const float* y = tape_.forward(w - 1, T_.select(0, w - 1)).data_ptr<float>();
    const float* prev = t + (w - 1) * bs;
    float* next = t + w * bs;
    for (size_t i = 0; i < bs; ++i) next[i] = prev[i] + dt_ * y[i];  // S + dt * stepper(S)
  }
  stepper_loss(t, g, W_, B_, nf_, nl_, dt_, terms_.data_ptr<float>(), gT_.data_ptr<float>());
  return terms_;
}

void StepperRollout::backward() {
  // dL/dS_{w-1} = (its own terms) + dL/dS_w + J^T (dt dL/dS_w); S_0 is data.
  const size_t bs = static_cast<size_t>(B_) * (nf_ + nl_);
  const float* gt = gT_.data_ptr<float>();
  float *s = gS_.data_ptr<float>(), *x = gx_.data_ptr<float>(), *u = gy_.data_ptr<float>();
  std::copy_n(gt + (W_ - 1) * bs, bs, s);
  for (int w = W_ - 1; w >= 1; --w) {
    for (size_t i = 0; i < bs; ++i) u[i] = dt_ * s[i];
    tape_.backward(w - 1, gy_, w > 1 ? &gx_ : nullptr);
    if (w > 1) {
      const float* own = gt + (w - 1) * bs;
      for (size_t i = 0; i < bs; ++i) s[i] = own[i] + s[i] + x[i];
    }
  }
  tape_.accumulate_parameter_grads(W_ - 1);
}

ProjectorStep::ProjectorStep(Mlp& projector, int B, int features, int latent)
    : tape_(projector, B, 1), B_(B), nf_(features), nl_(latent) {
  if (projector->options().inputs != features || projector->options().outputs != features + latent) {
    fail("lmm projector step: the projector is {} -> {}, expected {} -> {}", projector->options().inputs,
         projector->options().outputs, features, features + latent);
  }
  xhat_ = torch::empty({B, features});
  target_ = torch::empty({B, features + latent});
  dist_ = torch::empty({B});
  g_out_ = torch::empty({B, features + latent});
  terms_ = torch::empty({3});
}

const Tensor& ProjectorStep::forward() {
  out_ = tape_.forward(0, xhat_);
  projector_loss(xhat_.data_ptr<float>(), out_.data_ptr<float>(), target_.data_ptr<float>(), dist_.data_ptr<float>(),
                 B_, nf_, nl_, terms_.data_ptr<float>(), g_out_.data_ptr<float>());
  return terms_;
}

void ProjectorStep::backward() {
  tape_.backward(0, g_out_, nullptr);
  tape_.accumulate_parameter_grads(1);
}

}  // namespace trajaug
