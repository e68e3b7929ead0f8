#include "models/torch/mann_module.h"

#include <cmath>

#include "motion/error.h"

namespace trajaug {

MannModuleImpl::MannModuleImpl(const MannModuleOptions& o) : options_(o) {
  if (o.x_size < 1 || o.g_size < 1 || o.y_size < 1 || o.experts < 1) fail("mann: empty network");
  gate0 = register_module("gate0", torch::nn::Linear(o.g_size, o.gating_hidden));
  gate1 = register_module("gate1", torch::nn::Linear(o.gating_hidden, o.experts));
  std::vector<int> sizes = {o.x_size};
  sizes.insert(sizes.end(), o.hidden.begin(), o.hidden.end());
  sizes.push_back(o.y_size);
  for (size_t k = 0; k + 1 < sizes.size(); ++k) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(sizes[k]));  // as nn.Linear initialises
    // All experts side by side, so a layer is one matrix product.
    weights_.push_back(register_parameter(
        "w" + std::to_string(k), torch::empty({sizes[k], o.experts * sizes[k + 1]}).uniform_(-bound, bound)));
    biases_.push_back(register_parameter("b" + std::to_string(k),
                                         torch::empty({o.experts * sizes[k + 1]}).uniform_(-bound, bound)));
  }
}

torch::Tensor MannModuleImpl::forward(const torch::Tensor& x, const torch::Tensor& g) {
  const torch::Tensor alpha = torch::softmax(gate1->forward(torch::elu(gate0->forward(g))), 1);  // [B, E]
  torch::Tensor h = x;
  for (size_t k = 0; k < weights_.size(); ++k) {
    h = torch::dropout(h, options_.dropout, is_training());
    // Every expert's output [B, E, out] in one product, blended by the gate.
    const int64_t out = weights_[k].size(1) / options_.experts;
    const torch::Tensor all = torch::addmm(biases_[k], h, weights_[k]).view({h.size(0), options_.experts, out});
    h = (all * alpha.unsqueeze(2)).sum(1);
    if (k + 1 < weights_.size()) h = torch::elu(h);
  }
  return h;
}

void MannModuleImpl::export_weights(MannNet& net) const {
  torch::NoGradGuard no_grad;
  auto matrix = [](const torch::Tensor& t) {  // [in, out] -> Eigen [out x in]
    const torch::Tensor c = t.t().contiguous();
    return Eigen::MatrixXf(Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        c.data_ptr<float>(), c.size(0), c.size(1)));
  };
  auto vector = [](const torch::Tensor& t) {
    const torch::Tensor c = t.contiguous();
    return Eigen::VectorXf(Eigen::Map<const Eigen::VectorXf>(c.data_ptr<float>(), c.numel()));
  };
  net.experts = options_.experts;
  net.gating_w0 = matrix(gate0->weight.t());
  net.gating_b0 = vector(gate0->bias);
  net.gating_w1 = matrix(gate1->weight.t());
  net.gating_b1 = vector(gate1->bias);
  net.weights.assign(weights_.size(), {});
  net.biases.assign(weights_.size(), {});
  for (size_t k = 0; k < weights_.size(); ++k) {
    const int64_t out = weights_[k].size(1) / options_.experts;
    for (int e = 0; e < options_.experts; ++e) {
      net.weights[k].push_back(matrix(weights_[k].narrow(1, e * out, out)));
      net.biases[k].push_back(vector(biases_[k].narrow(0, e * out, out)));
    }
  }
}

}  // namespace trajaug
