#pragma once
// A MANN net of random weights, for run-time tests (and benchmarks): the
// controller's mechanics and cost do not depend on the weights.

#include <cstdint>
#include <vector>

#include "models/mann.h"
#include "motion/random.h"

namespace trajaug::test_fixture {

// Fills the weights of `n` (whose layout is set): `experts` experts of three
// layers with `hidden` units, a gating network with `gating_hidden` units.
// Gating weights are uniform in +-gating_scale, expert weights in
// +-weight_scale, drawn from Random(seed) in a fixed order (gating w0, b0, w1,
// b1; then per layer, per expert, weight and bias). Identity input
// normalisation, output std 0.01, unit gait amplitudes.
inline void randomise_mann_weights(MannNet& n, int experts, int gating_hidden, int hidden, float gating_scale,
                                   float weight_scale, uint64_t seed) {
  const MannLayout& l = n.layout;
  Random r(seed);
  auto rnd = [&r](int rows, int cols, float scale) {
    Eigen::MatrixXf m(rows, cols);
    for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(r.uniform(-scale, scale));
    return m;
  };
  n.experts = experts;
  n.gating_w0 = rnd(gating_hidden, l.g_size(), gating_scale);
  n.gating_b0 = rnd(gating_hidden, 1, gating_scale);
  n.gating_w1 = rnd(experts, gating_hidden, gating_scale);
  n.gating_b1 = rnd(experts, 1, gating_scale);
  const std::vector<int> sizes = {l.x_size(), hidden, hidden, l.y_size()};
  n.weights.assign(3, {});
  n.biases.assign(3, {});
  for (int k = 0; k < 3; ++k) {
    for (int e = 0; e < experts; ++e) {
      n.weights[k].push_back(rnd(sizes[k + 1], sizes[k], weight_scale));
      n.biases[k].push_back(rnd(sizes[k + 1], 1, weight_scale));
    }
  }
  n.x_mean = Eigen::VectorXf::Zero(l.x_size());
  n.x_std = Eigen::VectorXf::Ones(l.x_size());
  n.g_mean = Eigen::VectorXf::Zero(l.g_size());
  n.g_std = Eigen::VectorXf::Ones(l.g_size());
  n.y_mean = Eigen::VectorXf::Zero(l.y_size());
  n.y_std = Eigen::VectorXf::Constant(l.y_size(), 0.01f);
  n.gait_amplitude.assign(static_cast<size_t>(MannLayout::kGaitClasses) * l.channels, 1.0f);
}

}  // namespace trajaug::test_fixture
