// The fused LMM training iteration (train/torch/lmm_fused_step.h, lmm_losses.h,
// lmm_mlp_tape.h) against the autograd op graph the trainer ran before it:
// the same loss values and the same gradients, up to float rounding, on
// random inputs. The reference below is that graph, kept here as the oracle
// (its character-space FK is fk_character_ops(), the plain op recurrence).

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <string>
#include <vector>

#include "train/torch/kinematics.h"
#include "train/torch/lmm_fused_step.h"
#include "train/torch/lmm_losses.h"
#include "train/torch/lmm_mlp_tape.h"

namespace trajaug {
namespace {

using torch::Tensor;

// The reference nets' skeleton: the simulation bone, then the 22 LaFAN1 joints.
const std::vector<int> kParents = {-1, 0, 1, 2, 3, 4, 1, 6, 7, 8, 1, 10, 11, 12, 13, 12, 15, 16, 17, 12, 19, 20, 21};
constexpr int kBones = 22;  // bones 1..
constexpr float kDt = 1.0f / 60.0f;

// The decompressor's output and Y's columns as the trainer lays them out:
// out = lpos, ltxy, lvel, lang (per bone), rvel, rang, contacts;
// Y = lpos, ltxy, lvel, lang, cpos, ctxy, cvel, cang, rvel, rang, contacts, cxfm.
DecompressorLossLayout layout_of(int latent) {
  const int nb = kBones;
  DecompressorLossLayout L;
  L.nb = nb;
  L.latent = latent;
  L.parents = kParents;
  L.dt = kDt;
  L.out_pos = 0;
  L.out_txy = 3 * nb;
  L.out_vel = 9 * nb;
  L.out_ang = 12 * nb;
  L.out_rvel = 15 * nb;
  L.out_rang = 15 * nb + 3;
  L.out_con = 15 * nb + 6;
  L.out_cols = 15 * nb + 8;
  L.y_lpos = 0;
  L.y_ltxy = 3 * nb;
  L.y_lvel = 9 * nb;
  L.y_lang = 12 * nb;
  L.y_cpos = 15 * nb;
  L.y_cvel = 24 * nb;
  L.y_cang = 27 * nb;
  L.y_rvel = 30 * nb;
  L.y_rang = 30 * nb + 3;
  L.y_con = 30 * nb + 6;
  L.y_cxfm = 30 * nb + 8;
  L.y_cols = 39 * nb + 8;
  return L;
}
constexpr int kCompressorInputs = 30 * kBones + 8;

Tensor l1(const Tensor& a, const Tensor& b) { return (a - b).abs().mean(); }

// The trainer's decompressor loss as it was written in LibTorch ops
// (train/torch/lmm_trainer.cpp before the fused step), in its term order.
Tensor reference_decompressor_terms(const Tensor& out, const Tensor& Yb, const Tensor& Z, int B) {
  const int N = 2 * B, nb = kBones;
  auto cut = [&](const Tensor& t, int off, int n, std::vector<int64_t> shape) {
    shape.insert(shape.begin(), N);
    return t.narrow(1, off, n).reshape(shape);
  };
  const Tensor lpos = cut(out, 0, 3 * nb, {nb, 3}), ltxy = cut(out, 3 * nb, 6 * nb, {nb, 3, 2});
  const Tensor lvel = cut(out, 9 * nb, 3 * nb, {nb, 3}), lang = cut(out, 12 * nb, 3 * nb, {nb, 3});
  const Tensor rvel = out.narrow(1, 15 * nb, 3), rang = out.narrow(1, 15 * nb + 3, 3),
               con = out.narrow(1, 15 * nb + 6, 2);
  const Tensor g_lpos = cut(Yb, 0, 3 * nb, {nb, 3}), g_ltxy = cut(Yb, 3 * nb, 6 * nb, {nb, 3, 2});
  const Tensor g_lvel = cut(Yb, 9 * nb, 3 * nb, {nb, 3}), g_lang = cut(Yb, 12 * nb, 3 * nb, {nb, 3});
  const Tensor g_cpos = cut(Yb, 15 * nb, 3 * nb, {nb, 3}), g_cxfm = cut(Yb, 30 * nb + 8, 9 * nb, {nb, 3, 3});
  const Tensor g_cvel = cut(Yb, 24 * nb, 3 * nb, {nb, 3}), g_cang = cut(Yb, 27 * nb, 3 * nb, {nb, 3});
  const Tensor g_rvel = Yb.narrow(1, 30 * nb, 3), g_rang = Yb.narrow(1, 30 * nb + 3, 3);
  const Tensor g_con = Yb.narrow(1, 30 * nb + 6, 2);
  const CharacterSpace c = fk_character_ops(xfm_from_txy(ltxy), lpos, lvel, lang, g_rvel, g_rang, kParents);
  auto fd = [&](const Tensor& t) {
    const Tensor w = t.reshape({B, 2, -1});
    return (w.select(1, 1) - w.select(1, 0)) / kDt;
  };
  return torch::stack(
      {75.0f * l1(g_lpos, lpos), 10.0f * l1(g_ltxy, ltxy), 10.0f * l1(g_lvel, lvel), 1.25f * l1(g_lang, lang),
       2.0f * l1(g_rvel, rvel), 2.0f * l1(g_rang, rang), 2.0f * l1(g_con, con), 15.0f * l1(g_cpos, c.pos),
       5.0f * l1(g_cxfm, c.xfm), 2.0f * l1(g_cvel, c.vel), 0.75f * l1(g_cang, c.ang), 10.0f * l1(fd(g_lpos), fd(lpos)),
       1.75f * l1(fd(g_ltxy), fd(ltxy)), 2.0f * l1(fd(g_cpos), fd(c.pos)), 0.75f * l1(fd(g_cxfm), fd(c.xfm)),
       0.1f * Z.abs().mean(), 0.1f * Z.square().mean(), 0.01f * fd(Z).abs().mean()});
}

// The trainer's stepper rollout and loss as they were written in LibTorch ops;
// G [B, W, S].
Tensor reference_stepper_terms(Mlp& stepper, const Tensor& G, int nf, int nl) {
  const int W = static_cast<int>(G.size(1));
  const Tensor Xg = G.narrow(2, 0, nf), Zg = G.narrow(2, nf, nl);
  Tensor S = G.select(1, 0);
  std::vector<Tensor> states = {S};
  for (int w = 1; w < W; ++w) {
    S = S + kDt * stepper->forward(S);
    states.push_back(S);
  }
  const Tensor T = torch::stack(states, 1);
  const Tensor Xt = T.narrow(2, 0, nf), Ztil = T.narrow(2, nf, nl);
  auto fd = [&](const Tensor& t) { return (t.narrow(1, 1, W - 1) - t.narrow(1, 0, W - 1)) / kDt; };
  return torch::stack(
      {2.0f * l1(Xg, Xt), 15.0f * l1(Zg, Ztil), 0.2f * l1(fd(Xg), fd(Xt)), 1.5f * l1(fd(Zg), fd(Ztil))});
}

Mlp random_mlp(int in, std::vector<int> hidden, int out, MlpActivation act) {
  MlpOptions o;
  o.inputs = in;
  o.outputs = out;
  o.hidden = std::move(hidden);
  o.activation = act;
  Mlp m(o);
  torch::NoGradGuard no_grad;
  m->input_mean.copy_(torch::randn({in}) * 0.3);
  m->input_std.copy_(torch::rand({in}) + 0.5);
  m->output_mean.copy_(torch::randn({out}) * 0.3);
  m->output_std.copy_(torch::rand({out}) + 0.5);
  for (const Tensor& p : m->parameters()) p.mutable_grad() = torch::zeros_like(p);
  return m;
}

// max |a - b| <= tol * max |b| (and a tiny absolute floor).
void expect_close(const Tensor& a, const Tensor& b, double tol, const std::string& what) {
  ASSERT_EQ(a.sizes(), b.sizes()) << what;
  const double err = (a - b).abs().max().item<double>(), scale = b.abs().max().item<double>();
  EXPECT_LE(err, tol * scale + 1e-9) << what << ": max error " << err << ", scale " << scale;
  EXPECT_GT(scale, 0.0) << what << ": a zero reference gradient tests nothing";
}

std::vector<Tensor> grads_of(Mlp& m) {
  std::vector<Tensor> g;
  for (const Tensor& p : m->parameters()) g.push_back(p.grad().clone());
  return g;
}
void zero_grads(Mlp& m) {
  for (const Tensor& p : m->parameters()) p.mutable_grad().zero_();
}

TEST(LmmFused, DecompressorLossMatchesTheOpGraphValuesAndGradients) {
  torch::manual_seed(11);
  const int B = 4, N = 2 * B, nl = 32;
  const DecompressorLossLayout L = layout_of(nl);
  const Tensor out = torch::randn({N, L.out_cols}).requires_grad_();
  const Tensor Y = torch::randn({N, L.y_cols});
  const Tensor Z = torch::randn({N, nl}).requires_grad_();
  const Tensor ref = reference_decompressor_terms(out, Y, Z, B);
  const auto ref_grads = torch::autograd::grad({ref.sum()}, {out, Z});

  DecompressorLoss loss(L);
  Tensor terms = torch::empty({kDecompressorTerms}), g_out = torch::empty({N, L.out_cols}), g_z = torch::empty({N, nl});
  const Tensor o = out.detach().contiguous(), z = Z.detach().contiguous();
  loss.evaluate(o.data_ptr<float>(), Y.data_ptr<float>(), z.data_ptr<float>(), B, terms.data_ptr<float>(),
                g_out.data_ptr<float>(), g_z.data_ptr<float>());
  for (int t = 0; t < kDecompressorTerms; ++t) {
    const float r = ref[t].item<float>();
    EXPECT_NEAR(terms[t].item<float>(), r, 1e-5 * std::abs(r)) << kDecompressorTermNames[t];
  }
  // Each output block on its own scale, so a small block's error is not hidden by a large one's.
  const std::pair<int, int> blocks[] = {{L.out_pos, 3 * kBones}, {L.out_txy, 6 * kBones}, {L.out_vel, 3 * kBones},
                                        {L.out_ang, 3 * kBones}, {L.out_rvel, 3},         {L.out_rang, 3},
                                        {L.out_con, 2}};
  const char* names[] = {"pos", "txy", "vel", "ang", "rvel", "rang", "con"};
  for (int k = 0; k < 7; ++k) {
    expect_close(g_out.narrow(1, blocks[k].first, blocks[k].second),
                 ref_grads[0].narrow(1, blocks[k].first, blocks[k].second), 1e-5, std::string("dL/dout ") + names[k]);
  }
  expect_close(g_z, ref_grads[1], 1e-5, "dL/dz");
}

TEST(LmmFused, TheFusedLossChangesWhenATermsInputDoes) {
  // The character-space terms see the rotations through Gram-Schmidt and FK:
  // moving one bone's predicted rotation changes chr_pos of its children.
  torch::manual_seed(12);
  const int B = 2, N = 2 * B, nl = 8;
  const DecompressorLossLayout L = layout_of(nl);
  Tensor out = torch::randn({N, L.out_cols}), Y = torch::randn({N, L.y_cols}), Z = torch::randn({N, nl});
  DecompressorLoss loss(L);
  Tensor t0 = torch::empty({kDecompressorTerms}), t1 = torch::empty({kDecompressorTerms});
  Tensor g_out = torch::empty({N, L.out_cols}), g_z = torch::empty({N, nl});
  loss.evaluate(out.data_ptr<float>(), Y.data_ptr<float>(), Z.data_ptr<float>(), B, t0.data_ptr<float>(),
                g_out.data_ptr<float>(), g_z.data_ptr<float>());
  out[0][L.out_txy + 6 * 1] += 0.5f;  // bone 2's rotation, frame 0
  loss.evaluate(out.data_ptr<float>(), Y.data_ptr<float>(), Z.data_ptr<float>(), B, t1.data_ptr<float>(),
                g_out.data_ptr<float>(), g_z.data_ptr<float>());
  EXPECT_NE(t0[7].item<float>(), t1[7].item<float>()) << "chr_pos";
  EXPECT_NE(t0[1].item<float>(), t1[1].item<float>()) << "loc_txy";
  EXPECT_EQ(t0[0].item<float>(), t1[0].item<float>()) << "loc_pos does not see rotations";
}

TEST(LmmFused, TapeMatchesAutogradForReluAndEluOverSeveralCalls) {
  for (MlpActivation act : {MlpActivation::kReLU, MlpActivation::kELU}) {
    torch::manual_seed(act == MlpActivation::kReLU ? 21 : 22);
    const int rows = 6, calls = 3, in = 7, out = 5;
    Mlp net = random_mlp(in, {16, 12}, out, act);
    std::vector<Tensor> x, w;
    for (int c = 0; c < calls; ++c) {
      x.push_back(torch::randn({rows, in}).requires_grad_());
      w.push_back(torch::randn({rows, out}));
    }
    Tensor loss = torch::zeros({});
    std::vector<Tensor> y_ref;
    for (int c = 0; c < calls; ++c) {
      y_ref.push_back(net->forward(x[c]));
      loss = loss + (y_ref.back() * w[c]).sum();
    }
    loss.backward();
    const std::vector<Tensor> g_ref = grads_of(net);
    zero_grads(net);

    MlpTape tape(net, rows, calls);
    for (int c = 0; c < calls; ++c) {
      expect_close(tape.forward(c, x[c].detach()), y_ref[c].detach(), 1e-6, "forward, call " + std::to_string(c));
    }
    for (int c = calls; c-- > 0;) {
      Tensor gx = torch::empty({rows, in});
      tape.backward(c, w[c], &gx);
      expect_close(gx, x[c].grad(), 1e-5, "dL/dx, call " + std::to_string(c));
    }
    tape.accumulate_parameter_grads(calls);
    const std::vector<Tensor> g = grads_of(net);
    for (size_t i = 0; i < g.size(); ++i) expect_close(g[i], g_ref[i], 1e-5, "parameter " + std::to_string(i));
  }
}

TEST(LmmFused, DecompressorStepMatchesTheAutogradIteration) {
  torch::manual_seed(31);
  const int B = 3, N = 2 * B, nf = 27, nl = 32;
  const DecompressorLossLayout L = layout_of(nl);
  Mlp comp = random_mlp(kCompressorInputs, {24, 24}, nl, MlpActivation::kELU);
  Mlp deco = random_mlp(nf + nl, {24}, L.out_cols, MlpActivation::kReLU);
  const Tensor Y = torch::randn({N, L.y_cols}), X = torch::randn({N, nf});

  const Tensor Z = comp->forward(Y.narrow(1, 0, kCompressorInputs));
  const Tensor out = deco->forward(torch::cat({X, Z}, 1));
  const Tensor ref = reference_decompressor_terms(out, Y, Z, B);
  ref.sum().backward();
  const std::vector<Tensor> gc_ref = grads_of(comp), gd_ref = grads_of(deco);
  zero_grads(comp);
  zero_grads(deco);

  DecompressorStep step(comp, deco, L, B, kCompressorInputs, nf);
  std::copy_n(Y.data_ptr<float>(), Y.numel(), step.y());
  for (int n = 0; n < N; ++n) std::copy_n(X[n].data_ptr<float>(), nf, step.x() + n * step.x_stride());
  const Tensor terms = step.forward().clone();
  expect_close(terms, ref.detach(), 1e-5, "terms");
  for (int t = 0; t < kDecompressorTerms; ++t) {
    EXPECT_NEAR(terms[t].item<float>(), ref[t].item<float>(), 1e-5 * std::abs(ref[t].item<float>()))
        << kDecompressorTermNames[t];
  }
  step.backward();
  const std::vector<Tensor> gc = grads_of(comp), gd = grads_of(deco);
  for (size_t i = 0; i < gc.size(); ++i)
    expect_close(gc[i], gc_ref[i], 1e-5, "compressor parameter " + std::to_string(i));
  for (size_t i = 0; i < gd.size(); ++i)
    expect_close(gd[i], gd_ref[i], 1e-5, "decompressor parameter " + std::to_string(i));
  // A second iteration on the same batch accumulates onto .grad, as autograd does.
  step.forward();
  step.backward();
  for (size_t i = 0; i < gd.size(); ++i) {
    expect_close(deco->parameters()[i].grad(), 2 * gd_ref[i], 1e-5,
                 "accumulated decompressor parameter " + std::to_string(i));
  }
}

TEST(LmmFused, StepperRolloutMatchesTheAutogradRollout) {
  torch::manual_seed(41);
  const int B = 4, W = 7, nf = 6, nl = 5, S = nf + nl;
  Mlp stepper = random_mlp(S, {20, 20}, S, MlpActivation::kReLU);
  {
    // Outputs of a realistic size: a rollout step moves the state by dt * y.
    torch::NoGradGuard no_grad;
    stepper->output_std.mul_(30.0);
  }
  const Tensor G = torch::randn({B, W, S}) * 0.5 + torch::arange(W).view({1, W, 1}) * 0.1;
  const Tensor ref = reference_stepper_terms(stepper, G, nf, nl);
  ref.sum().backward();
  const std::vector<Tensor> g_ref = grads_of(stepper);
  zero_grads(stepper);

  StepperRollout rollout(stepper, B, W, nf, nl, kDt);
  const Tensor Gs = G.transpose(0, 1).contiguous();  // [W, B, S]
  std::copy_n(Gs.data_ptr<float>(), Gs.numel(), rollout.truth());
  const Tensor terms = rollout.forward().clone();
  const char* names[] = {"xval", "zval", "xvel", "zvel"};
  for (int t = 0; t < 4; ++t) {
    EXPECT_NEAR(terms[t].item<float>(), ref[t].item<float>(), 1e-5 * std::abs(ref[t].item<float>())) << names[t];
  }
  rollout.backward();
  const std::vector<Tensor> g = grads_of(stepper);
  for (size_t i = 0; i < g.size(); ++i) expect_close(g[i], g_ref[i], 1e-5, "stepper parameter " + std::to_string(i));
}

TEST(LmmFused, ProjectorStepMatchesTheAutogradIteration) {
  torch::manual_seed(51);
  const int B = 8, nf = 27, nl = 32;
  Mlp projector = random_mlp(nf, {24, 24, 24}, nf + nl, MlpActivation::kReLU);
  const Tensor Xhat = torch::randn({B, nf}), Xg = torch::randn({B, nf}), Zg = torch::randn({B, nl});
  const Tensor Dg = (Xhat - Xg).square().sum(-1).sqrt();
  // The trainer's projector loss as it was written in LibTorch ops.
  const Tensor out = projector->forward(Xhat);
  const Tensor Xt = out.narrow(1, 0, nf), Ztil = out.narrow(1, nf, nl);
  const Tensor Dt = torch::sqrt((Xhat - Xt).square().sum(-1) + 1e-12);
  const Tensor ref = torch::stack({1.0f * l1(Xg, Xt), 9.0f * l1(Zg, Ztil), 0.2f * l1(Dg, Dt)});
  ref.sum().backward();
  const std::vector<Tensor> g_ref = grads_of(projector);
  zero_grads(projector);

  ProjectorStep step(projector, B, nf, nl);
  std::copy_n(Xhat.data_ptr<float>(), Xhat.numel(), step.query());
  const Tensor target = torch::cat({Xg, Zg}, 1).contiguous();
  std::copy_n(target.data_ptr<float>(), target.numel(), step.target());
  std::copy_n(Dg.data_ptr<float>(), B, step.distance());
  const Tensor terms = step.forward().clone();
  const char* names[] = {"xval", "zval", "dist"};
  for (int t = 0; t < 3; ++t) {
    EXPECT_NEAR(terms[t].item<float>(), ref[t].item<float>(), 1e-5 * std::abs(ref[t].item<float>())) << names[t];
  }
  step.backward();
  const std::vector<Tensor> g = grads_of(projector);
  for (size_t i = 0; i < g.size(); ++i) expect_close(g[i], g_ref[i], 1e-5, "projector parameter " + std::to_string(i));
}

}  // namespace
}  // namespace trajaug
