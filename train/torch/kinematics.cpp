#include "train/torch/kinematics.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "motion/error.h"

namespace trajaug {

using torch::Tensor;
using M3 = Eigen::Matrix<float, 3, 3, Eigen::RowMajor>;
using V3 = Eigen::Vector3f;
using MapM = Eigen::Map<M3>;
using MapV = Eigen::Map<V3>;
using CMapM = Eigen::Map<const M3>;
using CMapV = Eigen::Map<const V3>;

void fk_character_frame(const float* lx, const float* lp, const float* lv, const float* la, const float* rv,
                        const float* ra, const int* parents, int nb, float* x, float* p, float* v, float* a) {
  for (int b = 0; b < nb; ++b) {
    const int q = parents[b + 1];  // bone b + 1 and its parent
    const CMapV l(lp + 3 * b);
    if (q == 0) {
      MapM(x + 9 * b) = CMapM(lx + 9 * b);
      MapV(p + 3 * b) = l;
      MapV(v + 3 * b) = CMapV(rv) + CMapV(lv + 3 * b) + CMapV(ra).cross(l);
      MapV(a + 3 * b) = CMapV(la + 3 * b) + CMapV(ra);
    } else {
      const int k = q - 1;
      const CMapM R(x + 9 * k);
      const V3 r = R * l;
      MapM(x + 9 * b) = R * CMapM(lx + 9 * b);
      MapV(p + 3 * b) = r + CMapV(p + 3 * k);
      MapV(v + 3 * b) = CMapV(v + 3 * k) + R * CMapV(lv + 3 * b) + CMapV(a + 3 * k).cross(r);
      MapV(a + 3 * b) = R * CMapV(la + 3 * b) + CMapV(a + 3 * k);
    }
  }
}

void fk_character_frame_backward(const float* lx, const float* lp, const float* lv, const float* la, const float* ra,
                                 const float* x, const float* a, const int* parents, int nb, float* gx, float* gp,
                                 float* gv, float* ga, float* olx, float* olp, float* olv, float* ola) {
  for (int b = nb - 1; b >= 0; --b) {  // children before parents
    const int q = parents[b + 1];
    const CMapV l(lp + 3 * b);
    const V3 gVi = CMapV(gv + 3 * b), gAi = CMapV(ga + 3 * b), gPi = CMapV(gp + 3 * b);
    const M3 gXi = CMapM(gx + 9 * b);
    if (q == 0) {
      // R_p = I: the local inputs receive the adjoints unrotated; the
      // root's velocities are ground truth (no gradient taken).
      const V3 gr = gPi + gVi.cross(CMapV(ra));
      MapM(olx + 9 * b) = gXi;
      MapV(olp + 3 * b) = gr;
      MapV(olv + 3 * b) = gVi;
      MapV(ola + 3 * b) = gAi;
      continue;
    }
    const int k = q - 1;
    const CMapM R(x + 9 * k);
    const V3 r = R * l;
    const V3 gr = gPi + gVi.cross(CMapV(a + 3 * k));
    MapV(gp + 3 * k) += gPi;
    MapV(gv + 3 * k) += gVi;
    MapV(ga + 3 * k) += gAi + r.cross(gVi);
    MapM(gx + 9 * k) += gAi * CMapV(la + 3 * b).transpose() + gVi * CMapV(lv + 3 * b).transpose() +
                        gr * l.transpose() + gXi * CMapM(lx + 9 * b).transpose();
    MapM(olx + 9 * b) = R.transpose() * gXi;
    MapV(olp + 3 * b) = R.transpose() * gr;
    MapV(olv + 3 * b) = R.transpose() * gVi;
    MapV(ola + 3 * b) = R.transpose() * gAi;
  }
}

namespace {


struct FkFunction : public torch::autograd::Function<FkFunction> {
  static torch::autograd::variable_list forward(torch::autograd::AutogradContext* ctx, Tensor lxfm, Tensor lpos,
                                                Tensor lvel, Tensor lang, Tensor rvel, Tensor rang,
                                                const std::vector<int64_t>& parents) {
    lxfm = lxfm.contiguous();
    lpos = lpos.contiguous();
    lvel = lvel.contiguous();
    lang = lang.contiguous();
    rvel = rvel.contiguous();
    rang = rang.contiguous();
    const int64_t N = lxfm.size(0), nb = lxfm.size(1);
    Tensor X = torch::empty({N, nb, 3, 3}), P = torch::empty({N, nb, 3}), V = torch::empty({N, nb, 3}),
           A = torch::empty({N, nb, 3});
    const float *lx = lxfm.data_ptr<float>(), *lp = lpos.data_ptr<float>(), *lv = lvel.data_ptr<float>(),
                *la = lang.data_ptr<float>(), *rv = rvel.data_ptr<float>(), *ra = rang.data_ptr<float>();
    float *x = X.data_ptr<float>(), *p = P.data_ptr<float>(), *v = V.data_ptr<float>(), *a = A.data_ptr<float>();
    const std::vector<int> par(parents.begin(), parents.end());
    for (int64_t n = 0; n < N; ++n) {
      const int64_t m = 9 * n * nb, t = 3 * n * nb;
      fk_character_frame(lx + m, lp + t, lv + t, la + t, rv + 3 * n, ra + 3 * n, par.data(), static_cast<int>(nb), x + m,
                         p + t, v + t, a + t);
    }
    ctx->save_for_backward({lxfm, lpos, lvel, lang, rang, X, A});
    ctx->saved_data["parents"] = parents;
    return {X, P, V, A};
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor &lxfm = saved[0], &lpos = saved[1], &lvel = saved[2], &lang = saved[3], &rang = saved[4],
                 &X = saved[5], &A = saved[6];
    const std::vector<int64_t> parents = ctx->saved_data["parents"].toIntVector();
    const std::vector<int> par(parents.begin(), parents.end());
    const int64_t N = lxfm.size(0), nb = lxfm.size(1);
    // Adjoints of the outputs, accumulated from children (copied: grads are read-only).
    auto adjoint = [](const Tensor& g, const Tensor& like) {
      return g.defined() ? g.contiguous().clone() : torch::zeros_like(like);
    };
    Tensor gX = adjoint(grads[0], X), gP = adjoint(grads[1], lpos), gV = adjoint(grads[2], lpos),
           gA = adjoint(grads[3], lpos);
    Tensor gLx = torch::empty_like(lxfm), gLp = torch::empty_like(lpos), gLv = torch::empty_like(lvel),
           gLa = torch::empty_like(lang);
    const float *lp = lpos.data_ptr<float>(), *lv = lvel.data_ptr<float>(), *la = lang.data_ptr<float>(),
                *lx = lxfm.data_ptr<float>(), *x = X.data_ptr<float>(), *a = A.data_ptr<float>(),
                *ra = rang.data_ptr<float>();
    float *gx = gX.data_ptr<float>(), *gp = gP.data_ptr<float>(), *gv = gV.data_ptr<float>(), *ga = gA.data_ptr<float>();
    float *olx = gLx.data_ptr<float>(), *olp = gLp.data_ptr<float>(), *olv = gLv.data_ptr<float>(),
          *ola = gLa.data_ptr<float>();
    for (int64_t n = 0; n < N; ++n) {
      const int64_t m = 9 * n * nb, t = 3 * n * nb;
      fk_character_frame_backward(lx + m, lp + t, lv + t, la + t, ra + 3 * n, x + m, a + t, par.data(),
                                  static_cast<int>(nb), gx + m, gp + t, gv + t, ga + t, olx + m, olp + t, olv + t,
                                  ola + t);
    }
    return {gLx, gLp, gLv, gLa, Tensor(), Tensor(), Tensor()};
  }
};

void check_shapes(const Tensor& lxfm, const Tensor& lpos, const Tensor& rvel, const std::vector<int>& parents) {
  const int64_t nb = lxfm.size(1);
  if (lxfm.dim() != 4 || lxfm.size(2) != 3 || lxfm.size(3) != 3 || lpos.dim() != 3 || lpos.size(1) != nb ||
      rvel.dim() != 2 || static_cast<int64_t>(parents.size()) != nb + 1) {
    fail("fk: inconsistent shapes ({} bones, {} parents)", nb, parents.size());
  }
  for (size_t j = 1; j < parents.size(); ++j) {
    if (parents[j] < 0 || parents[j] >= static_cast<int>(j)) fail("fk: bone {} has parent {}", j, parents[j]);
  }
}

}  // namespace

CharacterSpace fk_character(const Tensor& lxfm, const Tensor& lpos, const Tensor& lvel, const Tensor& lang,
                            const Tensor& rvel, const Tensor& rang, const std::vector<int>& parents) {
  check_shapes(lxfm, lpos, rvel, parents);
  const std::vector<int64_t> p(parents.begin(), parents.end());
  const auto out = FkFunction::apply(lxfm, lpos, lvel, lang, rvel.detach(), rang.detach(), p);
  return {out[0], out[1], out[2], out[3]};
}

CharacterSpace fk_character_ops(const Tensor& lxfm, const Tensor& lpos, const Tensor& lvel, const Tensor& lang,
                                const Tensor& rvel, const Tensor& rang, const std::vector<int>& parents) {
  check_shapes(lxfm, lpos, rvel, parents);
  const int J = static_cast<int>(parents.size());
  const Tensor local = torch::cat({lxfm, lpos.unsqueeze(-1), lvel.unsqueeze(-1), lang.unsqueeze(-1)}, -1);  // [N,nb,3,6]
  std::vector<Tensor> X(J), P(J), V(J), A(J);
  for (int j = 1; j < J; ++j) {
    const int p = parents[j];
    const Tensor L = local.select(1, j - 1);
    const Tensor M = p == 0 ? L : torch::matmul(X[p], L);
    X[j] = M.narrow(-1, 0, 3);
    const Tensor rp = M.select(-1, 3);
    const Tensor pv = p == 0 ? rvel : V[p];
    const Tensor pa = p == 0 ? rang : A[p];
    P[j] = p == 0 ? rp : rp + P[p];
    V[j] = pv + M.select(-1, 4) + at::linalg_cross(pa, rp, -1);
    A[j] = M.select(-1, 5) + pa;
  }
  auto stack = [J](std::vector<Tensor>& v) { return torch::stack(std::vector<Tensor>(v.begin() + 1, v.begin() + J), 1); };
  return {stack(X), stack(P), stack(V), stack(A)};
}

Tensor xfm_from_txy(const Tensor& txy) {
  const Tensor a = txy.select(-1, 0), b = txy.select(-1, 1);
  auto unit = [](const Tensor& v) { return v / torch::sqrt(v.square().sum(-1, true) + 1e-12); };
  const Tensor c2 = unit(at::linalg_cross(a, b, -1));
  const Tensor c1 = unit(at::linalg_cross(c2, a, -1));
  return torch::stack({unit(a), c1, c2}, -1);
}

}  // namespace trajaug
