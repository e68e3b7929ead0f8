// One MannController::step at the paper's sizes (8 experts, three layers of
// 512, gating 128 over 5 phase channels, the 23-bone LaFAN1 skeleton), with
// random weights (the cost does not depend on them), steered by the recorded
// human control. Target (issue #5): <= 1 ms per frame on one core.
// BM_MannStepTogether/N: N controllers of the one net stepped in lockstep
// (Controller::step_together, as evaluation runs its test sets), time per
// frame of all N: the experts stream through once per frame for the N.

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "control/recorded_control.h"
#include "models/mann.h"
#include "models/mann_controller.h"
#include "motion/synth/synth_capture.h"
#include "tests/mann_fixture.h"

namespace trajaug {
namespace {

MannNet random_net() {
  MannNet n;
  const Skeleton s = add_root_bone(lafan1_skeleton(), "Simulation");
  n.layout.bones = s.num_bones();
  n.layout.channels = 5;
  n.layout.contacts = 2;
  n.skeleton_parents = s.parents;
  n.contact_bones = {s.find("LeftToe"), s.find("RightToe")};
  for (int j = 0; j < s.num_bones(); ++j) n.bone_lengths.push_back(s.offsets[j].norm());
  test_fixture::randomise_mann_weights(n, 8, 128, 512, 0.05f, 0.02f, 1);
  return n;
}

void BM_MannStep(benchmark::State& state) {
  const MannNet net = random_net();
  MannController mann(net, MannControllerOptions{});
  const ControlTrajectory c = load_recorded_control(std::string(TRAJAUG_BENCH_SHARED_DIR) + "/reference/holden-lmm/simulation_walk.bin");
  size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(mann.step(c.inputs[k]).positions[0]);
    k = (k + 1) % c.inputs.size();
  }
  state.SetLabel("8 experts x 3 layers of 512, per frame");
}
BENCHMARK(BM_MannStep)->Unit(benchmark::kMicrosecond);

void BM_MannStepTogether(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const MannNet net = random_net();
  std::vector<std::unique_ptr<MannController>> owned;
  std::vector<Controller*> cs;
  for (int j = 0; j < n; ++j) {
    owned.push_back(std::make_unique<MannController>(net, MannControllerOptions{}));
    cs.push_back(owned.back().get());
  }
  const ControlTrajectory c = load_recorded_control(std::string(TRAJAUG_BENCH_SHARED_DIR) + "/reference/holden-lmm/simulation_walk.bin");
  std::vector<const ControlInput*> in(static_cast<size_t>(n));
  std::vector<const Pose*> out(static_cast<size_t>(n));
  size_t k = 0;
  for (auto _ : state) {
    for (int j = 0; j < n; ++j) in[j] = &c.inputs[(k + 97 * static_cast<size_t>(j)) % c.inputs.size()];
    cs[0]->step_together(cs.data(), in.data(), n, out.data());
    benchmark::DoNotOptimize(out[0]->positions[0]);
    k = (k + 1) % c.inputs.size();
  }
  state.SetLabel("per frame of all N controllers");
}
BENCHMARK(BM_MannStepTogether)->Arg(1)->Arg(5)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
