#pragma once
// Exact nearest neighbours of a batch of queries over a feature matrix: the
// squared distances of the whole batch come from one matrix product
// (|q|^2 - 2 q.x + |x|^2, fast on the BLAS), and every frame whose estimate
// is within that product's float rounding bound of the best is re-scored
// exactly (FeatureIndex::cost), so the answer is the exact nearest neighbour
// (ties: the lowest frame), as FeatureIndex::search gives, at a fraction of
// the cost for noisy queries far from the data (the projector's targets).

#include <vector>

#include <torch/torch.h>

#include "control/feature_search.h"

namespace trajaug {

class BatchNearest {
 public:
  // Every frame of `index` is a candidate; `index` must outlive this.
  explicit BatchNearest(const FeatureIndex& index);
  // queries [n x dims] row-major -> the nearest frame and its exact squared distance.
  void search(const float* queries, int n, std::vector<SearchResult>& out) const;

 private:
  const FeatureIndex& index_;
  torch::Tensor x_;      // [frames, dims]
  torch::Tensor x_sq_;   // [frames]
  std::vector<float> norm_sq_;
};

}  // namespace trajaug
