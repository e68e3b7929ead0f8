#pragma once
// The phase-based MANN in LibTorch for training: gating (hidden layer, ELU,
// softmax over the experts) and a motion network whose layers are the
// gate-weighted blend of the experts' (computed as the blend of the experts'
// linear outputs, which is the same thing before the ELU). Takes and returns
// normalised vectors; to_mann_net() gives the run-time form (models/mann.h).

#include <vector>

#include <torch/torch.h>

#include "models/mann.h"

namespace trajaug {

struct MannModuleOptions {
  int x_size = 0, g_size = 0, y_size = 0;
  int experts = 8, gating_hidden = 128;
  std::vector<int> hidden = {512, 512};
  float dropout = 0.3f;
};

class MannModuleImpl : public torch::nn::Module {
 public:
  explicit MannModuleImpl(const MannModuleOptions& o);
  // x [B, x_size], g [B, g_size] normalised -> y [B, y_size] normalised.
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& g);

  // Deferred expert-weight gradients, for a rollout that runs the net K
  // times per batch. With it on, backward through forward() gives the
  // inputs' gradients as usual but only records, per expert layer, the
  // layer's input and the gradient of its experts' outputs; then
  // add_deferred_gradients() adds each layer's weight and bias gradient of
  // all recorded calls with one [in x K·B] · [K·B x E·out] product, instead
  // of K products of depth B each writing the 20 MB of expert gradients
  // (docs/PERFORMANCE.md). The gating network's gradients are not deferred.
  void set_defer_weight_gradients(bool on);
  // Adds the recorded gradients to the weights' and biases' .grad and
  // clears the record. A no-op when nothing was recorded.
  void add_deferred_gradients();
  // Copies the weights into `net` (whose layout and normalisation the caller fills).
  void export_weights(MannNet& net) const;

 private:
  MannModuleOptions options_;
  bool defer_ = false;
  // Per expert layer: the recorded inputs [B, in] and output gradients [B, E * out].
  std::vector<std::vector<torch::Tensor>> deferred_inputs_, deferred_output_grads_;
  torch::nn::Linear gate0{nullptr}, gate1{nullptr};
  std::vector<torch::Tensor> weights_, biases_;  // [in, E * out] (expert-major columns), [E * out]
};
TORCH_MODULE(MannModule);

}  // namespace trajaug
