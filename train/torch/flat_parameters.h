#pragma once
// One flat parameter buffer and one flat gradient buffer for a set of
// parameters: each parameter (and its .grad) becomes a view into them, so
// autograd accumulates straight into the flat gradient and the optimizer
// (train/optimizer.h) updates every weight in one pass. A data-parallel step
// would all-reduce `grads` between backward and update.

#include <vector>

#include <torch/torch.h>

namespace trajaug {

class FlatParameters {
 public:
  // Copies the current values in; the parameters then alias the buffer.
  explicit FlatParameters(const std::vector<torch::Tensor>& parameters);
  void zero_grad() { grads_.zero_(); }
  size_t size() const { return static_cast<size_t>(values_.numel()); }
  float* values() { return values_.data_ptr<float>(); }
  float* grads() { return grads_.data_ptr<float>(); }
  std::vector<float> copy_values() const;
  void set_values(const std::vector<float>& v);  // throws Error on a size mismatch

 private:
  torch::Tensor values_, grads_;
};

}  // namespace trajaug
