#include "train/optimizer.h"

#include <algorithm>
#include <cmath>

#include "motion/error.h"

namespace trajaug {

OptimizerKind parse_optimizer_kind(const std::string& name, const std::string& where) {
  if (name == "adamw") return OptimizerKind::kAdamW;
  if (name == "radam") return OptimizerKind::kRAdam;
  fail("{}: optimizer '{}' is not one of radam, adamw", where, name);
}

const char* optimizer_kind_name(OptimizerKind k) { return k == OptimizerKind::kAdamW ? "adamw" : "radam"; }

void OptimizerOptions::validate() const {
  if (!(beta1 >= 0.0f && beta1 < 1.0f)) fail("optimizer: beta1 {} must be in [0, 1)", beta1);
  if (!(beta2 >= 0.0f && beta2 < 1.0f)) fail("optimizer: beta2 {} must be in [0, 1)", beta2);
  if (!(eps > 0.0f)) fail("optimizer: eps {} must be positive", eps);
  if (!(weight_decay >= 0.0f)) fail("optimizer: weight decay {} must be non-negative", weight_decay);
}

FusedOptimizer::FusedOptimizer(const OptimizerOptions& options, size_t parameters) : options_(options), n_(parameters) {
  options_.validate();
  state_.m.assign(n_, 0.0f);
  state_.v.assign(n_, 0.0f);
  if (options_.kind == OptimizerKind::kAdamW && options_.amsgrad) state_.vmax.assign(n_, 0.0f);
}

void FusedOptimizer::set_state(OptimizerState s) {
  const size_t vmax = options_.kind == OptimizerKind::kAdamW && options_.amsgrad ? n_ : 0;
  if (s.m.size() != n_ || s.v.size() != n_ || s.vmax.size() != vmax || s.step < 0) {
    fail("optimizer: a state of {} / {} / {} values at step {} does not fit {} parameters ({})", s.m.size(), s.v.size(),
         s.vmax.size(), s.step, n_, optimizer_kind_name(options_.kind));
  }
  state_ = std::move(s);
}

namespace {

// The per-element passes, compiled for AVX-512, AVX2+FMA and baseline x86-64
// and picked at load time (GCC function multiversioning), so one binary is
// fast on any x86 machine. Each reads the gradient once and zeroes it for the
// next accumulation. Plain IEEE sqrt and division: no fast-math.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define TRAJAUG_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define TRAJAUG_CLONES
#endif

TRAJAUG_CLONES void adamw_pass(size_t n, float* __restrict p, float* __restrict g, float* __restrict m,
                               float* __restrict v, float* __restrict vmax, float decay, float b1, float b2, float c1,
                               float c2, float step_size, float inv_sqrt_bc2, float eps) {
  for (size_t i = 0; i < n; ++i) {
    const float gi = g[i];
    g[i] = 0.0f;
    const float mi = m[i] * b1 + c1 * gi;
    const float vi = v[i] * b2 + c2 * gi * gi;
    m[i] = mi;
    v[i] = vi;
    float denom_v = vi;
    if (vmax) {
      denom_v = vmax[i] > vi ? vmax[i] : vi;
      vmax[i] = denom_v;
    }
    p[i] = p[i] * decay - step_size * mi / (std::sqrt(denom_v) * inv_sqrt_bc2 + eps);
  }
}

TRAJAUG_CLONES void radam_pass(size_t n, float* __restrict p, float* __restrict g, float* __restrict m,
                               float* __restrict v, float decay, float b1, float b2, float c1, float c2,
                               float adaptive, float sqrt_bc2, float eps) {
  for (size_t i = 0; i < n; ++i) {
    const float gi = g[i];
    g[i] = 0.0f;
    const float mi = m[i] * b1 + c1 * gi;
    const float vi = v[i] * b2 + c2 * gi * gi;
    m[i] = mi;
    v[i] = vi;
    p[i] = p[i] * decay - adaptive * mi * sqrt_bc2 / (std::sqrt(vi) + eps);
  }
}

// RAdam's first steps (rho_t <= 5): momentum SGD; the second moment still accumulates.
TRAJAUG_CLONES void radam_sgd_pass(size_t n, float* __restrict p, float* __restrict g, float* __restrict m,
                                   float* __restrict v, float decay, float b1, float b2, float c1, float c2,
                                   float step_size) {
  for (size_t i = 0; i < n; ++i) {
    const float gi = g[i];
    g[i] = 0.0f;
    const float mi = m[i] * b1 + c1 * gi;
    m[i] = mi;
    v[i] = v[i] * b2 + c2 * gi * gi;
    p[i] = p[i] * decay - step_size * mi;
  }
}

}  // namespace

void FusedOptimizer::step(float* p, float* g, float lr) {
  const OptimizerOptions& o = options_;
  const int64_t t = ++state_.step;
  // The scalar factors in double, as torch computes them in Python floats.
  const double b1 = o.beta1, b2 = o.beta2;
  const double bc1 = 1.0 - std::pow(b1, static_cast<double>(t));
  const double bc2 = 1.0 - std::pow(b2, static_cast<double>(t));
  const float decay = static_cast<float>(1.0 - static_cast<double>(lr) * o.weight_decay);
  const float c1 = 1.0f - o.beta1, c2 = 1.0f - o.beta2;
  const float step_size = static_cast<float>(lr / bc1);
  if (o.kind == OptimizerKind::kAdamW) {
    adamw_pass(n_, p, g, state_.m.data(), state_.v.data(), o.amsgrad ? state_.vmax.data() : nullptr, decay, o.beta1,
               o.beta2, c1, c2, step_size, static_cast<float>(1.0 / std::sqrt(bc2)), o.eps);
    return;
  }
  // RAdam: the variance rectification term r_t, or plain momentum SGD while
  // the approximated SMA length rho_t is <= 5.
  const double rho_inf = 2.0 / (1.0 - b2) - 1.0;
  const double rho_t = rho_inf - 2.0 * t * std::pow(b2, static_cast<double>(t)) / bc2;
  if (rho_t > 5.0) {
    const double r = std::sqrt((rho_t - 4.0) * (rho_t - 2.0) * rho_inf / ((rho_inf - 4.0) * (rho_inf - 2.0) * rho_t));
    radam_pass(n_, p, g, state_.m.data(), state_.v.data(), decay, o.beta1, o.beta2, c1, c2,
               static_cast<float>(step_size * r), static_cast<float>(std::sqrt(bc2)), o.eps);
  } else {
    radam_sgd_pass(n_, p, g, state_.m.data(), state_.v.data(), decay, o.beta1, o.beta2, c1, c2, step_size);
  }
}

float StepDecaySchedule::at(int64_t step) const {
  return static_cast<float>(lr * std::pow(static_cast<double>(gamma), static_cast<double>(step / every)));
}

}  // namespace trajaug
