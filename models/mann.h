#pragma once
// The phase-based MANN at run time, on Eigen (no LibTorch): the gating network
// (hidden layer, ELU, softmax over the experts) blends the experts of each
// motion layer; since each layer is linear before its ELU, blending the
// weights and blending the experts' outputs are the same, and the latter is
// what is computed. Normalisation of X, G and Y is part of the net.
//
// File `mann.bin`: char[4] "TAMN", uint32 version 2, uint64 body size, body,
// uint32 CRC-32 (motion/file_io.h framing); layout in docs/FORMATS.md.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "models/mann_layout.h"

namespace trajaug {

struct MannNet {
  MannLayout layout;
  std::vector<int> skeleton_parents;  // the database's (bone 0 = -1)
  std::vector<int> contact_bones;     // the database's contact joints
  std::vector<float> bone_lengths;    // |offset| per bone (0 for the root)
  float fps = 60.0f;
  int experts = 8;
  Eigen::MatrixXf gating_w0, gating_w1;  // [out x in]
  Eigen::VectorXf gating_b0, gating_b1;
  std::vector<std::vector<Eigen::MatrixXf>> weights;  // [layer][expert] [out x in]
  std::vector<std::vector<Eigen::VectorXf>> biases;   // [layer][expert] [out]
  Eigen::VectorXf x_mean, x_std, g_mean, g_std, y_mean, y_std;
  // The training data's mean phase amplitude per gait class and channel,
  // [class * channels + c] (classes as ControlInput::gait_class(); 0 where the
  // data has no frame of a class). The run-time controller keeps the
  // amplitude of a moving gait from collapsing to the idle level with it.
  std::vector<float> gait_amplitude;

  void validate() const;  // throws Error on inconsistent sizes or non-finite values
  // y [y_size] raw from x [x_size], g [g_size] raw; `alpha` gets the gate weights.
  void evaluate(const float* x, const float* g, float* y, std::vector<float>* alpha = nullptr) const;
  // evaluate() of n inputs at once (alpha[j] may be null): each motion layer's
  // weights stream through memory once for all n, so n controllers stepped
  // together cost little more than one where the experts do not fit the cache.
  // Each y[j] equals evaluate()'s for the same input bit for bit.
  void evaluate_batch(int n, const float* const* x, const float* const* g, float* const* y,
                      std::vector<float>* const* alpha) const;
};

void write_mann(const std::string& path, const MannNet& net);
MannNet read_mann(const std::string& path);

}  // namespace trajaug
