#pragma once
// Exact nearest-neighbour search over a FeatureMatrix (squared Euclidean
// distance in the normalised, weighted feature space).
//
// FeatureIndex copies the candidate frames into blocks of kLanes frames, each
// feature dimension contiguous inside a block ([block][dim][lane]), so one
// vector instruction handles kLanes frames. The blocks are ordered by a
// recursive median partition of the candidates (a spatial order, not time
// order), and a kLanes-ary tree of axis-aligned bounding boxes sits over them:
// every node holds its children's boxes in the same lane layout, so the lower
// bounds of all its children come out of one pass.
//
// search() walks the tree depth first, cheapest box first, and skips every box
// whose lower bound is not below the best cost so far; brute_force_simd() scans
// every block; brute_force() is the scalar oracle both must agree with. All
// three sum the squared differences in dimension order without contraction, so
// their costs are bit for bit equal to cost(), and a box's bound never exceeds
// the computed cost of a frame inside it: the search is exact, not approximate.
// Exact ties resolve to whichever frame each path meets first, so on a tie the
// paths agree on the cost, not necessarily on the frame.
//
// All three can exclude a window of frames (the current clip's surroundings)
// and take a warm start `bound`.

#include <cstdint>
#include <limits>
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
  static constexpr int kLanes = 16;  // frames per block, children per tree node

  // Keeps a reference to `features` (which must outlive the index) and a
  // blocked copy of the candidate rows. Throws Error when there are no
  // candidates, more than 256 dimensions, or a candidate outside the frames.
  FeatureIndex(const FeatureMatrix& features, std::vector<uint32_t> candidates);

  // Best candidate for a normalised query [dims], skipping frames in
  // [exclude_lo, exclude_hi] (pass an empty window, lo > hi, to skip none).
  // `bound`: a warm start (e.g. the playing frame's cost): only candidates
  // strictly cheaper are looked for, which lets the search prune more; when
  // none is, the result is {-1, bound}. The query must be finite.
  SearchResult search(const float* query, int exclude_lo = 1, int exclude_hi = 0,
                      float bound = std::numeric_limits<float>::infinity()) const;
  // The scalar oracle: every candidate, in candidate order.
  SearchResult brute_force(const float* query, int exclude_lo = 1, int exclude_hi = 0,
                           float bound = std::numeric_limits<float>::infinity()) const;
  // Every block, kLanes frames at a time (AVX-512 / AVX2 / baseline, picked at
  // load time): the memory-speed baseline. Same costs as brute_force.
  SearchResult brute_force_simd(const float* query, int exclude_lo = 1, int exclude_hi = 0,
                                float bound = std::numeric_limits<float>::infinity()) const;
  // Squared distance from the query to one frame's features.
  float cost(const float* query, int frame) const;

  const FeatureMatrix& features() const { return features_; }
  const std::vector<uint32_t>& candidates() const { return candidates_; }
  int blocks() const { return blocks_; }
  int nodes() const { return static_cast<int>(children_.size() / (kLanes + 1)); }

 private:
  void build();
  int32_t build_node(int leaf_lo, int leaf_hi, int cap, std::vector<uint32_t>& order);
  void set_child_box(int node, int lane, int32_t child);

  const FeatureMatrix& features_;
  std::vector<uint32_t> candidates_;
  int dims_ = 0;
  int blocks_ = 0;
  std::vector<float> block_values_;   // [blocks][dims][kLanes]; unused lanes are far away
  std::vector<int32_t> block_frames_; // [blocks][kLanes]; unused lanes -1
  // Per node kLanes child references (>= 0 a node, < 0 the block ~ref), then
  // the number of children.
  std::vector<int32_t> children_;       // [nodes][kLanes + 1]
  std::vector<float> box_lo_, box_hi_;  // [nodes][dims][kLanes]: each child's box
  int32_t root_ = 0;                    // a child reference
};

}  // namespace trajaug
