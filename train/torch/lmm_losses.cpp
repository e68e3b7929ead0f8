#include "train/torch/lmm_losses.h"

#include <cmath>

#include "motion/error.h"
#include "train/torch/kinematics.h"

namespace trajaug {

const char* const kDecompressorTermNames[kDecompressorTerms] = {
    "loc_pos", "loc_txy", "loc_vel",  "loc_ang",  "loc_rvel", "loc_rang", "loc_con", "chr_pos", "chr_xfm",
    "chr_vel", "chr_ang", "lvel_pos", "lvel_rot", "cvel_pos", "cvel_rot", "sreg",    "lreg",    "vreg"};

namespace {

// Term weights (docs/TRAINING.md), in kDecompressorTermNames' order.
constexpr float kWeight[kDecompressorTerms] = {75.0f, 10.0f, 10.0f, 1.25f, 2.0f, 2.0f,  2.0f, 15.0f, 5.0f,
                                               2.0f,  0.75f, 10.0f, 1.75f, 2.0f, 0.75f, 0.1f, 0.1f,  0.01f};

inline float sgn(float e) { return static_cast<float>((e > 0.0f) - (e < 0.0f)); }

// mean |g - p| over the batch: adds sum |g - p| to *acc and -c sgn(g - p) to gp.
inline void l1(const float* g, const float* p, int n, float c, double* acc, float* gp) {
  double s = 0.0;
  for (int k = 0; k < n; ++k) {
    const float e = g[k] - p[k];
    s += std::fabs(e);
    gp[k] -= c * sgn(e);
  }
  *acc += s;
}

// mean |fd(g) - fd(p)|, fd(t) = (t1 - t0) / dt over a window's two frames.
inline void l1_fd(const float* g0, const float* g1, const float* p0, const float* p1, int n, float dt, float c,
                  double* acc, float* gp0, float* gp1) {
  double s = 0.0;
  for (int k = 0; k < n; ++k) {
    const float e = (g1[k] - g0[k]) / dt - (p1[k] - p0[k]) / dt;
    s += std::fabs(e);
    const float d = c * sgn(e) / dt;
    gp1[k] -= d;
    gp0[k] += d;
  }
  *acc += s;
}

struct V {
  float x, y, z;
};
inline V cross(V a, V b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline float dot(V a, V b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V scale(V a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline V add(V a, V b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V load(const float* p) { return {p[0], p[1], p[2]}; }
inline void store(float* p, V v) { p[0] = v.x, p[1] = v.y, p[2] = v.z; }
// |v| as xfm_from_txy's unit() computes it: sqrt(sum v^2 + 1e-12).
inline float norm(V v) { return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z + 1e-12f); }
inline V unit(V v, float s) { return {v.x / s, v.y / s, v.z / s}; }
// d(v / |v|)/dv applied to gy: gy / s - v (v . gy) / s^3.
inline V unit_backward(V v, float s, V gy) {
  const float k = dot(v, gy) / (s * s * s);
  return {gy.x / s - v.x * k, gy.y / s - v.y * k, gy.z / s - v.z * k};
}

// Per bone: the Gram-Schmidt intermediates u1, u2, s0, s1, s2.
constexpr int kGram = 9;

// txy [3x2 row-major] -> xfm [3x3 row-major], columns c0 = a/|a|,
// c2 = unit(a x b), c1 = unit(c2 x a) (xfm_from_txy()).
inline void txy_to_xfm(const float* t, float* x, float* gram) {
  const V a = {t[0], t[2], t[4]}, b = {t[1], t[3], t[5]};
  const V u2 = cross(a, b);
  const float s2 = norm(u2);
  const V c2 = unit(u2, s2);
  const V u1 = cross(c2, a);
  const float s1 = norm(u1);
  const V c1 = unit(u1, s1);
  const float s0 = norm(a);
  const V c0 = unit(a, s0);
  const V c[3] = {c0, c1, c2};
  for (int m = 0; m < 3; ++m) {
    x[m] = c[m].x;
    x[3 + m] = c[m].y;
    x[6 + m] = c[m].z;
  }
  store(gram, u1);
  store(gram + 3, u2);
  gram[6] = s0, gram[7] = s1, gram[8] = s2;
}

// Adds dL/dtxy to gt given dL/dxfm gx.
inline void txy_to_xfm_backward(const float* t, const float* gram, const float* gx, float* gt) {
  const V a = {t[0], t[2], t[4]}, b = {t[1], t[3], t[5]};
  const V u1 = load(gram), u2 = load(gram + 3);
  const float s0 = gram[6], s1 = gram[7], s2 = gram[8];
  const V c2 = unit(u2, s2);
  const V g0 = {gx[0], gx[3], gx[6]}, g1 = {gx[1], gx[4], gx[7]}, g2 = {gx[2], gx[5], gx[8]};
  // u1 = c2 x a: dL/dc2 += a x gu1, dL/da += gu1 x c2.
  const V gu1 = unit_backward(u1, s1, g1);
  const V gc2 = add(g2, cross(a, gu1));
  V ga = cross(gu1, c2);
  // u2 = a x b.
  const V gu2 = unit_backward(u2, s2, gc2);
  ga = add(ga, cross(b, gu2));
  const V gb = cross(gu2, a);
  ga = add(ga, unit_backward(a, s0, g0));
  gt[0] += ga.x, gt[2] += ga.y, gt[4] += ga.z;
  gt[1] += gb.x, gt[3] += gb.y, gt[5] += gb.z;
}

}  // namespace

void DecompressorLossLayout::validate() const {
  if (nb < 1 || latent < 1) fail("lmm loss: {} bones and {} latent columns must be positive", nb, latent);
  if (static_cast<int>(parents.size()) != nb + 1) fail("lmm loss: {} parents for {} bones", parents.size(), nb + 1);
  for (int j = 1; j <= nb; ++j) {
    if (parents[j] < 0 || parents[j] >= j) fail("lmm loss: bone {} has parent {}", j, parents[j]);
  }
  if (!(dt > 0.0f)) fail("lmm loss: dt {} must be positive", dt);
  auto fits = [](int off, int n, int cols, const char* what) {
    if (off < 0 || off + n > cols) fail("lmm loss: block {} [{}, {}) outside {} columns", what, off, off + n, cols);
  };
  fits(out_pos, 3 * nb, out_cols, "out_pos");
  fits(out_txy, 6 * nb, out_cols, "out_txy");
  fits(out_vel, 3 * nb, out_cols, "out_vel");
  fits(out_ang, 3 * nb, out_cols, "out_ang");
  fits(out_rvel, 3, out_cols, "out_rvel");
  fits(out_rang, 3, out_cols, "out_rang");
  fits(out_con, 2, out_cols, "out_con");
  fits(y_lpos, 3 * nb, y_cols, "y_lpos");
  fits(y_ltxy, 6 * nb, y_cols, "y_ltxy");
  fits(y_lvel, 3 * nb, y_cols, "y_lvel");
  fits(y_lang, 3 * nb, y_cols, "y_lang");
  fits(y_cpos, 3 * nb, y_cols, "y_cpos");
  fits(y_cvel, 3 * nb, y_cols, "y_cvel");
  fits(y_cang, 3 * nb, y_cols, "y_cang");
  fits(y_rvel, 3, y_cols, "y_rvel");
  fits(y_rang, 3, y_cols, "y_rang");
  fits(y_con, 2, y_cols, "y_con");
  fits(y_cxfm, 9 * nb, y_cols, "y_cxfm");
}

DecompressorLoss::DecompressorLoss(DecompressorLossLayout layout) : layout_(std::move(layout)) {
  layout_.validate();
  const size_t nb = static_cast<size_t>(layout_.nb);
  for (int f = 0; f < 2; ++f) {
    xfm_[f].resize(9 * nb);
    gram_[f].resize(kGram * nb);
    cx_[f].resize(9 * nb);
    cp_[f].resize(3 * nb);
    cv_[f].resize(3 * nb);
    ca_[f].resize(3 * nb);
    gcx_[f].resize(9 * nb);
    gcp_[f].resize(3 * nb);
    gcv_[f].resize(3 * nb);
    gca_[f].resize(3 * nb);
  }
  glx_.resize(9 * nb);
  glp_.resize(3 * nb);
  glv_.resize(3 * nb);
  gla_.resize(3 * nb);
}

void DecompressorLoss::evaluate(const float* out, const float* y, const float* z, int B, float* terms, float* grad_out,
                                float* grad_z) {
  const DecompressorLossLayout& L = layout_;
  const int nb = L.nb, nl = L.latent, N = 2 * B;
  const float dt = L.dt;
  // Element counts of each term's mean.
  const double n3 = 3.0 * nb * N, n6 = 6.0 * nb * N, n9 = 9.0 * nb * N;
  const double count[kDecompressorTerms] = {n3,      n6,     n3,     n3,           3.0 * N,      3.0 * N,
                                            2.0 * N, n3,     n9,     n3,           n3,           n3 / 2,
                                            n6 / 2,  n3 / 2, n9 / 2, 1.0 * N * nl, 1.0 * N * nl, 0.5 * N * nl};
  float c[kDecompressorTerms];
  for (int t = 0; t < kDecompressorTerms; ++t) c[t] = static_cast<float>(kWeight[t] / count[t]);
  double acc[kDecompressorTerms] = {};
  for (int b = 0; b < B; ++b) {
    const float* o[2] = {out + static_cast<size_t>(2 * b) * L.out_cols,
                         out + static_cast<size_t>(2 * b + 1) * L.out_cols};
    const float* g[2] = {y + static_cast<size_t>(2 * b) * L.y_cols, y + static_cast<size_t>(2 * b + 1) * L.y_cols};
    float* go[2] = {grad_out + static_cast<size_t>(2 * b) * L.out_cols,
                    grad_out + static_cast<size_t>(2 * b + 1) * L.out_cols};
    for (int f = 0; f < 2; ++f) {
      for (int k = 0; k < L.out_cols; ++k) go[f][k] = 0.0f;
      for (int i = 0; i < nb; ++i)
        txy_to_xfm(o[f] + L.out_txy + 6 * i, xfm_[f].data() + 9 * i, gram_[f].data() + kGram * i);
      fk_character_frame(xfm_[f].data(), o[f] + L.out_pos, o[f] + L.out_vel, o[f] + L.out_ang, g[f] + L.y_rvel,
                         g[f] + L.y_rang, L.parents.data(), nb, cx_[f].data(), cp_[f].data(), cv_[f].data(),
                         ca_[f].data());
      l1(g[f] + L.y_lpos, o[f] + L.out_pos, 3 * nb, c[0], &acc[0], go[f] + L.out_pos);
      l1(g[f] + L.y_ltxy, o[f] + L.out_txy, 6 * nb, c[1], &acc[1], go[f] + L.out_txy);
      l1(g[f] + L.y_lvel, o[f] + L.out_vel, 3 * nb, c[2], &acc[2], go[f] + L.out_vel);
      l1(g[f] + L.y_lang, o[f] + L.out_ang, 3 * nb, c[3], &acc[3], go[f] + L.out_ang);
      l1(g[f] + L.y_rvel, o[f] + L.out_rvel, 3, c[4], &acc[4], go[f] + L.out_rvel);
      l1(g[f] + L.y_rang, o[f] + L.out_rang, 3, c[5], &acc[5], go[f] + L.out_rang);
      l1(g[f] + L.y_con, o[f] + L.out_con, 2, c[6], &acc[6], go[f] + L.out_con);
      for (std::vector<float>* a : {&gcx_[f], &gcp_[f], &gcv_[f], &gca_[f]}) std::fill(a->begin(), a->end(), 0.0f);
      l1(g[f] + L.y_cpos, cp_[f].data(), 3 * nb, c[7], &acc[7], gcp_[f].data());
      l1(g[f] + L.y_cxfm, cx_[f].data(), 9 * nb, c[8], &acc[8], gcx_[f].data());
      l1(g[f] + L.y_cvel, cv_[f].data(), 3 * nb, c[9], &acc[9], gcv_[f].data());
      l1(g[f] + L.y_cang, ca_[f].data(), 3 * nb, c[10], &acc[10], gca_[f].data());
    }
    // Finite differences across the window.
    l1_fd(g[0] + L.y_lpos, g[1] + L.y_lpos, o[0] + L.out_pos, o[1] + L.out_pos, 3 * nb, dt, c[11], &acc[11],
          go[0] + L.out_pos, go[1] + L.out_pos);
    l1_fd(g[0] + L.y_ltxy, g[1] + L.y_ltxy, o[0] + L.out_txy, o[1] + L.out_txy, 6 * nb, dt, c[12], &acc[12],
          go[0] + L.out_txy, go[1] + L.out_txy);
    l1_fd(g[0] + L.y_cpos, g[1] + L.y_cpos, cp_[0].data(), cp_[1].data(), 3 * nb, dt, c[13], &acc[13], gcp_[0].data(),
          gcp_[1].data());
    l1_fd(g[0] + L.y_cxfm, g[1] + L.y_cxfm, cx_[0].data(), cx_[1].data(), 9 * nb, dt, c[14], &acc[14], gcx_[0].data(),
          gcx_[1].data());
    // Back through FK and Gram-Schmidt to the output.
    for (int f = 0; f < 2; ++f) {
      fk_character_frame_backward(xfm_[f].data(), o[f] + L.out_pos, o[f] + L.out_vel, o[f] + L.out_ang, g[f] + L.y_rang,
                                  cx_[f].data(), ca_[f].data(), L.parents.data(), nb, gcx_[f].data(), gcp_[f].data(),
                                  gcv_[f].data(), gca_[f].data(), glx_.data(), glp_.data(), glv_.data(), gla_.data());
      for (int k = 0; k < 3 * nb; ++k) {
        go[f][L.out_pos + k] += glp_[k];
        go[f][L.out_vel + k] += glv_[k];
        go[f][L.out_ang + k] += gla_[k];
      }
      for (int i = 0; i < nb; ++i) {
        txy_to_xfm_backward(o[f] + L.out_txy + 6 * i, gram_[f].data() + kGram * i, glx_.data() + 9 * i,
                            go[f] + L.out_txy + 6 * i);
      }
    }
  }
  // Latent: L1 (0.1), L2 (0.1) and velocity (0.01) regularisers.
  for (int n = 0; n < N; ++n) {
    const float* zn = z + static_cast<size_t>(n) * nl;
    float* gz = grad_z + static_cast<size_t>(n) * nl;
    double s1 = 0.0, s2 = 0.0;
    for (int k = 0; k < nl; ++k) {
      const float v = zn[k];
      s1 += std::fabs(v);
      s2 += static_cast<double>(v) * v;
      gz[k] = c[15] * sgn(v) + c[16] * 2.0f * v;
    }
    acc[15] += s1;
    acc[16] += s2;
  }
  for (int b = 0; b < B; ++b) {
    const float* z0 = z + static_cast<size_t>(2 * b) * nl;
    const float* z1 = z0 + nl;
    float* g0 = grad_z + static_cast<size_t>(2 * b) * nl;
    float* g1 = g0 + nl;
    double s = 0.0;
    for (int k = 0; k < nl; ++k) {
      const float e = (z1[k] - z0[k]) / dt;
      s += std::fabs(e);
      const float d = c[17] * sgn(e) / dt;
      g1[k] += d;
      g0[k] -= d;
    }
    acc[17] += s;
  }
  for (int t = 0; t < kDecompressorTerms; ++t) terms[t] = static_cast<float>(kWeight[t] * (acc[t] / count[t]));
}

void stepper_loss(const float* T, const float* G, int W, int B, int nf, int nl, float dt, float* terms, float* grad) {
  const int S = nf + nl;
  const double nx = 1.0 * B * W * nf, nz = 1.0 * B * W * nl, nvx = 1.0 * B * (W - 1) * nf, nvz = 1.0 * B * (W - 1) * nl;
  const float cx = static_cast<float>(2.0 / nx), cz = static_cast<float>(15.0 / nz);
  const float cvx = static_cast<float>(0.2 / nvx), cvz = static_cast<float>(1.5 / nvz);
  double acc[4] = {};
  const size_t rows = static_cast<size_t>(W) * B;
  for (size_t r = 0; r < rows; ++r) {
    const float* t = T + r * S;
    const float* g = G + r * S;
    float* d = grad + r * S;
    for (int k = 0; k < S; ++k) {
      const float e = g[k] - t[k];
      acc[k < nf ? 0 : 1] += std::fabs(e);
      d[k] = -(k < nf ? cx : cz) * sgn(e);
    }
  }
  const size_t step = static_cast<size_t>(B) * S;
  for (size_t r = 0; r + B < rows; ++r) {  // rows r and r + B: one item, steps w and w + 1
    const float *t0 = T + r * S, *t1 = t0 + step, *g0 = G + r * S, *g1 = g0 + step;
    float* d0 = grad + r * S;
    float* d1 = d0 + step;
    for (int k = 0; k < S; ++k) {
      const float e = (g1[k] - g0[k]) / dt - (t1[k] - t0[k]) / dt;
      acc[k < nf ? 2 : 3] += std::fabs(e);
      const float v = (k < nf ? cvx : cvz) * sgn(e) / dt;
      d1[k] -= v;
      d0[k] += v;
    }
  }
  terms[0] = static_cast<float>(2.0 * (acc[0] / nx));
  terms[1] = static_cast<float>(15.0 * (acc[1] / nz));
  terms[2] = static_cast<float>(0.2 * (acc[2] / nvx));
  terms[3] = static_cast<float>(1.5 * (acc[3] / nvz));
}

void projector_loss(const float* xhat, const float* out, const float* target, const float* distance, int B, int nf,
                    int nl, float* terms, float* grad) {
  const int S = nf + nl;
  const double nx = 1.0 * B * nf, nz = 1.0 * B * nl;
  const float cx = static_cast<float>(1.0 / nx), cz = static_cast<float>(9.0 / nz), cd = static_cast<float>(0.2 / B);
  double acc[3] = {};
  for (int b = 0; b < B; ++b) {
    const float *q = xhat + static_cast<size_t>(b) * nf, *o = out + static_cast<size_t>(b) * S,
                *t = target + static_cast<size_t>(b) * S;
    float* g = grad + static_cast<size_t>(b) * S;
    float ss = 0.0f;
    for (int k = 0; k < nf; ++k) {
      const float r = q[k] - o[k];
      ss += r * r;
    }
    const float d = std::sqrt(ss + 1e-12f);
    const float ed = distance[b] - d;
    acc[2] += std::fabs(ed);
    // dL/dd = -cd sgn(ed); dd/do_k = -(q_k - o_k) / d.
    const float kd = cd * sgn(ed) / d;
    for (int k = 0; k < S; ++k) {
      const float e = t[k] - o[k];
      acc[k < nf ? 0 : 1] += std::fabs(e);
      g[k] = -(k < nf ? cx : cz) * sgn(e) + (k < nf ? kd * (q[k] - o[k]) : 0.0f);
    }
  }
  terms[0] = static_cast<float>(1.0 * (acc[0] / nx));
  terms[1] = static_cast<float>(9.0 * (acc[1] / nz));
  terms[2] = static_cast<float>(0.2 * (acc[2] / B));
}

}  // namespace trajaug
