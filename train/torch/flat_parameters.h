#pragma once
// One flat parameter buffer and one flat gradient buffer for a set of
// parameters: each parameter (and its .grad) becomes a view into them, so
// autograd accumulates straight into the flat gradient and the optimizer
// (train/optimizer.h) updates every weight in one pass. A data-parallel step
// all-reduces `grads` between backward and update (train/torch/train_loop.cpp):
// `extra` floats after the gradients ride along in the same collective (the
// loop puts the step's loss terms there).

#include <vector>

#include <torch/torch.h>

namespace trajaug {

class FlatParameters {
 public:
  // Copies the current values in; the parameters then alias the buffer.
  explicit FlatParameters(const std::vector<torch::Tensor>& parameters, size_t extra = 0);
  void zero_grad() { grads_.zero_(); }
  size_t size() const { return static_cast<size_t>(values_.numel()); }
  float* values() { return values_.data_ptr<float>(); }
  float* grads() { return grads_.data_ptr<float>(); }
  // The `extra` floats that follow grads()[0, size()).
  float* extra() { return grads_.data_ptr<float>() + size(); }
  size_t extra_size() const { return static_cast<size_t>(grads_.numel() - values_.numel()); }
  std::vector<float> copy_values() const;
  void set_values(const std::vector<float>& v);  // throws Error on a size mismatch

 private:
  torch::Tensor values_, grads_;
};

}  // namespace trajaug
