// BVH throughput on a LaFAN1-like file made in memory: 22 joints, 69 channels
// (6 on the root, 3 elsewhere), uniform random values with a fixed seed,
// written by format_bvh (6 decimals). Sizes sweep 1 and 10 MB of text.
//
//   build-b/bin/bench_bvh --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cstdint>
#include <map>
#include <random>
#include <string>

#include "motion/bvh.h"
#include "motion/synth/synth_capture.h"

namespace trajaug {
namespace {

constexpr int kJoints = 22;
// The LaFAN1 names and hierarchy, as the procedural capture uses them.
const Skeleton& lafan() {
  static const Skeleton s = lafan1_skeleton();
  return s;
}

// LaFAN1 layout: root "Xposition Yposition Zposition Zrotation Yrotation
// Xrotation", every other joint "Zrotation Yrotation Xrotation", cm and degrees.
BvhFile lafan_like(int frames, uint32_t seed) {
  BvhFile b;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> off(-30.0f, 30.0f), pos(-500.0f, 500.0f), ang(-180.0f, 180.0f);
  std::vector<bool> has_child(kJoints, false);
  for (int j = 1; j < kJoints; ++j) has_child[lafan().parents[j]] = true;
  for (int j = 0; j < kJoints; ++j) {
    BvhJoint jt;
    jt.name = lafan().names[j];
    jt.parent = lafan().parents[j];
    jt.offset = Vec3(off(rng), off(rng), off(rng));
    if (j == 0) jt.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    jt.channels.insert(jt.channels.end(), {BvhChannel::kZrotation, BvhChannel::kYrotation, BvhChannel::kXrotation});
    jt.has_end_site = !has_child[j];
    if (jt.has_end_site) jt.end_site = Vec3(0.0f, 10.0f, 0.0f);
    b.num_channels += static_cast<int>(jt.channels.size());
    b.joints.push_back(jt);
  }
  b.num_frames = frames;
  b.frame_time_s = 1.0 / 30.0;
  b.values.resize(static_cast<size_t>(frames) * b.num_channels);
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < b.num_channels; ++c) b.values[static_cast<size_t>(f) * b.num_channels + c] = c < 3 ? pos(rng) : ang(rng);
  }
  return b;
}

// About `mb` megabytes (10^6 bytes) of BVH text, built once per size.
const std::string& bvh_text(int mb) {
  static std::map<int, std::string> cache;
  auto it = cache.find(mb);
  if (it != cache.end()) return it->second;
  const size_t head = format_bvh(lafan_like(1, 1)).size();
  const size_t per_frame = (format_bvh(lafan_like(1001, 1)).size() - head) / 1000;
  const int frames = static_cast<int>((static_cast<size_t>(mb) * 1000000 - head) / per_frame);
  return cache.emplace(mb, format_bvh(lafan_like(frames, 42))).first->second;
}

void BM_ParseBvh(benchmark::State& state) {
  const std::string& text = bvh_text(static_cast<int>(state.range(0)));
  int frames = 0;
  for (auto _ : state) {
    BvhFile b = parse_bvh(text, "bench.bvh");
    frames = b.num_frames;
    benchmark::DoNotOptimize(b.values.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(text.size()));
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * frames);  // frames/s
  state.counters["bytes"] = static_cast<double>(text.size());
  state.counters["frames"] = frames;
}
BENCHMARK(BM_ParseBvh)->ArgName("MB")->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);

void BM_FormatBvh(benchmark::State& state) {
  const BvhFile b = parse_bvh(bvh_text(static_cast<int>(state.range(0))), "bench.bvh");
  size_t bytes = 0;
  for (auto _ : state) {
    std::string text = format_bvh(b);
    bytes = text.size();
    benchmark::DoNotOptimize(text.data());
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(bytes));
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * b.num_frames);
}
BENCHMARK(BM_FormatBvh)->ArgName("MB")->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);

// Euler channels -> metres and quaternions.
void BM_BvhToClip(benchmark::State& state) {
  const BvhFile b = parse_bvh(bvh_text(static_cast<int>(state.range(0))), "bench.bvh");
  for (auto _ : state) {
    Clip c = bvh_to_clip(b, 0.01f, "bench");
    benchmark::DoNotOptimize(c.rotations.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * b.num_frames);
}
BENCHMARK(BM_BvhToClip)->ArgName("MB")->Arg(10)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
