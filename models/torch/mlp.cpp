#include "models/torch/mlp.h"

#include "motion/error.h"

namespace trajaug {

MlpImpl::MlpImpl(const MlpOptions& o) : options_(o) {
  if (o.inputs <= 0 || o.outputs <= 0) fail("mlp: {} inputs and {} outputs must be positive", o.inputs, o.outputs);
  int width = o.inputs;
  for (int h : o.hidden) {
    if (h <= 0) fail("mlp: hidden width {} must be positive", h);
    layers->push_back(torch::nn::Linear(width, h));
    width = h;
  }
  layers->push_back(torch::nn::Linear(width, o.outputs));
  register_module("layers", layers);
  input_mean = register_buffer("input_mean", torch::zeros({o.inputs}));
  input_std = register_buffer("input_std", torch::ones({o.inputs}));
  output_mean = register_buffer("output_mean", torch::zeros({o.outputs}));
  output_std = register_buffer("output_std", torch::ones({o.outputs}));
}

torch::Tensor MlpImpl::forward(torch::Tensor x) {
  x = (x - input_mean) / input_std;
  const size_t n = layers->size();
  for (size_t i = 0; i < n; ++i) {
    x = layers[i]->as<torch::nn::Linear>()->forward(x);
    if (i + 1 < n) x = options_.activation == MlpActivation::kReLU ? torch::relu(x) : torch::elu(x);
  }
  return x * output_std + output_mean;
}

namespace {
Eigen::VectorXf to_eigen(const torch::Tensor& t) {
  const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
  return Eigen::Map<const Eigen::VectorXf>(c.data_ptr<float>(), c.numel());
}
torch::Tensor to_tensor(const Eigen::VectorXf& v) {
  return torch::from_blob(const_cast<float*>(v.data()), {v.size()}, torch::kFloat32).clone();
}
}  // namespace

FlatNet to_flat_net(Mlp& mlp) {
  if (mlp->options().activation != MlpActivation::kReLU) fail("mlp: the nnet format implies ReLU; this net uses ELU");
  torch::NoGradGuard no_grad;
  FlatNet net;
  net.input_mean = to_eigen(mlp->input_mean);
  net.input_std = to_eigen(mlp->input_std);
  net.output_mean = to_eigen(mlp->output_mean);
  net.output_std = to_eigen(mlp->output_std);
  for (size_t i = 0; i < mlp->layers->size(); ++i) {
    auto lin = mlp->layers[i]->as<torch::nn::Linear>();
    // torch stores weight [out, in]; the flat form is [in, out] row-major: the transpose.
    const torch::Tensor w = lin->weight.detach().t().contiguous();
    FlatLayer L;
    L.weight = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        w.data_ptr<float>(), w.size(0), w.size(1));
    L.bias = to_eigen(lin->bias);
    net.layers.push_back(std::move(L));
  }
  net.validate();
  return net;
}

Mlp from_flat_net(const FlatNet& net) {
  net.validate();
  MlpOptions o;
  o.inputs = net.inputs();
  o.outputs = net.outputs();
  for (size_t i = 0; i + 1 < net.layers.size(); ++i) o.hidden.push_back(static_cast<int>(net.layers[i].weight.cols()));
  Mlp mlp(o);
  torch::NoGradGuard no_grad;
  mlp->input_mean.copy_(to_tensor(net.input_mean));
  mlp->input_std.copy_(to_tensor(net.input_std));
  mlp->output_mean.copy_(to_tensor(net.output_mean));
  mlp->output_std.copy_(to_tensor(net.output_std));
  for (size_t i = 0; i < net.layers.size(); ++i) {
    auto lin = mlp->layers[i]->as<torch::nn::Linear>();
    const auto& W = net.layers[i].weight;  // [in, out] row-major
    const torch::Tensor w = torch::from_blob(const_cast<float*>(W.data()), {W.rows(), W.cols()}, torch::kFloat32);
    lin->weight.copy_(w.t());
    lin->bias.copy_(to_tensor(net.layers[i].bias));
  }
  return mlp;
}

}  // namespace trajaug
