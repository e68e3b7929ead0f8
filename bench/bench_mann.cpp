// One MannController::step at the paper's sizes (8 experts, three layers of
// 512, gating 128 over 5 phase channels, the 23-bone LaFAN1 skeleton), with
// random weights (the cost does not depend on them), steered by the recorded
// human control. Target (issue #5): <= 1 ms per frame on one core.

#include <benchmark/benchmark.h>

#include "control/recorded_control.h"
#include "models/mann.h"
#include "models/mann_controller.h"
#include "motion/random.h"
#include "motion/synth/synth_capture.h"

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
  const MannLayout& l = n.layout;
  Random r(1);
  auto rnd = [&r](int rows, int cols, float scale) {
    Eigen::MatrixXf m(rows, cols);
    for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(r.uniform(-scale, scale));
    return m;
  };
  n.gating_w0 = rnd(128, l.g_size(), 0.05f);
  n.gating_b0 = rnd(128, 1, 0.05f);
  n.gating_w1 = rnd(8, 128, 0.05f);
  n.gating_b1 = rnd(8, 1, 0.05f);
  const std::vector<int> sizes = {l.x_size(), 512, 512, l.y_size()};
  n.weights.resize(3);
  n.biases.resize(3);
  for (int k = 0; k < 3; ++k) {
    for (int e = 0; e < 8; ++e) {
      n.weights[k].push_back(rnd(sizes[k + 1], sizes[k], 0.02f));
      n.biases[k].push_back(rnd(sizes[k + 1], 1, 0.02f));
    }
  }
  n.x_mean = Eigen::VectorXf::Zero(l.x_size());
  n.x_std = Eigen::VectorXf::Ones(l.x_size());
  n.g_mean = Eigen::VectorXf::Zero(l.g_size());
  n.g_std = Eigen::VectorXf::Ones(l.g_size());
  n.y_mean = Eigen::VectorXf::Zero(l.y_size());
  n.y_std = Eigen::VectorXf::Constant(l.y_size(), 0.01f);
  n.gait_amplitude.assign(static_cast<size_t>(MannLayout::kGaitClasses) * l.channels, 1.0f);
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

}  // namespace
}  // namespace trajaug

BENCHMARK_MAIN();
