#include "control/feature_search.h"

#include <algorithm>
#include <cstring>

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

constexpr int kLanes = FeatureIndex::kLanes;
constexpr float kInf = std::numeric_limits<float>::infinity();

// The kernels below are compiled for AVX-512, AVX2 and baseline x86-64 and
// picked at load time (GCC function multiversioning). A 16-float vector type
// is one register on AVX-512 and two or four on the others. Exactness rests on
// two things: each lane sums its squares in dimension order, as cost() does
// (and as the KD-tree this replaced did, so costs are unchanged), and no
// multiply-add is contracted (this file is compiled with -ffp-contract=off).
// So the costs are bit for bit cost()'s, and a box's bound is never above the
// cost of a frame inside it: each clamped difference is at most the frame's,
// and rounding is monotonic through the squares and the running sum. The same
// holds for a prefix of the dimensions, which lets a block be abandoned early.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define TRAJAUG_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define TRAJAUG_CLONES
#endif
#define TRAJAUG_INLINE inline __attribute__((always_inline))

typedef float V16 __attribute__((vector_size(kLanes * sizeof(float))));
typedef int32_t I16 __attribute__((vector_size(kLanes * sizeof(int32_t))));

// By reference: a vector passed by value would change the ABI between clones.
TRAJAUG_INLINE void load(V16& v, const float* p) { std::memcpy(&v, p, sizeof v); }

TRAJAUG_INLINE float min_lane(const V16& x) {
  V16 a = x;
  const I16 s8 = {8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7};
  const I16 s4 = {4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11};
  const I16 s2 = {2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13};
  const I16 s1 = {1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14};
  V16 b = __builtin_shuffle(a, s8);
  a = a < b ? a : b;
  b = __builtin_shuffle(a, s4);
  a = a < b ? a : b;
  b = __builtin_shuffle(a, s2);
  a = a < b ? a : b;
  b = __builtin_shuffle(a, s1);
  a = a < b ? a : b;
  return a[0];
}

// Offers the cheapest lane outside [lo, hi] of one block's costs to best.
TRAJAUG_INLINE void offer(const V16& acc, const int32_t* __restrict frames, int lo, int hi, SearchResult& best) {
  if (!(min_lane(acc) < best.cost)) return;
  for (int l = 0; l < kLanes; ++l) {
    const int f = frames[l];
    if (acc[l] < best.cost && !(f >= lo && f <= hi)) best = {f, acc[l]};
  }
}

// Adds one dimension's squared differences to a partial sum: the frames of a
// block, or the distances to a node's child boxes along that dimension.
TRAJAUG_INLINE void add_frames(V16& s, const float* __restrict x, float qd) {
  V16 a;
  load(a, x);
  a = qd - a;
  s += a * a;
}
TRAJAUG_INLINE void add_boxes(V16& s, const float* __restrict lo, const float* __restrict hi, float qd) {
  V16 l, h;
  load(l, lo);
  load(h, hi);
  const V16 zero = {};
  const V16 qv = zero + qd;
  V16 c = qv < l ? l : qv;
  c = c > h ? h : c;
  c = qv - c;
  s += c * c;
}

// The costs of one block's kLanes frames ([dims][kLanes]), each lane summed in
// dimension order as cost() sums.
TRAJAUG_INLINE void block_costs(const float* __restrict x, const float* __restrict q, int dims, V16& out) {
  V16 s = {};
  for (int d = 0; d < dims; ++d) add_frames(s, x + d * kLanes, q[d]);
  out = s;
}

// Lower bounds of the distance from q to each of a node's kLanes child boxes,
// summed in the same order.
TRAJAUG_INLINE void box_bounds(const float* __restrict lo, const float* __restrict hi, const float* __restrict q,
                               int dims, V16& out) {
  V16 s = {};
  for (int d = 0; d < dims; ++d) add_boxes(s, lo + d * kLanes, hi + d * kLanes, q[d]);
  out = s;
}

TRAJAUG_INLINE void scan_block(const float* __restrict x, const int32_t* __restrict frames, const float* __restrict q,
                               int dims, int lo, int hi, SearchResult& best) {
  V16 acc;
  block_costs(x, q, dims, acc);
  offer(acc, frames, lo, hi, best);
}

// scan_block for a block that is probably not the best (one the tree reached
// through a loose box): after the first kPrefix dimensions the partial sums,
// which only grow, already exceed the best in most lanes, and when they do in
// all the rest of the block is not read. The sums are the same as above.
constexpr int kPrefix = 12;
TRAJAUG_INLINE void scan_block_early_out(const float* __restrict x, const int32_t* __restrict frames,
                                         const float* __restrict q, int dims, int lo, int hi, SearchResult& best) {
  if (dims < 2 * kPrefix) return scan_block(x, frames, q, dims, lo, hi, best);
  V16 s = {};
  int d = 0;
  for (; d < kPrefix; ++d) add_frames(s, x + d * kLanes, q[d]);
  if (!(min_lane(s) < best.cost)) return;
  for (; d < dims; ++d) add_frames(s, x + d * kLanes, q[d]);
  offer(s, frames, lo, hi, best);
}

