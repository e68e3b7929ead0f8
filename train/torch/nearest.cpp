#include "train/torch/nearest.h"

#include <cmath>
#include <limits>

#include "motion/error.h"

namespace trajaug {

BatchNearest::BatchNearest(const FeatureIndex& index) : index_(index) {
  const FeatureMatrix& f = index.features();
  if (index.candidates().size() != static_cast<size_t>(f.frames)) fail("batch nearest: the index must hold every frame");
  x_ = torch::from_blob(const_cast<float*>(f.values.data()), {f.frames, f.dims}, torch::kFloat32);
  x_sq_ = x_.square().sum(1);
  norm_sq_.assign(x_sq_.data_ptr<float>(), x_sq_.data_ptr<float>() + f.frames);
}

void BatchNearest::search(const float* queries, int n, std::vector<SearchResult>& out) const {
  const FeatureMatrix& f = index_.features();
  torch::NoGradGuard no_grad;
  const torch::Tensor q = torch::from_blob(const_cast<float*>(queries), {n, f.dims}, torch::kFloat32);
  const torch::Tensor q_sq = q.square().sum(1, true);
  const torch::Tensor est = (q_sq + x_sq_.unsqueeze(0)).addmm_(q, x_.t(), 1.0, -2.0).contiguous();  // [n, frames]
  const float* e = est.data_ptr<float>();
  const float* qs = q_sq.data_ptr<float>();
  out.assign(static_cast<size_t>(n), SearchResult{});
  // The estimate's error is below (dims + 2) * 2^-24 * (|q| + |x|)^2 (the
  // terms' magnitudes times the rounding of their sums); 8x that for margin.
  const float gamma = 8.0f * static_cast<float>(f.dims + 2) * std::numeric_limits<float>::epsilon();
  float max_x = 0.0f;
  for (float v : norm_sq_) max_x = std::max(max_x, v);
  for (int i = 0; i < n; ++i) {
    const float* row = e + static_cast<size_t>(i) * f.frames;
    int best = 0;
    for (int j = 1; j < f.frames; ++j) {
      if (row[j] < row[best]) best = j;
    }
    const float bound = gamma * (std::sqrt(qs[i]) + std::sqrt(max_x)) * (std::sqrt(qs[i]) + std::sqrt(max_x));
    const float limit = row[best] + 2.0f * bound;
    SearchResult& r = out[static_cast<size_t>(i)];
    const float* query = queries + static_cast<size_t>(i) * f.dims;
    for (int j = 0; j < f.frames; ++j) {
      if (row[j] > limit) continue;
      const float c = index_.cost(query, j);
      if (c < r.cost) {
        r.cost = c;
        r.frame = j;
      }
    }
  }
}

}  // namespace trajaug
