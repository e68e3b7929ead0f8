#include "train/torch/lmm_mlp_tape.h"

#include "motion/error.h"

namespace trajaug {

using torch::Tensor;

MlpTape::MlpTape(Mlp& net, int64_t rows, int calls)
    : net_(net), elu_(net->options().activation == MlpActivation::kELU), rows_(rows), calls_(calls) {
  if (rows < 1 || calls < 1) fail("mlp tape: {} rows and {} calls must be positive", rows, calls);
  const int64_t n = rows * calls;
  const size_t L = net->layers->size();
  for (size_t i = 0; i < L; ++i) {
    auto lin = net->layers[i]->as<torch::nn::Linear>();
    weight_.push_back(lin->weight);
    bias_.push_back(lin->bias);
    const int64_t in = lin->weight.size(1), out = lin->weight.size(0);
    act_.push_back(torch::empty({n, in}));
    grad_.push_back(torch::empty({n, out}));
    back_.push_back(torch::empty({rows, in}));
    bias_sum_.push_back(torch::empty({out}));
    if (elu_ && i + 1 < L) pre_.push_back(torch::empty({n, out}));
  }
  last_ = torch::empty({n, weight_.back().size(0)});
  out_ = torch::empty_like(last_);
  for (int c = 0; c < calls; ++c) out_views_.push_back(slice(out_, c));
}

const Tensor& MlpTape::forward(int call, const Tensor& x) {
  torch::NoGradGuard no_grad;  // out= variants refuse arguments that require grad
  const size_t L = weight_.size();
  Tensor a = slice(act_[0], call);
  at::sub_out(a, x, net_->input_mean);
  a.div_(net_->input_std);
  for (size_t i = 0; i < L; ++i) {
    const bool hidden = i + 1 < L;
    Tensor z = hidden ? slice(elu_ ? pre_[i] : act_[i + 1], call) : slice(last_, call);
    at::addmm_out(z, bias_[i], a, weight_[i].t());
    if (!hidden) break;
    a = slice(act_[i + 1], call);
    if (elu_) {
      at::elu_out(a, z);
    } else {
      z.relu_();  // z is a: in place
    }
  }
  Tensor& y = out_views_[static_cast<size_t>(call)];
  at::mul_out(y, slice(last_, call), net_->output_std);
  y.add_(net_->output_mean);
  return y;
}

void MlpTape::backward(int call, const Tensor& gy, Tensor* gx) {
  torch::NoGradGuard no_grad;
  const size_t L = weight_.size();
  Tensor g = slice(grad_[L - 1], call);
  at::mul_out(g, gy, net_->output_std);
  for (size_t i = L; i-- > 0;) {
    if (i == 0) {
      if (gx != nullptr) {
        at::mm_out(back_[0], g, weight_[0]);
        at::div_out(*gx, back_[0], net_->input_std);
      }
      break;
    }
    at::mm_out(back_[i], g, weight_[i]);
    Tensor gp = slice(grad_[i - 1], call);
    if (elu_) {
      at::elu_backward_out(gp, back_[i], 1.0, 1.0, 1.0, false, slice(pre_[i - 1], call));
    } else {
      at::threshold_backward_out(gp, back_[i], slice(act_[i], call), 0.0);
    }
    g = gp;
  }
}

void MlpTape::accumulate_parameter_grads(int calls_used) {
  torch::NoGradGuard no_grad;
  const int64_t n = rows_ * calls_used;
  for (size_t i = 0; i < weight_.size(); ++i) {
    const Tensor g = grad_[i].narrow(0, 0, n);
    weight_[i].mutable_grad().addmm_(g.t(), act_[i].narrow(0, 0, n));
    at::sum_out(bias_sum_[i], g, 0);
    bias_[i].mutable_grad().add_(bias_sum_[i]);
  }
}

}  // namespace trajaug
