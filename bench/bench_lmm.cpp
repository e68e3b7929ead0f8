// Run-time LMM controller step with the reference nets (projector every 0.1 s
// amortised, stepper, decompressor, inertialization), single thread:
//   build/bin/bench_lmm --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Needs ../shared/reference/holden-lmm beside the checkout (skips otherwise).

#include <benchmark/benchmark.h>

#include <filesystem>

#include "control/recorded_control.h"
#include "models/lmm_controller.h"
#include "motion/synth/synth_capture.h"

namespace trajaug {
namespace {

void BM_LmmStep(benchmark::State& state) {
  const std::string ref = std::string(TRAJAUG_BENCH_SHARED_DIR) + "/reference/holden-lmm";
  if (!std::filesystem::exists(ref + "/decompressor.bin")) {
    state.SkipWithError("reference nets not found");
    return;
  }
  const LmmNets nets = load_lmm_nets(ref);
  LmmController lmm(nets, add_root_bone(lafan1_skeleton(), "Simulation").parents, LmmOptions{});
  const ControlTrajectory c = load_recorded_control(ref + "/simulation_walk.bin");
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(lmm.step(c.inputs[k++ % c.inputs.size()]).positions[0]);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LmmStep)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
