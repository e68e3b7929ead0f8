// Motion-matching search (issue 15's table): exact nearest neighbour over the
// default 27-D features of the procedural LaFAN1-skeleton capture (8 minutes,
// mirrored, 60 Hz: ~57.6k frames), tiled 5x and 18x with +-0.05 noise per copy
// (~288k, ~1.04M frames). One thread, warm start everywhere (the bound is the
// cost of the frame the query came from: motion matching's playing frame),
// three query kinds:
//   near: a database frame plus +-0.01 noise;
//   hard: a frame's pose features with another frame's trajectory features (a
//         stick change, the queries that decide transitions);
//   far:  the LMM projector's training queries (train/torch/lmm_trainer.cpp):
//         a frame plus Gaussian noise of U(0,1) x (the column's std + 1).
// Methods, all on the same features and queries:
//   scan:   FeatureIndex::brute_force_simd, the blocked scan (physical baseline);
//   aabb:   the reference's search (orangeduck/Motion-Matching, database.h),
//           written here from its description: boxes over runs of 16 and 64
//           consecutive frames, frames in time order, each sum stopped as soon
//           as it reaches the best cost;
//   search: FeatureIndex::search, the box tree;
//   search_cold: the same without the warm start.
// Each benchmark runs every query three times, timing each run; a query's time
// is its fastest run (preemptions on a shared machine removed), and the
// counters are the mean and 99th percentile of those in microseconds. Every method's cost is checked
// against the blocked scan, and the scan against the scalar oracle, before any
// timing (the bench aborts on a mismatch).
//
//   build/bin/bench_search --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//   (--benchmark_filter=/57 or /288 for the smaller sizes; about 3 minutes in all)

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>

#include "control/feature_search.h"
#include "control/features.h"
#include "motion/database_builder.h"
#include "motion/random.h"
#include "motion/synth/synth_capture.h"

namespace trajaug {
namespace {

struct Base {
  FeatureMatrix features;
  std::vector<ClipRange> ranges;
};

const Base& base() {
  static const Base b = [] {
    SynthOptions o;
    o.minutes = 8.0;
    ImportOptions io;
    io.mirror = true;
    const MotionDatabase db = capture_database(generate_capture(o), io);
    return Base{build_features(db, FeatureSchema::defaults()), db.ranges};
  }();
  return b;
}

// The reference's search, from its description: the features in time order,
// an axis-aligned box over every 16 and every 64 consecutive frames (aligned to
// multiples of 16 and 64), and per range a walk over the frames that skips a
// large box, then a small box, whose distance reaches the best cost, and stops
// each frame's sum as soon as it does.
class AabbReference {
 public:
  static constexpr int kSmall = 16, kLarge = 64;

  AabbReference(const FeatureMatrix& f, std::vector<ClipRange> ranges) : f_(f), ranges_(std::move(ranges)) {
    boxes(kSmall, small_lo_, small_hi_);
    boxes(kLarge, large_lo_, large_hi_);
  }

  // Warm start as the reference does it: the current frame's cost, summed in
  // its own (sequential) order.
  SearchResult search(const float* q, int current) const {
    const int dims = f_.dims;
    SearchResult best{current, 0.0f};
    for (int d = 0; d < dims; ++d) best.cost += (q[d] - f_.row(current)[d]) * (q[d] - f_.row(current)[d]);
    for (const ClipRange& r : ranges_) {
      int i = r.start;
      while (i < r.stop) {
        const int large = i / kLarge, large_end = (large + 1) * kLarge;
        if (box_distance(q, large_lo_, large_hi_, large, best.cost) >= best.cost) {
          i = large_end;
          continue;
        }
        while (i < large_end && i < r.stop) {
          const int small = i / kSmall, small_end = (small + 1) * kSmall;
          if (box_distance(q, small_lo_, small_hi_, small, best.cost) >= best.cost) {
            i = small_end;
            continue;
          }
          for (; i < small_end && i < r.stop; ++i) {
            const float* x = f_.row(i);
            float c = 0.0f;
            for (int d = 0; d < dims && c < best.cost; ++d) c += (q[d] - x[d]) * (q[d] - x[d]);
            if (c < best.cost) best = {i, c};
          }
        }
      }
    }
    return best;
  }

