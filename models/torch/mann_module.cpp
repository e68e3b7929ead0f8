#include "models/torch/mann_module.h"

#include <cmath>

#include "motion/error.h"

namespace trajaug {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// all = b + h · w, whose backward returns dL/dh and records (h, dL/dall) for
// the weight and bias gradients instead of returning them.
struct DeferredExpertProduct : public torch::autograd::Function<DeferredExpertProduct> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& h, const torch::Tensor& w,
                               const torch::Tensor& b, std::vector<torch::Tensor>* inputs,
                               std::vector<torch::Tensor>* output_grads) {
    ctx->save_for_backward({h, w});
    ctx->saved_data["inputs"] = reinterpret_cast<int64_t>(inputs);
    ctx->saved_data["output_grads"] = reinterpret_cast<int64_t>(output_grads);
    return torch::addmm(b, h, w);
  }
  static variable_list backward(AutogradContext* ctx, variable_list grad) {
    const variable_list saved = ctx->get_saved_variables();
    const torch::Tensor& h = saved[0];
    const torch::Tensor& w = saved[1];
    const torch::Tensor g = grad[0].contiguous();
    reinterpret_cast<std::vector<torch::Tensor>*>(ctx->saved_data["inputs"].toInt())->push_back(h);
    reinterpret_cast<std::vector<torch::Tensor>*>(ctx->saved_data["output_grads"].toInt())->push_back(g);
    const torch::Tensor dh = ctx->needs_input_grad(0) ? g.mm(w.t()) : torch::Tensor();
    return {dh, torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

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
    const torch::Tensor product =
        defer_ && is_training()
            ? DeferredExpertProduct::apply(h, weights_[k], biases_[k], &deferred_inputs_[k], &deferred_output_grads_[k])
            : torch::addmm(biases_[k], h, weights_[k]);
    const torch::Tensor all = product.view({h.size(0), options_.experts, out});
    h = (all * alpha.unsqueeze(2)).sum(1);
    if (k + 1 < weights_.size()) h = torch::elu(h);
  }
  return h;
}

void MannModuleImpl::set_defer_weight_gradients(bool on) {
  defer_ = on;
  deferred_inputs_.assign(weights_.size(), {});
  deferred_output_grads_.assign(weights_.size(), {});
}

void MannModuleImpl::add_deferred_gradients() {
  torch::NoGradGuard no_grad;
  for (size_t k = 0; k < deferred_inputs_.size(); ++k) {
    if (deferred_inputs_[k].empty()) continue;
    const torch::Tensor h = torch::cat(deferred_inputs_[k], 0);        // [K·B, in]
    const torch::Tensor g = torch::cat(deferred_output_grads_[k], 0);  // [K·B, E·out]
    torch::Tensor& wg = weights_[k].mutable_grad();
    torch::Tensor& bg = biases_[k].mutable_grad();
    if (wg.defined()) {
      wg.addmm_(h.t(), g);
    } else {
      wg = h.t().mm(g);
    }
    if (bg.defined()) {
      bg.add_(g.sum(0));
    } else {
      bg = g.sum(0);
    }
    deferred_inputs_[k].clear();
    deferred_output_grads_[k].clear();
  }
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
