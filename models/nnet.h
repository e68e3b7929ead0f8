#pragma once
// Flat feed-forward networks on Eigen, no LibTorch: the run-time form of the
// Learned Motion Matching nets, and Holden's `nnet .bin` format
// (orangeduck/Motion-Matching `save_network`), little-endian:
//
//   int32 n, float32[n]   input mean        int32 n, float32[n]  input std
//   int32 n, float32[n]   output mean       int32 n, float32[n]  output std
//   int32 L               layer count
//   per layer: int32 rows (inputs), int32 cols (outputs), float32[rows*cols]
//              row-major weights, then int32 n, float32[n] bias
//
// Evaluation: x = (in - in_mean) / in_std; x = x W + b per layer, ReLU after
// every layer but the last; out = x * out_std + out_mean.

#include <string>
#include <vector>

#include <Eigen/Core>

namespace trajaug {

struct FlatLayer {
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> weight;  // [inputs x outputs]
  Eigen::VectorXf bias;                                                         // [outputs]
};

struct FlatNet {
  Eigen::VectorXf input_mean, input_std, output_mean, output_std;
  std::vector<FlatLayer> layers;

  int inputs() const { return static_cast<int>(input_mean.size()); }
  int outputs() const { return static_cast<int>(output_mean.size()); }
  // Throws Error on inconsistent sizes, non-finite values or a zero std.
  void validate() const;
  // out[outputs()] from in[inputs()]; allocation-free after the first call with
  // the same scratch.
  void evaluate(const float* in, float* out, std::vector<Eigen::VectorXf>& scratch) const;
};

FlatNet read_nnet(const std::string& path);
void write_nnet(const std::string& path, const FlatNet& net);  // atomic

// Holden's `features.bin`: uint32 F, uint32 D, float32[F*D] features; uint32 D,
// float32[D] offsets; uint32 D, float32[D] scales. `latent.bin`: uint32 F,
// uint32 D, float32[F*D].
struct HoldenFeatures {
  int frames = 0, dims = 0;
  std::vector<float> values, offset, scale;
};
HoldenFeatures read_holden_features(const std::string& path);
void write_holden_features(const std::string& path, const HoldenFeatures& f);
struct HoldenLatent {
  int frames = 0, dims = 0;
  std::vector<float> values;
};
HoldenLatent read_holden_latent(const std::string& path);
void write_holden_latent(const std::string& path, const HoldenLatent& l);

}  // namespace trajaug
