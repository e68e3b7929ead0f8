// The optimizer update of LMM training: our fused pass over one flat buffer
// against LibTorch 1.13's own AdamW (amsgrad) over the same parameters, at the
// size of the holden-preset compressor + decompressor (1.6 M parameters).
// Whole training iterations are timed by `trajaug train lmm` itself (its
// summary line); docs/PERFORMANCE.md has both.

#include <malloc.h>

#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "train/optimizer.h"
#include "train/torch/flat_parameters.h"

namespace trajaug {
namespace {

constexpr int64_t kParams = 1'610'000;

std::vector<torch::Tensor> make_parameters() {
  torch::manual_seed(0);
  // The layer shapes of the compressor (668-512x5-32) and decompressor (59-512-338).
  std::vector<std::pair<int, int>> shapes = {{668, 512}, {512, 512}, {512, 512}, {512, 512}, {512, 512},
                                             {512, 32},  {59, 512},  {512, 338}};
  std::vector<torch::Tensor> p;
  for (auto [i, o] : shapes) {
    p.push_back(torch::randn({o, i}).requires_grad_());
    p.push_back(torch::randn({o}).requires_grad_());
  }
  for (auto& t : p) t.mutable_grad() = torch::randn_like(t);
  return p;
}

void BM_FusedStep(benchmark::State& state) {
  torch::set_num_threads(1);
  std::vector<torch::Tensor> p = make_parameters();
  FlatParameters flat(p);
  for (auto& t : p) t.mutable_grad().normal_();
  OptimizerOptions o;
  o.kind = state.range(0) == 0 ? OptimizerKind::kRAdam : OptimizerKind::kAdamW;
  FusedOptimizer opt(o, flat.size());
  for (auto _ : state) {
    opt.step(flat.values(), flat.grads(), 1e-3f);
    benchmark::ClobberMemory();
  }
  state.SetLabel(std::string(optimizer_kind_name(o.kind)) + (o.kind == OptimizerKind::kAdamW ? " amsgrad" : "") +
                 ", " + std::to_string(flat.size()) + " params");
}
BENCHMARK(BM_FusedStep)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_LibTorchAdamW(benchmark::State& state) {
  torch::set_num_threads(1);
  std::vector<torch::Tensor> p = make_parameters();
  torch::optim::AdamW opt(p, torch::optim::AdamWOptions(1e-3).weight_decay(0.001).amsgrad(true));
  for (auto _ : state) opt.step();
  state.SetLabel("torch::optim::AdamW amsgrad, per-tensor");
}
BENCHMARK(BM_LibTorchAdamW)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace trajaug

int main(int argc, char** argv) {
  // As the CLI does (cli/main.cpp): without it LibTorch's temporaries page-fault.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
