// LMM training on one thread: the optimizer update (our fused pass over one
// flat buffer against LibTorch 1.13's own AdamW, amsgrad, at the size of the
// holden-preset compressor + decompressor, 1.09 M parameters); the floors of
// an iteration's matrix products alone; and whole iterations of the
// decompressor and the stepper, the op graph they ran before against the
// fused steps; and the MANN's rollout iteration, autograd's per-step expert
// weight gradients against the deferred ones. `trajaug train lmm` times whole iterations on real data too
// (its summary line); docs/PERFORMANCE.md has both.

#include <malloc.h>

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <torch/torch.h>

#include "models/lmm_architecture.h"
#include "models/torch/lmm_modules.h"
#include "models/torch/mann_module.h"
#include "train/optimizer.h"
#include "train/torch/kinematics.h"
#include "train/torch/lmm_fused_step.h"
#include "train/torch/flat_parameters.h"

namespace trajaug {
namespace {

constexpr int64_t kParams = 1'090'000;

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

// ---- The floors: the matrix products of one training iteration alone ----
//
// One Linear layer as LibTorch runs it: y = b + x W^T (addmm), and in the
// backward gx = gy W and gW += gy^T x (and gb = sum of gy, not a product).
// Buffers are allocated once; what is timed is the GEMMs of one iteration and
// nothing else, so the figure is the floor a training iteration of these
// shapes cannot go below with this BLAS on one thread.
struct GemmLayers {
  std::vector<torch::Tensor> w, gw, x, y, gx, gy;  // per layer
};
GemmLayers gemm_layers(const std::vector<int>& dims, int64_t rows) {
  torch::manual_seed(0);
  GemmLayers g;
  for (size_t i = 0; i + 1 < dims.size(); ++i) {
    g.w.push_back(torch::randn({dims[i + 1], dims[i]}) * 0.05);
    g.gw.push_back(torch::zeros({dims[i + 1], dims[i]}));
    g.x.push_back(torch::randn({rows, dims[i]}));
    g.y.push_back(torch::empty({rows, dims[i + 1]}));
    g.gx.push_back(torch::empty({rows, dims[i]}));
    g.gy.push_back(torch::randn({rows, dims[i + 1]}));
  }
  return g;
}
void gemm_forward(GemmLayers& g) {
  for (size_t i = 0; i < g.w.size(); ++i) at::mm_out(g.y[i], g.x[i], g.w[i].t());
}
// first_input_grad: whether the first layer's input needs a gradient (the
// stepper's state does; the compressor's data does not).
void gemm_backward(GemmLayers& g, bool first_input_grad, bool weight_grads = true) {
  for (size_t i = g.w.size(); i-- > 0;) {
    if (weight_grads) g.gw[i].addmm_(g.gy[i].t(), g.x[i]);
    if (i > 0 || first_input_grad) at::mm_out(g.gx[i], g.gy[i], g.w[i]);
  }
}
double gemm_flops(const std::vector<int>& dims, int64_t rows, int products_first, int products_rest) {
  double f = 0.0;
  for (size_t i = 0; i + 1 < dims.size(); ++i) f += 2.0 * rows * dims[i] * dims[i + 1] * (i == 0 ? products_first : products_rest);
  return f;
}

// The holden-preset compressor (668 -> 512x3 -> 32) and decompressor
// (59 -> 512 -> 338) on the 2 x 32 frames of a batch: forward, the weight
// gradients of every layer and the input gradients of every layer but the
// compressor's first.
void BM_DecompressorGemmFloor(benchmark::State& state) {
  torch::set_num_threads(1);
  const std::vector<int> comp = {668, 512, 512, 512, 32}, deco = {59, 512, 338};
  GemmLayers c = gemm_layers(comp, 64), d = gemm_layers(deco, 64);
  for (auto _ : state) {
    gemm_forward(c);
    gemm_forward(d);
    gemm_backward(d, true);
    gemm_backward(c, false);
    benchmark::ClobberMemory();
  }
  const double flops = gemm_flops(comp, 64, 2, 3) + gemm_flops(deco, 64, 3, 3);
  state.counters["GFLOP/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(fmt::format("{:.0f} MFLOP per iteration", flops * 1e-6));
}
BENCHMARK(BM_DecompressorGemmFloor)->Unit(benchmark::kMillisecond);

// The holden-preset stepper (59 -> 512 -> 512 -> 59) over a 20-frame rollout
// of 32 states: 19 steps, each its 3 forward products, and in the backward its
// 3 input gradients and 3 weight gradients (K = 32 rows each), as the
// autograd graph of the rollout runs them. Arg 1: the weight gradients as
// one product per layer over all 19 x 32 rows (K = 608), which gives the same
// sum; the fused stepper (train/torch/lmm_mlp_tape.h) computes them so.
void BM_StepperGemmFloor(benchmark::State& state) {
  torch::set_num_threads(1);
  const std::vector<int> dims = {59, 512, 512, 59};
  constexpr int kSteps = 19, kBatch = 32;
  const bool batched = state.range(0) == 1;
  std::vector<GemmLayers> steps;
  for (int s = 0; s < kSteps; ++s) steps.push_back(gemm_layers(dims, kBatch));
  GemmLayers all = gemm_layers(dims, int64_t{kSteps} * kBatch);
  for (auto _ : state) {
    for (GemmLayers& g : steps) gemm_forward(g);
    for (int s = kSteps; s-- > 0;) gemm_backward(steps[s], true, !batched);
    if (batched) {
      for (size_t i = 0; i < all.w.size(); ++i) all.gw[i].addmm_(all.gy[i].t(), all.x[i]);
    }
    benchmark::ClobberMemory();
  }
  const double flops = kSteps * gemm_flops(dims, kBatch, 3, 3);
  state.counters["GFLOP/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(fmt::format("{:.0f} MFLOP per iteration, weight gradients {}", flops * 1e-6,
                             batched ? "batched over the rollout (K = 608)" : "per step (K = 32)"));
}
BENCHMARK(BM_StepperGemmFloor)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// ---- Whole iterations at the holden shapes: the op graph the trainer ran
// before (autograd; the character-space FK already one fused autograd
// function) against the fused step (train/torch/lmm_fused_step.h). Forward,
// backward and the fused RAdam update, on one fixed random batch (gathering a
// batch costs ~0.05 ms and is left out). Arg 0: op graph, 1: fused.

// The reference skeleton: the simulation bone, then the 22 LaFAN1 joints.
const std::vector<int> kLafanParents = {-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 1, 10, 11, 12, 13, 12, 15, 16, 17, 12, 19, 20, 21};
constexpr float kDt = 1.0f / 60.0f;

torch::Tensor l1(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().mean(); }

void BM_DecompressorIteration(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  const bool fused = state.range(0) == 1;
  const LmmArchitecture arch = LmmArchitecture::preset("holden");
  const LmmSizes sizes{27, arch.latent, 23, 2};
  const LmmPoseLayout pl = sizes.pose();
  const int nb = pl.moving_bones(), nf = sizes.features, nl = sizes.latent, B = 32, N = 2 * B;
  const int din = sizes.compressor_inputs(), cols = din + 9 * nb;
  Mlp comp = make_lmm_compressor(arch, sizes), deco = make_lmm_decompressor(arch, sizes);
  std::vector<torch::Tensor> params;
  for (Mlp* m : {&comp, &deco}) {
    for (const torch::Tensor& t : (*m)->parameters()) params.push_back(t);
  }
  FlatParameters flat(params);
  FusedOptimizer opt(OptimizerOptions{}, flat.size());
  const torch::Tensor Y = torch::randn({N, cols}), X = torch::randn({N, nf});
  // Y's blocks as the trainer lays them out: the compressor's input
  // (local, character space, root, contacts), then the character rotation matrices.
  const int o_lpos = 0, o_ltxy = 3 * nb, o_lvel = 9 * nb, o_lang = 12 * nb, o_cpos = 15 * nb, o_cvel = 24 * nb,
            o_cang = 27 * nb, o_rvel = 30 * nb, o_rang = 30 * nb + 3, o_con = 30 * nb + 6, o_cxfm = din;
  DecompressorLossLayout ll;
  ll.nb = nb;
  ll.latent = nl;
  ll.parents = kLafanParents;
  ll.dt = kDt;
  ll.set_outputs(pl);
  ll.y_cols = cols;
  ll.y_lpos = o_lpos;
  ll.y_ltxy = o_ltxy;
  ll.y_lvel = o_lvel;
  ll.y_lang = o_lang;
  ll.y_cpos = o_cpos;
  ll.y_cvel = o_cvel;
  ll.y_cang = o_cang;
  ll.y_rvel = o_rvel;
  ll.y_rang = o_rang;
  ll.y_con = o_con;
  ll.y_cxfm = o_cxfm;
  DecompressorStep step(comp, deco, ll, B, din, nf);
  std::copy_n(Y.data_ptr<float>(), Y.numel(), step.y());
  for (int n = 0; n < N; ++n) std::copy_n(X[n].data_ptr<float>(), nf, step.x() + n * step.x_stride());
  auto graph = [&] {
    const torch::Tensor Z = comp->forward(Y.narrow(1, 0, din));
    const torch::Tensor out = deco->forward(torch::cat({X, Z}, 1));
    auto cut = [&](const torch::Tensor& t, int off, int n, std::vector<int64_t> shape) {
      shape.insert(shape.begin(), N);
      return t.narrow(1, off, n).reshape(shape);
    };
    const torch::Tensor lpos = cut(out, ll.out_pos, 3 * nb, {nb, 3}), ltxy = cut(out, ll.out_txy, 6 * nb, {nb, 3, 2});
    const torch::Tensor lvel = cut(out, ll.out_vel, 3 * nb, {nb, 3}), lang = cut(out, ll.out_ang, 3 * nb, {nb, 3});
    const torch::Tensor rvel = out.narrow(1, ll.out_rvel, 3), rang = out.narrow(1, ll.out_rang, 3);
    const torch::Tensor con = out.narrow(1, ll.out_con, 2);
    const torch::Tensor g_lpos = cut(Y, o_lpos, 3 * nb, {nb, 3}), g_ltxy = cut(Y, o_ltxy, 6 * nb, {nb, 3, 2});
    const torch::Tensor g_lvel = cut(Y, o_lvel, 3 * nb, {nb, 3}), g_lang = cut(Y, o_lang, 3 * nb, {nb, 3});
    const torch::Tensor g_cpos = cut(Y, o_cpos, 3 * nb, {nb, 3}), g_cxfm = cut(Y, o_cxfm, 9 * nb, {nb, 3, 3});
    const torch::Tensor g_cvel = cut(Y, o_cvel, 3 * nb, {nb, 3}), g_cang = cut(Y, o_cang, 3 * nb, {nb, 3});
    const torch::Tensor g_rvel = Y.narrow(1, o_rvel, 3), g_rang = Y.narrow(1, o_rang, 3), g_con = Y.narrow(1, o_con, 2);
    const CharacterSpace c = fk_character(xfm_from_txy(ltxy), lpos, lvel, lang, g_rvel, g_rang, kLafanParents);
    auto fd = [&](const torch::Tensor& t) {
      const torch::Tensor w = t.reshape({B, 2, -1});
      return (w.select(1, 1) - w.select(1, 0)) / kDt;
    };
    const torch::Tensor terms = torch::stack({
        75.0f * l1(g_lpos, lpos), 10.0f * l1(g_ltxy, ltxy), 10.0f * l1(g_lvel, lvel), 1.25f * l1(g_lang, lang),
        2.0f * l1(g_rvel, rvel), 2.0f * l1(g_rang, rang), 2.0f * l1(g_con, con),
        15.0f * l1(g_cpos, c.pos), 5.0f * l1(g_cxfm, c.xfm), 2.0f * l1(g_cvel, c.vel), 0.75f * l1(g_cang, c.ang),
        10.0f * l1(fd(g_lpos), fd(lpos)), 1.75f * l1(fd(g_ltxy), fd(ltxy)), 2.0f * l1(fd(g_cpos), fd(c.pos)),
        0.75f * l1(fd(g_cxfm), fd(c.xfm)),
        0.1f * Z.abs().mean(), 0.1f * Z.square().mean(), 0.01f * fd(Z).abs().mean()});
    benchmark::DoNotOptimize(terms.detach().contiguous().data_ptr<float>()[0]);
    terms.sum().backward();
  };
  for (auto _ : state) {
    if (fused) {
      benchmark::DoNotOptimize(step.forward().data_ptr<float>()[0]);
      step.backward();
    } else {
      graph();
    }
    opt.step(flat.values(), flat.grads(), 0.0f);  // lr 0: the same batch and weights every iteration
  }
  state.SetLabel(fused ? "fused step" : "op graph (before)");
}
BENCHMARK(BM_DecompressorIteration)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_StepperIteration(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  const bool fused = state.range(0) == 1;
  const LmmArchitecture arch = LmmArchitecture::preset("holden");
  const LmmSizes sizes{27, arch.latent, 23, 2};
  const int nf = sizes.features, nl = sizes.latent, S = nf + nl, B = 32, W = 20;
  Mlp stepper = make_lmm_stepper(arch, sizes);
  FlatParameters flat(stepper->parameters());
  FusedOptimizer opt(OptimizerOptions{}, flat.size());
  const torch::Tensor G = torch::randn({B, W, S});
  StepperRollout rollout(stepper, B, W, nf, nl, kDt);
  const torch::Tensor Gs = G.transpose(0, 1).contiguous();
  std::copy_n(Gs.data_ptr<float>(), Gs.numel(), rollout.truth());
  auto graph = [&] {
    const torch::Tensor Xg = G.narrow(2, 0, nf), Zg = G.narrow(2, nf, nl);
    torch::Tensor s = torch::cat({Xg.select(1, 0), Zg.select(1, 0)}, 1);
    std::vector<torch::Tensor> states = {s};
    for (int w = 1; w < W; ++w) {
      s = s + kDt * stepper->forward(s);
      states.push_back(s);
    }
    const torch::Tensor T = torch::stack(states, 1);
    const torch::Tensor Xt = T.narrow(2, 0, nf), Zt = T.narrow(2, nf, nl);
    auto fd = [&](const torch::Tensor& t) { return (t.narrow(1, 1, W - 1) - t.narrow(1, 0, W - 1)) / kDt; };
    const torch::Tensor terms =
        torch::stack({2.0f * l1(Xg, Xt), 15.0f * l1(Zg, Zt), 0.2f * l1(fd(Xg), fd(Xt)), 1.5f * l1(fd(Zg), fd(Zt))});
    benchmark::DoNotOptimize(terms.detach().contiguous().data_ptr<float>()[0]);
    terms.sum().backward();
  };
  for (auto _ : state) {
    if (fused) {
      benchmark::DoNotOptimize(rollout.forward().data_ptr<float>()[0]);
      rollout.backward();
    } else {
      graph();
    }
    opt.step(flat.values(), flat.grads(), 0.0f);
  }
  state.SetLabel(fused ? "fused rollout" : "op graph (before)");
}
BENCHMARK(BM_StepperIteration)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// One MANN training iteration as train_mann runs it (the quick preset's
// shapes: experts 420-512-512-320 x 8, gating 130-128-8, dropout 0.3, batch
// 32, a rollout of 8 steps fed its own predicted pose, L1 loss): Arg 0 lets
// autograd add each step's expert-weight gradients (one depth-32 product per
// step and layer), Arg 1 defers them to one product per layer.
void BM_MannRolloutIteration(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  MannModuleOptions mo;
  mo.x_size = 420;
  mo.g_size = 130;
  mo.y_size = 320;
  MannModule mann(mo);
  mann->train();
  const bool deferred = state.range(0) == 1;
  mann->set_defer_weight_gradients(deferred);
  FlatParameters flat(mann->parameters());
  OptimizerOptions oo;
  oo.kind = OptimizerKind::kAdamW;
  oo.amsgrad = false;
  FusedOptimizer opt(oo, flat.size());
  const int B = 32, K = 8, pose = 264;
  const torch::Tensor X = torch::randn({K, B, mo.x_size}), G = torch::randn({K, B, mo.g_size}),
                      Y = torch::randn({K, B, mo.y_size});
  for (auto _ : state) {
    torch::Tensor loss, fed;
    for (int k = 0; k < K; ++k) {
      const torch::Tensor x = k == 0 ? X[k] : torch::cat({X[k].narrow(1, 0, mo.x_size - pose), fed}, 1);
      const torch::Tensor y = mann->forward(x, G[k]);
      const torch::Tensor l = (y - Y[k]).abs().mean();
      loss = k == 0 ? l : loss + l;
      fed = y.narrow(1, 0, pose);
    }
    benchmark::DoNotOptimize(loss.item<float>());
    loss.backward();
    if (deferred) mann->add_deferred_gradients();
    opt.step(flat.values(), flat.grads(), 0.0f);
  }
  const double mflop = 2.0 * 3.0 * K * B * (420.0 * 4096 + 512.0 * 4096 + 512.0 * 2560) / 1e6;
  state.SetLabel(fmt::format("{}, {:.0f} MFLOP of expert products per iteration",
                             deferred ? "deferred weight gradients" : "autograd (before)", mflop));
}
BENCHMARK(BM_MannRolloutIteration)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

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
