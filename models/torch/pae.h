#pragma once
// The DeepPhase periodic autoencoder (Starke et al. 2022), as a LibTorch module.
// Input: a window of T samples of D motion channels (root-local joint
// velocities, normalised), [B, D, T]. Encoder: two 1-D convolutions whose
// kernel spans the window (D -> D/3 -> C latent curves), with a centring over
// time (scaled per sample) and ELU between. Per latent curve: frequency (the power-weighted mean
// of its spectrum), amplitude and offset from the FFT, and the phase from a
// learned linear map of the curve to a 2-D vector and atan2. Decoder: the
// sinusoids A sin(2 pi (f t + phi)) + b over the window's times t, through
// two more convolutions back to [B, D, T].

#include <torch/torch.h>

namespace trajaug {

struct PaeOptions {
  int input_channels = 0;  // D
  int phase_channels = 5;  // C
  int window = 61;         // T samples (odd: centred on the frame it describes)
  float sample_dt = 1.0f / 30.0f;  // seconds between samples
  int intermediate = 0;    // 0: D / 3 (at least C)
  void validate() const;
};

struct PaeOutput {
  torch::Tensor reconstruction;  // [B, D, T]
  torch::Tensor latent;          // [B, C, T]
  torch::Tensor phase;           // [B, C] in (-0.5, 0.5]: cycles at the window centre
  torch::Tensor frequency;       // [B, C] Hz
  torch::Tensor amplitude;       // [B, C]
  torch::Tensor offset;          // [B, C]
};

class PaeImpl : public torch::nn::Module {
 public:
  explicit PaeImpl(const PaeOptions& options);
  PaeOutput forward(const torch::Tensor& x);
  // The encoder alone: every field of forward()'s output but reconstruction
  // (left undefined), computed by the same ops; labelling needs no decoder.
  PaeOutput encode(const torch::Tensor& x);
  const PaeOptions& options() const { return options_; }

 private:
  torch::Tensor centre(const torch::Tensor& x, const torch::Tensor& scale) const;

  PaeOptions options_;
  torch::nn::Conv1d conv1{nullptr}, conv2{nullptr}, deconv1{nullptr}, deconv2{nullptr};
  torch::nn::ModuleList phase_maps;
  torch::Tensor norm_scale, denorm_scale;  // parameters [1, 1, T]
  torch::Tensor times, freqs;              // buffers [T], [T / 2]
};
TORCH_MODULE(Pae);

}  // namespace trajaug
