// control/feature_search.h: the box-tree search and the blocked scan against the
// scalar oracle (brute_force), on smooth motion-like features (random walks,
// clips of consecutive frames) and adversarial ones. Costs must be equal bit for
// bit: every path sums in dimension order without contraction.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "control/feature_search.h"
#include "motion/error.h"
#include "motion/random.h"

namespace trajaug {
namespace {

// `frames` x `dims` features: clips of random walks (consecutive frames close,
// as in motion data), per-dimension scales differing by up to 4x.
FeatureMatrix walk_features(int frames, int dims, uint64_t seed, int clip_frames = 300) {
  FeatureMatrix m;
  m.frames = frames;
  m.dims = dims;
  m.values.resize(static_cast<size_t>(frames) * dims);
  Random rng(seed);
  std::vector<float> x(dims), scale(dims);
  for (int d = 0; d < dims; ++d) scale[d] = static_cast<float>(rng.uniform(0.25, 1.0));
  for (int f = 0; f < frames; ++f) {
    if (f % clip_frames == 0) {
      for (int d = 0; d < dims; ++d) x[d] = static_cast<float>(rng.normal()) * scale[d];
    }
    for (int d = 0; d < dims; ++d) {
      x[d] = 0.98f * x[d] + static_cast<float>(rng.normal()) * 0.1f * scale[d];
      m.values[static_cast<size_t>(f) * dims + d] = x[d];
    }
  }
  return m;
}

std::vector<uint32_t> all_frames(int n) {
  std::vector<uint32_t> c(n);
  for (int f = 0; f < n; ++f) c[f] = static_cast<uint32_t>(f);
  return c;
}

enum class Kind { kNear, kHard, kFar, kExact };

// A query of each kind: near (a frame plus tiny noise), hard (one frame's first
// dimensions with another's last: a stick change), far (outside the data), exact
// (a frame's own features). Returns the frame the query came from.
int make_query(const FeatureMatrix& m, Kind kind, Random& rng, std::vector<float>& q) {
  const int a = rng.index(m.frames), b = rng.index(m.frames);
  const int split = std::max(1, m.dims / 2);
  for (int d = 0; d < m.dims; ++d) {
    const float x = m.row(a)[d];
    switch (kind) {
      case Kind::kNear: q[d] = x + static_cast<float>(rng.uniform(-0.01, 0.01)); break;
      case Kind::kHard: q[d] = d >= split ? m.row(b)[d] : x; break;
      case Kind::kFar: q[d] = x + static_cast<float>(rng.uniform(-1.0, 1.0)) * 20.0f; break;
      case Kind::kExact: q[d] = x; break;
    }
  }
  return a;
}

// Every path against the oracle for one query, window and bound.
void expect_exact(const FeatureIndex& index, const std::vector<float>& q, int lo, int hi, float bound,
                  const std::string& what) {
  const SearchResult o = index.brute_force(q.data(), lo, hi, bound);
  const SearchResult s = index.search(q.data(), lo, hi, bound);
  const SearchResult b = index.brute_force_simd(q.data(), lo, hi, bound);
  for (const auto& [name, r] : {std::pair<const char*, SearchResult>{"search", s}, {"blocked scan", b}}) {
    ASSERT_EQ(r.cost, o.cost) << name << ", " << what;
    if (o.frame < 0) {
      ASSERT_EQ(r.frame, -1) << name << ", " << what;
      continue;
    }
    ASSERT_GE(r.frame, 0) << name << ", " << what;
    ASSERT_FALSE(r.frame >= lo && r.frame <= hi) << name << " returned an excluded frame, " << what;
    ASSERT_EQ(index.cost(q.data(), r.frame), r.cost) << name << ", " << what;
    const auto& c = index.candidates();
    ASSERT_TRUE(std::find(c.begin(), c.end(), static_cast<uint32_t>(r.frame)) != c.end()) << name << ", " << what;
  }
}

void check_queries(const FeatureMatrix& m, const FeatureIndex& index, int queries, uint64_t seed) {
  Random rng(seed);
  std::vector<float> q(m.dims);
  for (int i = 0; i < queries; ++i) {
    const Kind kind = static_cast<Kind>(i % 4);
    const int a = make_query(m, kind, rng, q);
    const std::string what = "query " + std::to_string(i) + " (kind " + std::to_string(i % 4) + "), " +
                             std::to_string(m.frames) + " frames x " + std::to_string(m.dims);
    expect_exact(index, q, 1, 0, std::numeric_limits<float>::infinity(), what);
    // The window around the query's own frame (motion matching's "surroundings").
    expect_exact(index, q, a - 20, a + 20, std::numeric_limits<float>::infinity(), what + ", window");
    // Warm starts: the source frame's cost (MM's playing frame), the exact best
    // (nothing strictly cheaper: {-1, bound}), and just above it.
    const float own = index.cost(q.data(), a);
    expect_exact(index, q, 1, 0, own, what + ", warm");
    expect_exact(index, q, a - 3, a + 3, own, what + ", warm, window");
    const float best = index.brute_force(q.data()).cost;
    expect_exact(index, q, 1, 0, best, what + ", bound at the best");
    expect_exact(index, q, 1, 0, std::nextafter(best, 1e30f), what + ", bound just above the best");
    expect_exact(index, q, 1, 0, 0.0f, what + ", zero bound");
  }
}

TEST(FeatureSearch, EqualsOracleAcrossSizesAndDims) {
  // Sizes around the block (16) and node (16 x 16 blocks) boundaries; dims not
  // multiples of 8 or 16.
  for (int frames : {1, 2, 15, 16, 17, 255, 256, 257, 4095, 4097, 20000}) {
    for (int dims : {1, 5, 8, 27, 33}) {
      const FeatureMatrix m = walk_features(frames, dims, 1000 + frames * 7 + dims);
      const FeatureIndex index(m, all_frames(frames));
      EXPECT_EQ(index.blocks(), (frames + 15) / 16);
      check_queries(m, index, frames >= 4095 ? 120 : 40, frames + dims);
    }
  }
}

TEST(FeatureSearch, LargeDatabaseNearAndHardQueries) {
  const FeatureMatrix m = walk_features(150000, 27, 7, 2000);
  const FeatureIndex index(m, all_frames(m.frames));
  EXPECT_GT(index.nodes(), 16 * 16);  // three levels of nodes at least
  check_queries(m, index, 150, 8);
}

TEST(FeatureSearch, EveryCandidateIsFoundAndExcludable) {
  const FeatureMatrix m = walk_features(3001, 27, 3);
  const FeatureIndex index(m, all_frames(m.frames));
  std::vector<float> q(m.dims);
  for (int f = 0; f < m.frames; ++f) {
    std::copy(m.row(f), m.row(f) + m.dims, q.begin());
    const SearchResult s = index.search(q.data());
    ASSERT_EQ(s.cost, 0.0f) << "frame " << f;
    ASSERT_EQ(s.frame, f);  // rows are distinct
    const SearchResult x = index.search(q.data(), f, f);
    ASSERT_NE(x.frame, f);
    ASSERT_EQ(x.cost, index.brute_force(q.data(), f, f).cost) << "frame " << f;
  }
}

TEST(FeatureSearch, SubsetOfCandidatesInAnyOrder) {
  const FeatureMatrix m = walk_features(9000, 27, 4);
  std::vector<uint32_t> c;
  for (int f = m.frames - 1; f >= 0; f -= 3) c.push_back(static_cast<uint32_t>(f));  // descending, every third
  const FeatureIndex index(m, c);
  EXPECT_EQ(index.candidates(), c);
  check_queries(m, index, 200, 5);
}

TEST(FeatureSearch, TiesAndDuplicatesAgreeOnCost) {
  // 40 copies of 50 rows: every query has many exact ties, and a window can
  // hide some copies but not others.
  FeatureMatrix base = walk_features(50, 27, 6);
  FeatureMatrix m = base;
  m.frames = 50 * 40;
  m.values.clear();
  for (int k = 0; k < 40; ++k) m.values.insert(m.values.end(), base.values.begin(), base.values.end());
  const FeatureIndex index(m, all_frames(m.frames));
  check_queries(m, index, 300, 9);
  // All rows equal: every box is a point.
  FeatureMatrix flat = base;
  flat.frames = 1000;
  flat.values.assign(static_cast<size_t>(flat.frames) * flat.dims, 0.5f);
  const FeatureIndex flat_index(flat, all_frames(flat.frames));
  check_queries(flat, flat_index, 40, 10);
  std::vector<float> q(flat.dims, 0.5f);
  EXPECT_EQ(flat_index.search(q.data(), 0, 998).frame, 999);
  EXPECT_EQ(flat_index.search(q.data(), 0, 999).frame, -1);  // everything excluded
}

TEST(FeatureSearch, WideRangeOfMagnitudes) {
  // Dimensions spanning 1e-3 .. 1e3 and queries far outside: sums where the
  // rounding of large terms hides small ones, and boxes every query is far from.
  FeatureMatrix m = walk_features(5000, 27, 11);
  for (int f = 0; f < m.frames; ++f) {
    for (int d = 0; d < m.dims; ++d) m.values[static_cast<size_t>(f) * m.dims + d] *= std::pow(10.0f, (d % 7) - 3.0f);
  }
  const FeatureIndex index(m, all_frames(m.frames));
  check_queries(m, index, 200, 12);
}

TEST(FeatureSearch, RejectsBadInput) {
  const FeatureMatrix m = walk_features(100, 27, 1);
  EXPECT_THROW(FeatureIndex(m, {}), Error);
  EXPECT_THROW(FeatureIndex(m, {0, 100}), Error);
  FeatureMatrix wide = walk_features(10, 257, 1);
  EXPECT_THROW(FeatureIndex(wide, all_frames(10)), Error);
}

}  // namespace
}  // namespace trajaug
