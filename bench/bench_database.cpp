// build_database throughput on generated LaFAN1-like clips: the 22 LaFAN1
// joints with symmetric offsets, the embedded `lafan1` profile applied, 8 clips
// of 60 s at 30 Hz (smooth walking on a circle with per-joint oscillations,
// fixed seed) imported at 60 Hz (cubic resampling), with and without mirroring,
// on 1 and 2 threads. items/s = database frames written per second (60 Hz
// output frames, mirrored copies included); src_frames/s = 30 Hz input frames.
//
//   build-b/bin/bench_database --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "motion/clip.h"
#include "motion/database.h"
#include "motion/database_builder.h"
#include "motion/skeleton.h"
#include "motion/skeleton_profile.h"
#include "motion/synth/synth_capture.h"

namespace trajaug {
namespace {

constexpr int kJoints = 22;
// The LaFAN1 names and hierarchy, as the procedural capture uses them.
const Skeleton& lafan() {
  static const Skeleton s = lafan1_skeleton();
  return s;
}
// Rest offsets in metres in a world-aligned rest frame (Y up, +Z forward);
// right = left with X negated so the mirror map fits.
const float kWorldOffsets[kJoints][3] = {
    {0.0f, 0.0f, 0.0f},    {0.10f, -0.06f, 0.0f}, {0.0f, -0.42f, 0.0f}, {0.0f, -0.41f, 0.0f}, {0.0f, -0.06f, 0.13f},
    {-0.10f, -0.06f, 0.0f}, {0.0f, -0.42f, 0.0f}, {0.0f, -0.41f, 0.0f}, {0.0f, -0.06f, 0.13f}, {0.0f, 0.10f, 0.0f},
    {0.0f, 0.12f, 0.0f},   {0.0f, 0.12f, 0.0f},   {0.0f, 0.15f, 0.0f},  {0.0f, 0.10f, 0.02f},  {0.04f, 0.10f, 0.0f},
    {0.13f, 0.0f, 0.0f},   {0.27f, 0.0f, 0.0f},   {0.25f, 0.0f, 0.0f},  {-0.04f, 0.10f, 0.0f}, {-0.13f, 0.0f, 0.0f},
    {-0.27f, 0.0f, 0.0f},  {-0.25f, 0.0f, 0.0f}};

// LaFAN1's hips face along their local +Y (the profile's root_direction_axis):
// the rest frame is the world frame turned by Rx(-90 deg), so every joint's
// local frame is that too and the offsets are expressed in it.
const Quat kRestToLocal = Quat(Eigen::AngleAxisf(-1.5707963f, Vec3::UnitX()));

Skeleton lafan_like_skeleton() {
  Skeleton s;
  for (int j = 0; j < kJoints; ++j) {
    s.names.push_back(lafan().names[j]);
    s.parents.push_back(lafan().parents[j]);
    s.offsets.push_back(kRestToLocal * Vec3(kWorldOffsets[j][0], kWorldOffsets[j][1], kWorldOffsets[j][2]));
  }
  SkeletonProfile::load("lafan1").apply(s);
  s.validate();
  return s;
}

// `frames` frames at 30 Hz: the hips walk a circle of radius 3 m at 1.4 m/s,
// facing along it, with a bob; every other joint swings about a random axis.
Clip walking_clip(int index, int frames, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Vec3> axis(kJoints);
  std::vector<float> phase(kJoints), amp(kJoints);
  for (int j = 0; j < kJoints; ++j) {
    axis[j] = Vec3(u(rng), u(rng), u(rng)).normalized();
    phase[j] = 3.14159f * u(rng);
    amp[j] = 0.2f + 0.3f * std::abs(u(rng));
  }
  Clip c;
  c.name = "walk" + std::to_string(index);
  c.fps = 30.0f;
  c.resize(frames, kJoints);
  const float radius = 3.0f, speed = 1.4f, step_hz = 1.8f;
  const Quat to_world = kRestToLocal.conjugate();
  for (int f = 0; f < frames; ++f) {
    const float t = f / c.fps;
    const float a = speed * t / radius;
    c.pos(f, 0) = Vec3(radius * std::sin(a), 0.93f + 0.02f * std::sin(6.2832f * step_hz * t), radius * std::cos(a));
    const float wobble = 0.05f * std::sin(3.1416f * step_hz * t);
    c.rot(f, 0) = (Quat(Eigen::AngleAxisf(a + 1.5708f, Vec3::UnitY())) * Quat(Eigen::AngleAxisf(wobble, Vec3::UnitZ())) *
                   to_world)
                      .normalized();
    for (int j = 1; j < kJoints; ++j) {
      c.pos(f, j) = kRestToLocal * Vec3(kWorldOffsets[j][0], kWorldOffsets[j][1], kWorldOffsets[j][2]);
      c.rot(f, j) = Quat(Eigen::AngleAxisf(amp[j] * std::sin(6.2832f * step_hz * 0.5f * t + phase[j]), axis[j]));
    }
  }
  return c;
}

struct Input {
  Skeleton skeleton;
  SkeletonProfile profile;
  std::vector<Clip> clips;
  int64_t source_frames = 0;
};

const Input& input() {
  static const Input in = [] {
    Input r;
    r.skeleton = lafan_like_skeleton();
    r.profile = SkeletonProfile::load("lafan1");
    std::mt19937 rng(1234);
    for (int i = 0; i < 8; ++i) {
      r.clips.push_back(walking_clip(i, 1800, rng));
      r.clips.back().validate(r.skeleton);
      r.source_frames += r.clips.back().num_frames;
    }
    return r;
  }();
  return in;
}

void BM_BuildDatabase(benchmark::State& state) {
  const Input& in = input();
  ImportOptions options;
  options.fps = 60.0f;
  options.resample = ResampleMethod::kCubic;
  options.mirror = state.range(0) != 0;
  options.threads = static_cast<int>(state.range(1));
  int64_t out_frames = 0;
  for (auto _ : state) {
    MotionDatabase db = build_database(in.skeleton, in.profile, in.clips, options);
    out_frames = db.num_frames;
    benchmark::DoNotOptimize(db.bone_positions.data());
  }
  const int64_t variants = options.mirror ? 2 : 1;
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * out_frames);
  state.counters["src_frames/s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * in.source_frames * variants), benchmark::Counter::kIsRate);
  state.counters["db_frames"] = static_cast<double>(out_frames);
}
BENCHMARK(BM_BuildDatabase)
    ->ArgNames({"mirror", "threads"})
    ->Args({0, 1})
    ->Args({0, 2})
    ->Args({1, 1})
    ->Args({1, 2})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
