// Motion-matching search: exact nearest neighbour over realistic 27-D features
// (the procedural LaFAN1-skeleton capture, mirrored, 60 Hz, ~31k frames, tiled
// with noise to ~92k / ~308k / ~924k), single thread, two query kinds:
//   near: a database frame plus tiny noise;
//   hard: a frame's pose with another frame's trajectory (a stick change).
// Every path's answer is checked against the scalar oracle before timing.
//
//   build/bin/bench_search --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>

#include "control/feature_search.h"
#include "control/features.h"
#include "motion/database_builder.h"
#include "motion/synth/synth_capture.h"
#include "motion/random.h"

namespace trajaug {
namespace {

const FeatureMatrix& base_features() {
  static const FeatureMatrix f = [] {
    SynthOptions o;
    o.minutes = 4.3;  // ~31k frames at 60 Hz once mirrored
    ImportOptions io;
    io.mirror = true;
    return build_features(capture_database(generate_capture(o), io), FeatureSchema::defaults());
  }();
  return f;
}

// The base tiled `copies` times, each copy with small noise (so no exact duplicates).
struct Tiled {
  FeatureMatrix features;
  std::unique_ptr<FeatureIndex> index;
  std::vector<std::vector<float>> near, hard;
  std::vector<float> hard_bound;  // the cost of the frame a hard query's pose came from: MM's warm start
};

const Tiled& tiled(int copies) {
  static std::map<int, std::unique_ptr<Tiled>> cache;
  auto& slot = cache[copies];
  if (slot) return *slot;
  slot = std::make_unique<Tiled>();
  const FeatureMatrix& b = base_features();
  Tiled& t = *slot;
  t.features = b;
  t.features.frames = b.frames * copies;
  t.features.values.resize(static_cast<size_t>(t.features.frames) * b.dims);
  Random rng(99);
  for (int c = 1; c < copies; ++c) {
    for (size_t i = 0; i < b.values.size(); ++i) {
      t.features.values[c * b.values.size() + i] = b.values[i] + static_cast<float>(rng.uniform(-0.05, 0.05));
    }
  }
  std::vector<uint32_t> cand(t.features.frames);
  for (int f = 0; f < t.features.frames; ++f) cand[f] = static_cast<uint32_t>(f);
  t.index = std::make_unique<FeatureIndex>(t.features, cand);
  const int traj = b.schema.column(FeatureBlock::kTrajectoryPositions);
  for (int q = 0; q < 256; ++q) {
    const int a = rng.index(t.features.frames), o = rng.index(t.features.frames);
    std::vector<float> n(b.dims), h(b.dims);
    for (int d = 0; d < b.dims; ++d) {
      n[d] = t.features.row(a)[d] + static_cast<float>(rng.uniform(-0.01, 0.01));
      h[d] = d >= traj ? t.features.row(o)[d] : t.features.row(a)[d];
    }
    t.near.push_back(n);
    t.hard.push_back(h);
    t.hard_bound.push_back(-static_cast<float>(a) - 1.0f);  // the frame index for now, its cost below
  }
  for (size_t q = 0; q < t.hard.size(); ++q) {
    const int a = static_cast<int>(-t.hard_bound[q] - 1.0f);
    t.hard_bound[q] = t.index->cost(t.hard[q].data(), a);
  }
  // Exactness against the scalar oracle.
  for (const auto* set : {&t.near, &t.hard}) {
    for (const auto& q : *set) {
      const SearchResult o = t.index->brute_force(q.data());
      const SearchResult k = t.index->search(q.data());
      const SearchResult s = t.index->brute_force_simd(q.data());
      if (k.cost != o.cost || std::abs(s.cost - o.cost) > 1e-5f * (1.0f + o.cost)) std::abort();
    }
  }
  for (size_t q = 0; q < t.hard.size(); ++q) {
    const SearchResult o = t.index->brute_force(t.hard[q].data(), 1, 0, t.hard_bound[q]);
    const SearchResult w = t.index->search(t.hard[q].data(), 1, 0, t.hard_bound[q]);
    if (o.cost != w.cost) std::abort();
  }
  return t;
}

enum Method { kBrute, kSimd, kKdTree, kKdTreeWarm };
const int kCopies[] = {1, 3, 10, 30};

template <Method M, bool Hard>
void BM_Search(benchmark::State& state) {
  const Tiled& t = tiled(static_cast<int>(state.range(0)));
  const auto& queries = Hard ? t.hard : t.near;
  size_t i = 0;
  for (auto _ : state) {
    const auto& q = queries[i++ % queries.size()];
    SearchResult r;
    if (M == kBrute) r = t.index->brute_force(q.data());
    if (M == kSimd) r = t.index->brute_force_simd(q.data());
    if (M == kKdTree) r = t.index->search(q.data());
    if (M == kKdTreeWarm) r = t.index->search(q.data(), 1, 0, t.hard_bound[(i - 1) % queries.size()]);
    benchmark::DoNotOptimize(r);
  }
  state.counters["frames"] = t.features.frames;
  state.SetItemsProcessed(state.iterations());
}

void sizes(benchmark::internal::Benchmark* b) {
  for (int c : kCopies) b->Arg(c);
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK_TEMPLATE(BM_Search, kBrute, false)->Name("near/scalar_brute_force")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, kSimd, false)->Name("near/simd_brute_force")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, kKdTree, false)->Name("near/kd_tree")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, kBrute, true)->Name("hard/scalar_brute_force")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, kSimd, true)->Name("hard/simd_brute_force")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, kKdTree, true)->Name("hard/kd_tree")->Apply(sizes);
BENCHMARK_TEMPLATE(BM_Search, kKdTreeWarm, true)->Name("hard/kd_tree_warm_start")->Apply(sizes);

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
