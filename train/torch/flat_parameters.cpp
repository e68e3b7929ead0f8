#include "train/torch/flat_parameters.h"

#include <cstring>

#include "motion/error.h"

namespace trajaug {

FlatParameters::FlatParameters(const std::vector<torch::Tensor>& parameters, size_t extra) {
  int64_t n = 0;
  for (const torch::Tensor& p : parameters) {
    if (p.scalar_type() != torch::kFloat32) fail("flat parameters: only float32 parameters are supported");
    n += p.numel();
  }
  values_ = torch::empty({n}, torch::kFloat32);
  grads_ = torch::zeros({n + static_cast<int64_t>(extra)}, torch::kFloat32);
  torch::NoGradGuard no_grad;
  int64_t offset = 0;
  for (torch::Tensor p : parameters) {
    const int64_t k = p.numel();
    torch::Tensor view = values_.narrow(0, offset, k).view(p.sizes());
    view.copy_(p.detach());
    p.set_data(view);
    p.mutable_grad() = grads_.narrow(0, offset, k).view(p.sizes());
    offset += k;
  }
}

std::vector<float> FlatParameters::copy_values() const {
  std::vector<float> v(size());
  if (!v.empty()) std::memcpy(v.data(), values_.data_ptr<float>(), v.size() * sizeof(float));
  return v;
}

void FlatParameters::set_values(const std::vector<float>& v) {
  if (v.size() != size()) fail("flat parameters: {} values given for {} parameters", v.size(), size());
  if (!v.empty()) std::memcpy(values_.data_ptr<float>(), v.data(), v.size() * sizeof(float));
}

}  // namespace trajaug
