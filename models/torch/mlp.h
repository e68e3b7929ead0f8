#pragma once
// A LibTorch multilayer perceptron with its normalisation as registered
// buffers (saved with the weights): the building block of the LMM networks.
// `forward` takes and returns raw (denormalised) values, like the flat runtime
// (models/nnet.h); `to_flat_net` / `from_flat_net` convert exactly, so a
// trained net runs without LibTorch and the reference nets load into LibTorch.

#include <vector>

#include <torch/torch.h>

#include "models/nnet.h"

namespace trajaug {

enum class MlpActivation { kReLU, kELU };

struct MlpOptions {
  int inputs = 0, outputs = 0;
  std::vector<int> hidden;  // widths of the hidden layers
  MlpActivation activation = MlpActivation::kReLU;
};

class MlpImpl : public torch::nn::Module {
 public:
  explicit MlpImpl(const MlpOptions& options);
  // [B, inputs] raw -> [B, outputs] raw.
  torch::Tensor forward(torch::Tensor x);
  const MlpOptions& options() const { return options_; }

  torch::nn::ModuleList layers;
  torch::Tensor input_mean, input_std, output_mean, output_std;  // buffers

 private:
  MlpOptions options_;
};
TORCH_MODULE(Mlp);

// The flat form; the nnet format implies ReLU, so an ELU net is refused.
FlatNet to_flat_net(Mlp& mlp);
Mlp from_flat_net(const FlatNet& net);

}  // namespace trajaug
