#include "augment/feature_search.h"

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
  for (uint32_t f : candidates_) {
    if (f >= static_cast<uint32_t>(features_.frames)) fail("search: candidate frame {} is outside the {} frames", f, features_.frames);
  }
  tree_ = std::make_unique<Tree>(features_, candidates_, leaf_size);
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

SearchResult FeatureIndex::search(const float* query, int exclude_lo, int exclude_hi) const {
  BestResult result{&candidates_, exclude_lo, exclude_hi};
  tree_->tree.findNeighbors(result, query, nanoflann::SearchParams());
  return {result.frame, result.best};
}

SearchResult FeatureIndex::brute_force(const float* query, int exclude_lo, int exclude_hi) const {
  SearchResult best;
  for (uint32_t f : candidates_) {
    const int frame = static_cast<int>(f);
    if (frame >= exclude_lo && frame <= exclude_hi) continue;
    const float d = cost(query, frame);
    if (d < best.cost) best = {frame, d};
  }
  return best;
}

}  // namespace trajaug
