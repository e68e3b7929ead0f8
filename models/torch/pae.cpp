#include "models/torch/pae.h"

#include <cmath>

#include "motion/error.h"

namespace trajaug {

void PaeOptions::validate() const {
  if (input_channels < 1) fail("pae: {} input channels", input_channels);
  if (phase_channels < 1 || phase_channels > 64) fail("pae: {} phase channels (expected 1 to 64)", phase_channels);
  if (window < 5 || window % 2 == 0) fail("pae: the window of {} samples must be odd and at least 5", window);
  if (!(sample_dt > 0.0f)) fail("pae: sample spacing of {} s", sample_dt);
  if (intermediate < 0) fail("pae: {} intermediate channels", intermediate);
}

PaeImpl::PaeImpl(const PaeOptions& o) : options_(o) {
  o.validate();
  const int T = o.window, D = o.input_channels, C = o.phase_channels;
  const int mid = o.intermediate > 0 ? o.intermediate : std::max(C, D / 3);
  options_.intermediate = mid;
  // Edges replicate the border sample (zero padding would give a still
  // window's curve a spurious shape, and a standing pose an amplitude).
  // conv1 and deconv1 have no bias: centre() removes any constant over time,
  // so a bias there has a true gradient of exactly 0, and Adam would turn the
  // rounding noise of that 0 into steps of +-lr (a random walk of dead
  // weights, different for every summation order: docs/DISTRIBUTED.md).
  auto conv = [T](int in, int out, bool bias) {
    return torch::nn::Conv1d(
        torch::nn::Conv1dOptions(in, out, T).stride(1).padding((T - 1) / 2).padding_mode(torch::kReplicate).bias(bias));
  };
  conv1 = register_module("conv1", conv(D, mid, false));
  conv2 = register_module("conv2", conv(mid, C, true));
  deconv1 = register_module("deconv1", conv(C, mid, false));
  deconv2 = register_module("deconv2", conv(mid, D, true));
  for (int c = 0; c < C; ++c) phase_maps->push_back(torch::nn::Linear(T, 2));
  register_module("phase_maps", phase_maps);
  norm_scale = register_parameter("norm_scale", torch::ones({1, 1, T}));
  denorm_scale = register_parameter("denorm_scale", torch::ones({1, 1, T}));
  // Sample times relative to the centre, and the spectrum's frequencies
  // without DC: k / (T dt) Hz, k = 1 .. T / 2.
  times = register_buffer("times", (torch::arange(T, torch::kFloat32) - (T - 1) / 2.0f) * o.sample_dt);
  freqs = register_buffer("freqs", torch::arange(1, T / 2 + 1, torch::kFloat32) / (T * o.sample_dt));
}

// The reference's layer norm over time divides by the curve's own std, which
// gives a nearly still window the amplitude of a walk; centring alone keeps
// the amplitude a measure of how much the motion moves.
torch::Tensor PaeImpl::centre(const torch::Tensor& x, const torch::Tensor& scale) const {
  return (x - x.mean(-1, true)) * scale;
}

PaeOutput PaeImpl::encode(const torch::Tensor& x) {
  const int T = options_.window, C = options_.phase_channels;
  PaeOutput out;
  torch::Tensor y = torch::elu(centre(conv1->forward(x), norm_scale));
  y = conv2->forward(y);
  out.latent = y;
  // Frequency, amplitude and offset of each latent curve from its spectrum.
  const torch::Tensor spectrum = torch::fft::rfft(y, c10::nullopt, 2);
  const torch::Tensor power = torch::abs(spectrum).narrow(2, 1, T / 2).square();
  const torch::Tensor total = power.sum(2) + 1e-12;
  out.frequency = (power * freqs).sum(2) / total;
  out.amplitude = 2.0 * torch::sqrt(total) / T;
  out.offset = torch::real(spectrum).select(2, 0) / T;
  std::vector<torch::Tensor> phases;
  for (int c = 0; c < C; ++c) {
    const torch::Tensor v = phase_maps[c]->as<torch::nn::Linear>()->forward(y.select(1, c));
    phases.push_back(torch::atan2(v.select(1, 1), v.select(1, 0)) / (2.0 * M_PI));
  }
  out.phase = torch::stack(phases, 1);
  return out;
}

PaeOutput PaeImpl::forward(const torch::Tensor& x) {
  const int T = options_.window;
  PaeOutput out = encode(x);
  const torch::Tensor signal =
      out.amplitude.unsqueeze(2) *
          torch::sin(2.0 * M_PI * (out.frequency.unsqueeze(2) * times.view({1, 1, T}) + out.phase.unsqueeze(2))) +
      out.offset.unsqueeze(2);
  const torch::Tensor y = torch::elu(centre(deconv1->forward(signal), denorm_scale));
  out.reconstruction = deconv2->forward(y);
  return out;
}

}  // namespace trajaug
