#pragma once
// The forward and backward of an Mlp (models/torch/mlp.h) without autograd,
// over buffers allocated once: what the LMM trainers run per iteration instead
// of an op graph (at batch 32 the graph's bookkeeping, the per-use gradient
// sums and the allocations cost as much as the small products themselves).
//
// A tape records up to `calls` forward passes of `rows` rows each (the
// stepper's rollout steps; 1 for the decompressor and compressor). Backward
// passes, given dL/d(output) of a call in raw (denormalised) units, return
// dL/d(input); the weight gradients of all recorded calls are then added to
// the parameters' .grad in one product per layer (K = calls x rows), which is
// the same sum as autograd's one product per call, up to float rounding.
//
// The arithmetic is the module's: x_n = (x - input_mean) / input_std, then
// per layer z = b + a W^T, ReLU (backward: threshold_backward on the result,
// as autograd) or ELU (elu_backward on the pre-activation, as autograd), and
// y = z_last * output_std + output_mean.
//
// The tape keeps the module's parameter tensors, so it sees the values the
// flat buffer (train/torch/flat_parameters.h) holds once it aliases them;
// .grad must be defined when accumulate_parameter_grads() runs. Not
// thread-safe; views it returns are valid until the next forward of that call.

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "models/torch/mlp.h"

namespace trajaug {

class MlpTape {
 public:
  MlpTape(Mlp& net, int64_t rows, int calls);

  // x [rows, inputs] raw (any strides) -> [rows, outputs] raw, a view into the tape.
  const torch::Tensor& forward(int call, const torch::Tensor& x);
  // gy [rows, outputs] = dL/dy of forward `call`; writes dL/dx into *gx
  // ([rows, inputs], contiguous) unless gx is null (then the first layer's
  // input product is skipped). Every recorded call needs its backward before
  // accumulate_parameter_grads().
  void backward(int call, const torch::Tensor& gy, torch::Tensor* gx);
  // .grad += the weight and bias gradients of calls [0, calls_used).
  void accumulate_parameter_grads(int calls_used);

  int64_t rows() const { return rows_; }

 private:
  torch::Tensor slice(const torch::Tensor& t, int call) const { return t.narrow(0, call * rows_, rows_); }

  Mlp net_;
  bool elu_;
  int64_t rows_;
  int calls_;
  std::vector<torch::Tensor> weight_, bias_;  // the module's parameters
  std::vector<torch::Tensor> act_;            // [calls*rows, in_i]: layer i's input (act_[0]: normalised x)
  std::vector<torch::Tensor> pre_;            // ELU: [calls*rows, out_i] pre-activations of hidden layers
  std::vector<torch::Tensor> grad_;           // [calls*rows, out_i]: dL/d(layer i's pre-activation)
  std::vector<torch::Tensor> back_;           // [rows, in_i]: dL/d(layer i's input), scratch
  std::vector<torch::Tensor> bias_sum_;       // [out_i], scratch
  torch::Tensor last_, out_;                  // [calls*rows, outputs]: last layer's z, raw y
  std::vector<torch::Tensor> out_views_;      // per call
};

}  // namespace trajaug