TRAJAUG_CLONES void scan_blocks(const float* __restrict values, const int32_t* __restrict frames, int blocks, int dims,
                                const float* __restrict q, int lo, int hi, SearchResult& best) {
  const size_t stride = static_cast<size_t>(dims) * kLanes;
  for (int b = 0; b < blocks; ++b) scan_block(values + b * stride, frames + static_cast<size_t>(b) * kLanes, q, dims, lo, hi, best);
}

struct TreeView {
  const float* values;
  const int32_t* frames;
  const int32_t* children;  // [nodes][kLanes + 1]: kLanes references, then the count
  const float* box_lo;
  const float* box_hi;
  int dims;
  int32_t root;
};

// Depth first, children in increasing order of their boxes' lower bounds; a
// subtree is entered only while its bound is below the best cost so far.
TRAJAUG_CLONES void tree_search(const TreeView& v, const float* __restrict q, int lo, int hi, SearchResult& best) {
  struct Entry {
    float bound;
    int32_t ref;
  };
  Entry stack[kLanes * 10];  // at most kLanes - 1 per level below the one being expanded
  int top = 0;
  stack[top++] = {0.0f, v.root};
  const size_t box_stride = static_cast<size_t>(v.dims) * kLanes;
  while (top > 0) {
    const Entry e = stack[--top];
    if (!(e.bound < best.cost)) continue;
    if (e.ref < 0) {
      const size_t b = static_cast<size_t>(~e.ref);
      scan_block_early_out(v.values + b * box_stride, v.frames + b * kLanes, q, v.dims, lo, hi, best);
      continue;
    }
    V16 acc;
    box_bounds(v.box_lo + e.ref * box_stride, v.box_hi + e.ref * box_stride, q, v.dims, acc);
    const int32_t* ch = v.children + static_cast<size_t>(e.ref) * (kLanes + 1);
    const int count = ch[kLanes];
    // Insertion sort, most expensive first, so the cheapest is popped first.
    const int base = top;
    for (int l = 0; l < count; ++l) {
      const float b = acc[l];
      if (!(b < best.cost)) continue;
      int i = top++;
      while (i > base && stack[i - 1].bound < b) {
        stack[i] = stack[i - 1];
        --i;
      }
      stack[i] = {b, ch[l]};
    }
  }
}

}  // namespace

FeatureIndex::FeatureIndex(const FeatureMatrix& features, std::vector<uint32_t> candidates)
    : features_(features), candidates_(std::move(candidates)) {
  if (candidates_.empty()) fail("search: an index needs at least one candidate frame");
  if (features_.dims < 1 || features_.dims > 256) fail("search: {} feature dimensions (1 to 256 supported)", features_.dims);
  if (candidates_.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max() / 2)) {
    fail("search: {} candidate frames exceed the cap of 2^30", candidates_.size());
  }
  for (uint32_t f : candidates_) {
    if (f >= static_cast<uint32_t>(features_.frames)) fail("search: candidate frame {} is outside the {} frames", f, features_.frames);
  }
  dims_ = features_.dims;
  build();
}

namespace {

// Splits order[begin, end) at `mid` along the dimension of largest variance
// (estimated on at most ~1k of the points). Variance, not range: a few outlying
// frames would otherwise pick the split, and the boxes come out looser (in the
// bench, a third more boxes and blocks visited per query).
void median_split(const FeatureMatrix& m, std::vector<uint32_t>& order, size_t begin, size_t mid, size_t end) {
  const size_t n = end - begin;
  const size_t step = std::max<size_t>(1, n / 1024);
  int best_dim = 0;
  double best_var = -1.0;
  for (int d = 0; d < m.dims; ++d) {
    double s = 0.0, s2 = 0.0;
    size_t k = 0;
    for (size_t i = begin; i < end; i += step, ++k) {
      const double x = m.row(static_cast<int>(order[i]))[d];
      s += x;
      s2 += x * x;
    }
    const double mean = s / static_cast<double>(k);
    const double var = s2 / static_cast<double>(k) - mean * mean;
    if (var > best_var) {
      best_var = var;
      best_dim = d;
    }
  }
  std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](uint32_t a, uint32_t b) {
    return m.row(static_cast<int>(a))[best_dim] < m.row(static_cast<int>(b))[best_dim];
  });
}

}  // namespace

