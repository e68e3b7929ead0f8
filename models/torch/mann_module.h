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
  // Copies the weights into `net` (whose layout and normalisation the caller fills).
  void export_weights(MannNet& net) const;

 private:
  MannModuleOptions options_;
  torch::nn::Linear gate0{nullptr}, gate1{nullptr};
  std::vector<torch::Tensor> weights_, biases_;  // [in, E * out] (expert-major columns), [E * out]
};
TORCH_MODULE(MannModule);

}  // namespace trajaug
