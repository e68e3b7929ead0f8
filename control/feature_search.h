#pragma once
// Nearest-neighbour search over a FeatureMatrix (squared Euclidean distance in
// the normalised, weighted feature space). FeatureIndex holds an exact nanoflann
// KD-tree over the candidate frames; brute_force() is the oracle it must agree
// with. Both can exclude a window of frames (the current clip's surroundings).
// Exact ties resolve to whichever frame is met first, so on a tie the two paths
// agree on the cost, not necessarily on the frame.

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "control/features.h"
#include "motion/database.h"

namespace trajaug {

struct SearchResult {
  int frame = -1;
  float cost = std::numeric_limits<float>::infinity();
};

// Frames that may be jumped to: at least `ignore_range_end` frames before the end
// of their range (a jump there would run out of clip at once).
std::vector<uint32_t> search_candidates(const MotionDatabase& db, int ignore_range_end);

class FeatureIndex {
 public:
  FeatureIndex(const FeatureMatrix& features, std::vector<uint32_t> candidates, int leaf_size = 16);
  ~FeatureIndex();
  FeatureIndex(const FeatureIndex&) = delete;
  FeatureIndex& operator=(const FeatureIndex&) = delete;

  // Best candidate for a normalised query [dims], skipping frames in
  // [exclude_lo, exclude_hi] (pass an empty window, lo > hi, to skip none).
  // `bound`: a warm start (e.g. the playing frame's cost): only candidates
  // strictly cheaper are looked for, which lets the tree prune more; when none
  // is, the result is {-1, bound}.
  SearchResult search(const float* query, int exclude_lo = 1, int exclude_hi = 0,
                      float bound = std::numeric_limits<float>::infinity()) const;
  SearchResult brute_force(const float* query, int exclude_lo = 1, int exclude_hi = 0,
                           float bound = std::numeric_limits<float>::infinity()) const;
  // The same scan over a padded copy of the candidate rows, 8 floats at a time
  // (the compiler vectorises it): the fast baseline. Its sums run in another
  // order, so costs agree with the others to rounding, not bit for bit.
  SearchResult brute_force_simd(const float* query, int exclude_lo = 1, int exclude_hi = 0,
                                float bound = std::numeric_limits<float>::infinity()) const;
  // Squared distance from the query to one frame's features.
  float cost(const float* query, int frame) const;

  const FeatureMatrix& features() const { return features_; }
  const std::vector<uint32_t>& candidates() const { return candidates_; }

 private:
  struct Tree;
  const FeatureMatrix& features_;
  std::vector<uint32_t> candidates_;
  int padded_dims_ = 0;
  std::vector<float> padded_;  // [candidates x padded_dims_], zero padding
  std::unique_ptr<Tree> tree_;
};

}  // namespace trajaug