// A node over blocks [leaf_lo, leaf_hi) whose children hold at most `cap`
// blocks each: the points are split in two at a child boundary, recursively,
// until each group is one child's, so every child is a compact region.
int32_t FeatureIndex::build_node(int leaf_lo, int leaf_hi, int cap, std::vector<uint32_t>& order) {
  const int leaves = leaf_hi - leaf_lo;
  if (leaves == 1) return ~leaf_lo;
  while (cap > 1 && (leaves + cap - 1) / cap == 1) cap /= kLanes;
  const int id = nodes();
  children_.resize(children_.size() + kLanes + 1, 0);
  const size_t n = order.size();
  auto point = [&](int leaf) { return std::min(static_cast<size_t>(leaf) * kLanes, n); };
  struct Group {
    int lo, hi;
  };
  std::vector<Group> groups;
  // Split [a, b) into `k` groups of `cap` blocks (the last may be short).
  auto split = [&](auto&& self, int a, int b, int k) -> void {
    if (k == 1) {
      groups.push_back({a, b});
      return;
    }
    const int kl = (k + 1) / 2;
    const int m = a + kl * cap;
    median_split(features_, order, point(a), point(m), point(b));
    self(self, a, m, kl);
    self(self, m, b, k - kl);
  };
  split(split, leaf_lo, leaf_hi, (leaves + cap - 1) / cap);
  for (size_t i = 0; i < groups.size(); ++i) {
    const int32_t c = build_node(groups[i].lo, groups[i].hi, cap / kLanes, order);
    children_[static_cast<size_t>(id) * (kLanes + 1) + i] = c;
  }
  children_[static_cast<size_t>(id) * (kLanes + 1) + kLanes] = static_cast<int32_t>(groups.size());
  return id;
}

void FeatureIndex::set_child_box(int node, int lane, int32_t child) {
  const size_t stride = static_cast<size_t>(dims_) * kLanes;
  float* lo = box_lo_.data() + node * stride;
  float* hi = box_hi_.data() + node * stride;
  for (int d = 0; d < dims_; ++d) {
    float a = kInf, b = -kInf;
    if (child < 0) {
      const size_t blk = static_cast<size_t>(~child);
      for (int l = 0; l < kLanes; ++l) {
        if (block_frames_[blk * kLanes + l] < 0) continue;
        const float x = block_values_[blk * stride + d * kLanes + l];
        a = std::min(a, x);
        b = std::max(b, x);
      }
    } else {
      const float* clo = box_lo_.data() + child * stride + d * kLanes;
      const float* chi = box_hi_.data() + child * stride + d * kLanes;
      for (int l = 0; l < children_[static_cast<size_t>(child) * (kLanes + 1) + kLanes]; ++l) {
        a = std::min(a, clo[l]);
        b = std::max(b, chi[l]);
      }
    }
    lo[d * kLanes + lane] = a;
    hi[d * kLanes + lane] = b;
  }
}

void FeatureIndex::build() {
  const size_t n = candidates_.size();
  blocks_ = static_cast<int>((n + kLanes - 1) / kLanes);
  std::vector<uint32_t> order = candidates_;
  int cap = 1;  // blocks per child of the root
  while (static_cast<long>(cap) * kLanes < blocks_) cap *= kLanes;
  children_.clear();
  root_ = build_node(0, blocks_, cap, order);

  const size_t stride = static_cast<size_t>(dims_) * kLanes;
  block_values_.assign(static_cast<size_t>(blocks_) * stride, kInf);
  block_frames_.assign(static_cast<size_t>(blocks_) * kLanes, -1);
  for (size_t i = 0; i < n; ++i) {
    const size_t b = i / kLanes, l = i % kLanes;
    const float* row = features_.row(static_cast<int>(order[i]));
    for (int d = 0; d < dims_; ++d) block_values_[b * stride + d * kLanes + l] = row[d];
    block_frames_[i] = static_cast<int32_t>(order[i]);
  }
  // Children are made after their parents, so the reverse order has every
  // child's boxes ready before its parent unites them.
  box_lo_.assign(static_cast<size_t>(nodes()) * stride, kInf);
  box_hi_.assign(static_cast<size_t>(nodes()) * stride, -kInf);
  for (int id = nodes() - 1; id >= 0; --id) {
    const int32_t* ch = children_.data() + static_cast<size_t>(id) * (kLanes + 1);
    for (int l = 0; l < ch[kLanes]; ++l) set_child_box(id, l, ch[l]);
  }
}

float FeatureIndex::cost(const float* query, int frame) const {
  const float* row = features_.row(frame);
  float d = 0.0f;
  for (int c = 0; c < features_.dims; ++c) {
    const float x = query[c] - row[c];
    d += x * x;  // dimension order: the order every path sums in
  }
  return d;
}

SearchResult FeatureIndex::search(const float* query, int exclude_lo, int exclude_hi, float bound) const {
  SearchResult best{-1, bound};
  if (root_ < 0) {
    scan_blocks(block_values_.data(), block_frames_.data(), blocks_, dims_, query, exclude_lo, exclude_hi, best);
    return best;
  }
  const TreeView v{block_values_.data(), block_frames_.data(), children_.data(), box_lo_.data(), box_hi_.data(),
                   dims_, root_};
  tree_search(v, query, exclude_lo, exclude_hi, best);
  return best;
}

SearchResult FeatureIndex::brute_force_simd(const float* query, int exclude_lo, int exclude_hi, float bound) const {
  SearchResult best{-1, bound};
  scan_blocks(block_values_.data(), block_frames_.data(), blocks_, dims_, query, exclude_lo, exclude_hi, best);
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