 private:
  void boxes(int size, std::vector<float>& lo, std::vector<float>& hi) const {
    const int n = (f_.frames + size - 1) / size;
    lo.assign(static_cast<size_t>(n) * f_.dims, std::numeric_limits<float>::infinity());
    hi.assign(static_cast<size_t>(n) * f_.dims, -std::numeric_limits<float>::infinity());
    for (int i = 0; i < f_.frames; ++i) {
      for (int d = 0; d < f_.dims; ++d) {
        const size_t k = static_cast<size_t>(i / size) * f_.dims + d;
        lo[k] = std::min(lo[k], f_.row(i)[d]);
        hi[k] = std::max(hi[k], f_.row(i)[d]);
      }
    }
  }
  float box_distance(const float* q, const std::vector<float>& lo, const std::vector<float>& hi, int box,
                     float best) const {
    const float* l = lo.data() + static_cast<size_t>(box) * f_.dims;
    const float* h = hi.data() + static_cast<size_t>(box) * f_.dims;
    float c = 0.0f;
    for (int d = 0; d < f_.dims && c < best; ++d) {
      const float t = q[d] - std::min(std::max(q[d], l[d]), h[d]);
      c += t * t;
    }
    return c;
  }

  const FeatureMatrix& f_;
  std::vector<ClipRange> ranges_;
  std::vector<float> small_lo_, small_hi_, large_lo_, large_hi_;
};

struct Tiled {
  FeatureMatrix features;
  std::unique_ptr<FeatureIndex> index;
  std::unique_ptr<AabbReference> aabb;
  static constexpr int kKinds = 3;
  std::vector<std::vector<float>> queries[kKinds];  // near, hard, far
  std::vector<float> bounds[kKinds];
  std::vector<int> current;  // the frame each query (of either kind) came from
};

void check(bool ok, const char* what, int copies, size_t q) {
  if (ok) return;
  std::fprintf(stderr, "bench_search: %s disagrees with the oracle, %d copies, query %zu\n", what, copies, q);
  std::abort();
}

const Tiled& tiled(int copies) {
  static std::map<int, std::unique_ptr<Tiled>> cache;
  auto& slot = cache[copies];
  if (slot) return *slot;
  slot = std::make_unique<Tiled>();
  const Base& b = base();
  Tiled& t = *slot;
  t.features = b.features;
  t.features.frames = b.features.frames * copies;
  t.features.values.resize(static_cast<size_t>(t.features.frames) * b.features.dims);
  Random rng(99);
  const size_t n = b.features.values.size();
  for (int c = 1; c < copies; ++c) {
    for (size_t i = 0; i < n; ++i) t.features.values[c * n + i] = b.features.values[i] + static_cast<float>(rng.uniform(-0.05, 0.05));
  }
  std::vector<ClipRange> ranges;
  for (int c = 0; c < copies; ++c) {
    for (ClipRange r : b.ranges) {
      r.start += c * b.features.frames;
      r.stop += c * b.features.frames;
      ranges.push_back(r);
    }
  }
  std::vector<uint32_t> cand(t.features.frames);
  for (int f = 0; f < t.features.frames; ++f) cand[f] = static_cast<uint32_t>(f);
  t.index = std::make_unique<FeatureIndex>(t.features, cand);
  t.aabb = std::make_unique<AabbReference>(t.features, ranges);
  const int dims = b.features.dims;
  const int traj = b.features.schema.column(FeatureBlock::kTrajectoryPositions);
  const int count = copies > 5 ? 1000 : 2000;
  // The columns' standard deviations, for the far queries' noise.
  std::vector<double> mean(dims, 0.0), sq(dims, 0.0);
  for (int f = 0; f < t.features.frames; ++f) {
    for (int d = 0; d < dims; ++d) {
      mean[d] += t.features.row(f)[d];
      sq[d] += static_cast<double>(t.features.row(f)[d]) * t.features.row(f)[d];
    }
  }
  std::vector<float> noise(dims);
  for (int d = 0; d < dims; ++d) {
    const double m = mean[d] / t.features.frames;
    noise[d] = static_cast<float>(std::sqrt(std::max(0.0, sq[d] / t.features.frames - m * m)) + 1.0);
  }
  Random far_rng(7);  // its own draws: the near and hard queries stay those of earlier rounds
  for (int q = 0; q < count; ++q) {
    const int a = rng.index(t.features.frames), o = rng.index(t.features.frames);
    const float sigma = static_cast<float>(far_rng.uniform());
    std::vector<float> near(dims), hard(dims), far(dims);
    for (int d = 0; d < dims; ++d) {
      near[d] = t.features.row(a)[d] + static_cast<float>(rng.uniform(-0.01, 0.01));
      hard[d] = d >= traj ? t.features.row(o)[d] : t.features.row(a)[d];
      far[d] = t.features.row(a)[d] + noise[d] * sigma * static_cast<float>(far_rng.normal());
    }
    t.current.push_back(a);
    t.bounds[0].push_back(t.index->cost(near.data(), a));
    t.bounds[1].push_back(t.index->cost(hard.data(), a));
    t.bounds[2].push_back(t.index->cost(far.data(), a));
    t.queries[0].push_back(std::move(near));
    t.queries[1].push_back(std::move(hard));
    t.queries[2].push_back(std::move(far));
  }
  for (int k = 0; k < Tiled::kKinds; ++k) {
    for (size_t q = 0; q < t.queries[k].size(); ++q) {
      const float* x = t.queries[k][q].data();
      const float w = t.bounds[k][q];
      const SearchResult s = t.index->brute_force_simd(x, 1, 0, w);
      if (q < 50) check(t.index->brute_force(x, 1, 0, w).cost == s.cost, "the blocked scan", copies, q);
      check(t.index->search(x, 1, 0, w).cost == s.cost, "search", copies, q);
      check(t.index->search(x).cost == std::min(s.cost, t.index->brute_force_simd(x).cost), "search (cold)", copies, q);
      // The reference's sums are its own expressions, compiled without our
      // no-contraction rule: the same best cost to rounding (the warm start's
      // frame counts as found for it).
      const float r = t.aabb->search(x, t.current[q]).cost;
      check(std::abs(r - s.cost) <= 1e-5f * (1.0f + s.cost), "the AABB reference", copies, q);
    }
  }
  return t;
}

enum class Method { kScan, kAabb, kSearch, kSearchCold };

template <Method M, int Kind>
void BM_Search(benchmark::State& state) {
  const int copies = static_cast<int>(state.range(0));
  const Tiled& t = tiled(copies);
  const auto& queries = t.queries[Kind];
  // Each query's time is its fastest of kPasses runs, so a preemption on this
  // shared machine does not pass for a slow query; the spread left is the
  // search's own.
  constexpr int kPasses = 3;
  std::vector<double> us(queries.size(), 1e30);
  for (auto _ : state) {
    double total = 0.0;
    for (int pass = 0; pass < kPasses; ++pass) {
      for (size_t i = 0; i < queries.size(); ++i) {
        const float* q = queries[i].data();
        const float w = t.bounds[Kind][i];
        const auto t0 = std::chrono::steady_clock::now();
        SearchResult r;
        if (M == Method::kScan) r = t.index->brute_force_simd(q, 1, 0, w);
        if (M == Method::kAabb) r = t.aabb->search(q, t.current[i]);
        if (M == Method::kSearch) r = t.index->search(q, 1, 0, w);
        if (M == Method::kSearchCold) r = t.index->search(q);
        benchmark::DoNotOptimize(r);
        const auto t1 = std::chrono::steady_clock::now();
        const double u = std::chrono::duration<double, std::micro>(t1 - t0).count();
        us[i] = std::min(us[i], u);
        total += u;
      }
    }
    state.SetIterationTime(total * 1e-6 / kPasses);
  }
  double mean = 0.0;
  for (double u : us) mean += u;
  mean /= static_cast<double>(us.size());
  std::vector<double> sorted = us;
  const size_t k99 = std::min(sorted.size() - 1, static_cast<size_t>(0.99 * static_cast<double>(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + k99, sorted.end());
  state.counters["mean_us"] = mean;
  state.counters["p99_us"] = sorted[k99];
  state.counters["frames"] = t.features.frames;
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * queries.size()));
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int c : {1, 5, 18}) b->Arg(c);
  b->ArgName("copies")->Unit(benchmark::kMicrosecond)->UseManualTime()->Iterations(1);
}

BENCHMARK_TEMPLATE(BM_Search, Method::kScan, 0)->Name("near/scan")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kAabb, 0)->Name("near/aabb")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kSearch, 0)->Name("near/search")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kScan, 1)->Name("hard/scan")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kAabb, 1)->Name("hard/aabb")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kSearch, 1)->Name("hard/search")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kSearchCold, 1)->Name("hard/search_cold")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kScan, 2)->Name("far/scan")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kAabb, 2)->Name("far/aabb")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kSearch, 2)->Name("far/search")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, Method::kSearchCold, 2)->Name("far/search_cold")->Apply(sizes);

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
