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

// The kernels below work on kLanes floats at a time held as kLanes / W native
// vectors of W floats, and are compiled three times (GCC function
// multiversioning, picked at load time): W = 16 for AVX-512, 8 for AVX2, 4 for
// baseline x86-64. (One 16-float vector type for every target, as before,
// left AVX2 with its accumulators spilled to the stack on every dimension:
// 16x slower than it should be on a machine without AVX-512.) Exactness rests
// on two things: each lane sums its squares in dimension order, as cost()
// does (and as the KD-tree this replaced did, so costs are unchanged), and no
// multiply-add is contracted (this file is compiled with -ffp-contract=off).
// So the costs are bit for bit cost()'s on every target, and a box's bound is
// never above the cost of a frame inside it: each clamped difference is at
// most the frame's, and rounding is monotonic through the squares and the
// running sum. The same holds for a prefix of the dimensions, which lets a
// block be abandoned early.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define TRAJAUG_MULTIVERSION 1
#else
#define TRAJAUG_MULTIVERSION 0
#endif
#define TRAJAUG_INLINE inline __attribute__((always_inline))

// kLanes floats as kLanes / W vectors of W floats.
template <int W>
struct Pack {
  static constexpr int kParts = kLanes / W;
  typedef float V __attribute__((vector_size(W * sizeof(float))));
  V part[kParts];
  float lane(int l) const { return part[l / W][l % W]; }
};

template <int W>
TRAJAUG_INLINE void clear(Pack<W>& p) {
  for (int k = 0; k < Pack<W>::kParts; ++k) p.part[k] = typename Pack<W>::V{};
}

// The smallest of one vector's W lanes (compare-and-select, halving).
typedef float F16 __attribute__((vector_size(16 * sizeof(float))));
typedef float F8 __attribute__((vector_size(8 * sizeof(float))));
typedef float F4 __attribute__((vector_size(4 * sizeof(float))));
typedef int32_t I16 __attribute__((vector_size(16 * sizeof(int32_t))));
typedef int32_t I8 __attribute__((vector_size(8 * sizeof(int32_t))));
typedef int32_t I4 __attribute__((vector_size(4 * sizeof(int32_t))));
// By reference: a vector passed or returned by value would change the ABI
// between the versions.
TRAJAUG_INLINE float min_of(const F4& x) {
  F4 a = x;
  F4 b = __builtin_shuffle(a, I4{2, 3, 0, 1});
  a = a < b ? a : b;
  b = __builtin_shuffle(a, I4{1, 0, 3, 2});
  a = a < b ? a : b;
  return a[0];
}
TRAJAUG_INLINE float min_of(const F8& x) {
  F8 a = x;
  F8 b = __builtin_shuffle(a, I8{4, 5, 6, 7, 0, 1, 2, 3});
  a = a < b ? a : b;
  b = __builtin_shuffle(a, I8{2, 3, 0, 1, 6, 7, 4, 5});
  a = a < b ? a : b;
  b = __builtin_shuffle(a, I8{1, 0, 3, 2, 5, 4, 7, 6});
  a = a < b ? a : b;
  return a[0];
}
TRAJAUG_INLINE float min_of(const F16& x) {
  F16 a = x;
  F16 b = __builtin_shuffle(a, I16{8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7});
  a = a < b ? a : b;
  b = __builtin_shuffle(a, I16{4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11});
  a = a < b ? a : b;
  b = __builtin_shuffle(a, I16{2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13});
  a = a < b ? a : b;
  b = __builtin_shuffle(a, I16{1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14});
  a = a < b ? a : b;
  return a[0];
}

template <int W>
TRAJAUG_INLINE float min_lane(const Pack<W>& p) {
  typename Pack<W>::V m = p.part[0];
  for (int k = 1; k < Pack<W>::kParts; ++k) m = m < p.part[k] ? m : p.part[k];
  return min_of(m);
}

// Offers the cheapest lane outside [lo, hi] of one block's costs to best.
template <int W>
TRAJAUG_INLINE void offer(const Pack<W>& acc, const int32_t* __restrict frames, int lo, int hi, SearchResult& best) {
  if (!(min_lane(acc) < best.cost)) return;
  for (int l = 0; l < kLanes; ++l) {
    const int f = frames[l];
    const float c = acc.lane(l);
    if (c < best.cost && !(f >= lo && f <= hi)) best = {f, c};
  }
}

