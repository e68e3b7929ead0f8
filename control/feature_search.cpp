#include "control/feature_search.h"

#include <nanoflann.hpp>

#include "motion/error.h"

namespace trajaug {

std::vector<uint32_t> search_candidates(const MotionDatabase& db, int ignore_range_end) {
  std::vector<uint32_t> out;
  for (const ClipRange& r : db.ranges) {
    for (int f = r.start; f < r.stop - ignore_range_end; ++f) out.push_back(static_cast<uint32_t>(f));
  }
  if (out.empty()) {
    fail("search: no candidate frames: every range is shorter than the {} frames kept clear of range ends",
         ignore_range_end);
  }
  return out;
}

namespace {

// nanoflann's view of the candidate rows.
struct Rows {
  const FeatureMatrix* m;
  const std::vector<uint32_t>* candidates;
  size_t kdtree_get_point_count() const { return candidates->size(); }
  float kdtree_get_pt(uint32_t i, size_t d) const { return m->row(static_cast<int>((*candidates)[i]))[d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;
  }
};

// Keeps the single best point outside the excluded window.
struct BestResult {
  using DistanceType = float;
  using IndexType = uint32_t;
  const std::vector<uint32_t>* candidates;
  int lo, hi;
  float best = std::numeric_limits<float>::infinity();
  int frame = -1;
  size_t size() const { return frame < 0 ? 0 : 1; }
  bool full() const { return true; }
  bool addPoint(float d, uint32_t i) {
    const int f = static_cast<int>((*candidates)[i]);
    if (f >= lo && f <= hi) return true;
    if (d < best) {
      best = d;
      frame = f;
    }
    return true;
  }
  float worstDist() const { return best; }
};

using Metric = nanoflann::L2_Simple_Adaptor<float, Rows, float, uint32_t>;
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<Metric, Rows, -1, uint32_t>;

}  // namespace

struct FeatureIndex::Tree {
  Rows rows;
  KdTree tree;
  Tree(const FeatureMatrix& m, const std::vector<uint32_t>& c, int leaf)
      : rows{&m, &c}, tree(m.dims, rows, nanoflann::KDTreeSingleIndexAdaptorParams(leaf)) {
    tree.buildIndex();
  }
};

FeatureIndex::FeatureIndex(const FeatureMatrix& features, std::vector<uint32_t> candidates, int leaf_size)
    : features_(features), candidates_(std::move(candidates)) {
  if (candidates_.empty()) fail("search: an index needs at least one candidate frame");
  if (features_.dims > 256) fail("search: {} feature dimensions exceed the cap of 256", features_.dims);
  for (uint32_t f : candidates_) {
    if (f >= static_cast<uint32_t>(features_.frames)) fail("search: candidate frame {} is outside the {} frames", f, features_.frames);
  }
  tree_ = std::make_unique<Tree>(features_, candidates_, leaf_size);
  padded_dims_ = (features_.dims + 7) / 8 * 8;
  padded_.assign(candidates_.size() * padded_dims_, 0.0f);
  for (size_t i = 0; i < candidates_.size(); ++i) {
    std::copy(features_.row(static_cast<int>(candidates_[i])), features_.row(static_cast<int>(candidates_[i])) + features_.dims,
              padded_.begin() + i * padded_dims_);
  }
}

FeatureIndex::~FeatureIndex() = default;

float FeatureIndex::cost(const float* query, int frame) const {
  const float* row = features_.row(frame);
  float d = 0.0f;
  for (int c = 0; c < features_.dims; ++c) {
    const float x = query[c] - row[c];
    d += x * x;  // same order and precision as the KD-tree's metric
  }
  return d;
}

SearchResult FeatureIndex::search(const float* query, int exclude_lo, int exclude_hi, float bound) const {
  BestResult result{&candidates_, exclude_lo, exclude_hi, bound};
  tree_->tree.findNeighbors(result, query, nanoflann::SearchParams());
  return {result.frame, result.best};
}

SearchResult FeatureIndex::brute_force_simd(const float* query, int exclude_lo, int exclude_hi, float bound) const {
  constexpr int kLanes = 8;
  float q[256];
  std::fill(q, q + padded_dims_, 0.0f);
  std::copy(query, query + features_.dims, q);
  SearchResult best{-1, bound};
  const size_t n = candidates_.size();
  for (size_t i = 0; i < n; ++i) {
    const float* row = padded_.data() + i * padded_dims_;
    float acc[kLanes] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int c = 0; c < padded_dims_; c += kLanes) {
      for (int k = 0; k < kLanes; ++k) {
        const float d = q[c + k] - row[c + k];
        acc[k] += d * d;
      }
    }
    const float d = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    if (d < best.cost) {
      const int frame = static_cast<int>(candidates_[i]);
      if (frame >= exclude_lo && frame <= exclude_hi) continue;
      best = {frame, d};
    }
  }
  return best;
}

SearchResult FeatureIndex::brute_force(const float* query, int exclude_lo, int exclude_hi, float bound) const {
  SearchResult best{-1, bound};
  for (uint32_t f : candidates_) {
    const int frame = static_cast<int>(f);
    if (frame >= exclude_lo && frame <= exclude_hi) continue;
    const float d = cost(query, frame);
    if (d < best.cost) best = {frame, d};
  }
  return best;
}

}  // namespace trajaug