// Adds one dimension's squared differences to a partial sum: the frames of a
// block, or the distances to a node's child boxes along that dimension.
template <int W>
TRAJAUG_INLINE void add_frames(Pack<W>& s, const float* __restrict x, float qd) {
  typedef typename Pack<W>::V V;
  for (int k = 0; k < Pack<W>::kParts; ++k) {
    V a;
    std::memcpy(&a, x + k * W, sizeof a);
    a = qd - a;
    s.part[k] += a * a;
  }
}
template <int W>
TRAJAUG_INLINE void add_boxes(Pack<W>& s, const float* __restrict lo, const float* __restrict hi, float qd) {
  typedef typename Pack<W>::V V;
  const V qv = V{} + qd;
  for (int k = 0; k < Pack<W>::kParts; ++k) {
    V l, h;
    std::memcpy(&l, lo + k * W, sizeof l);
    std::memcpy(&h, hi + k * W, sizeof h);
    V c = qv < l ? l : qv;
    c = c > h ? h : c;
    c = qv - c;
    s.part[k] += c * c;
  }
}

// The costs of one block's kLanes frames ([dims][kLanes]), each lane summed in
// dimension order as cost() sums, then offered to best.
template <int W>
TRAJAUG_INLINE void scan_block(const float* __restrict x, const int32_t* __restrict frames, const float* __restrict q,
                               int dims, int lo, int hi, SearchResult& best) {
  Pack<W> acc;
  clear(acc);
  for (int d = 0; d < dims; ++d) add_frames(acc, x + d * kLanes, q[d]);
  offer(acc, frames, lo, hi, best);
}

// scan_block for a block that is probably not the best (one the tree reached
// through a loose box): after the first kPrefix dimensions the partial sums,
// which only grow, already exceed the best in most lanes, and when they do in
// all the rest of the block is not read. The sums are the same as above.
constexpr int kPrefix = 12;
template <int W>
TRAJAUG_INLINE void scan_block_early_out(const float* __restrict x, const int32_t* __restrict frames,
                                         const float* __restrict q, int dims, int lo, int hi, SearchResult& best) {
  if (dims < 2 * kPrefix) return scan_block<W>(x, frames, q, dims, lo, hi, best);
  Pack<W> s;
  clear(s);
  int d = 0;
  for (; d < kPrefix; ++d) add_frames(s, x + d * kLanes, q[d]);
  if (!(min_lane(s) < best.cost)) return;
  for (; d < dims; ++d) add_frames(s, x + d * kLanes, q[d]);
  offer(s, frames, lo, hi, best);
}

template <int W>
TRAJAUG_INLINE void scan_blocks_w(const float* __restrict values, const int32_t* __restrict frames, int blocks,
                                  int dims, const float* __restrict q, int lo, int hi, SearchResult& best) {
  const size_t stride = static_cast<size_t>(dims) * kLanes;
  for (int b = 0; b < blocks; ++b) {
    scan_block<W>(values + b * stride, frames + static_cast<size_t>(b) * kLanes, q, dims, lo, hi, best);
  }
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
template <int W>
TRAJAUG_INLINE void tree_search_w(const TreeView& v, const float* __restrict q, int lo, int hi, SearchResult& best) {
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
      scan_block_early_out<W>(v.values + b * box_stride, v.frames + b * kLanes, q, v.dims, lo, hi, best);
      continue;
    }
    // Lower bounds of the distance from q to each of the node's child boxes,
    // summed in the same order.
    Pack<W> acc;
    clear(acc);
    const float* box_lo = v.box_lo + e.ref * box_stride;
    const float* box_hi = v.box_hi + e.ref * box_stride;
    for (int d = 0; d < v.dims; ++d) add_boxes(acc, box_lo + d * kLanes, box_hi + d * kLanes, q[d]);
    const int32_t* ch = v.children + static_cast<size_t>(e.ref) * (kLanes + 1);
    const int count = ch[kLanes];
    // Insertion sort, most expensive first, so the cheapest is popped first.
    const int base = top;
    for (int l = 0; l < count; ++l) {
      const float b = acc.lane(l);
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

// One version per target, each with its own vector width.
#if TRAJAUG_MULTIVERSION
#define TRAJAUG_VERSIONS(NAME, PARAMS, ARGS)                                                   \
  __attribute__((target("arch=x86-64-v4"))) void NAME PARAMS { NAME##_w<16> ARGS; }           \
  __attribute__((target("arch=x86-64-v3"))) void NAME PARAMS { NAME##_w<8> ARGS; }            \
  __attribute__((target("default"))) void NAME PARAMS { NAME##_w<4> ARGS; }
#else
#define TRAJAUG_VERSIONS(NAME, PARAMS, ARGS) \
  void NAME PARAMS { NAME##_w<4> ARGS; }
#endif
TRAJAUG_VERSIONS(scan_blocks,
                 (const float* __restrict values, const int32_t* __restrict frames, int blocks, int dims,
                  const float* __restrict q, int lo, int hi, SearchResult& best),
                 (values, frames, blocks, dims, q, lo, hi, best))
TRAJAUG_VERSIONS(tree_search, (const TreeView& v, const float* __restrict q, int lo, int hi, SearchResult& best),
                 (v, q, lo, hi, best))
#undef TRAJAUG_VERSIONS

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
