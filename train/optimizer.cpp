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

void FusedOptimizer::step(float* p, const float* g, float lr) {
  const OptimizerOptions& o = options_;
  const int64_t t = ++state_.step;
  // The scalar factors in double, as torch computes them in Python floats.
  const double b1 = o.beta1, b2 = o.beta2;
  const double bc1 = 1.0 - std::pow(b1, static_cast<double>(t));
  const double bc2 = 1.0 - std::pow(b2, static_cast<double>(t));
  const float decay = static_cast<float>(1.0 - static_cast<double>(lr) * o.weight_decay);
  const float c1 = 1.0f - o.beta1, c2 = 1.0f - o.beta2;
  float* m = state_.m.data();
  float* v = state_.v.data();
  const size_t n = n_;
  if (o.kind == OptimizerKind::kAdamW) {
    const float step_size = static_cast<float>(lr / bc1);
    const float inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(bc2));
    if (o.amsgrad) {
      float* vm = state_.vmax.data();
      for (size_t i = 0; i < n; ++i) {
        p[i] *= decay;
        m[i] = m[i] * o.beta1 + c1 * g[i];
        v[i] = v[i] * o.beta2 + c2 * g[i] * g[i];
        vm[i] = std::max(vm[i], v[i]);
        p[i] -= step_size * m[i] / (std::sqrt(vm[i]) * inv_sqrt_bc2 + o.eps);
      }
    } else {
      for (size_t i = 0; i < n; ++i) {
        p[i] *= decay;
        m[i] = m[i] * o.beta1 + c1 * g[i];
        v[i] = v[i] * o.beta2 + c2 * g[i] * g[i];
        p[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + o.eps);
      }
    }
    return;
  }
  // RAdam: the variance rectification term r_t, or plain momentum SGD while
  // the approximated SMA length rho_t is <= 5.
  const double rho_inf = 2.0 / (1.0 - b2) - 1.0;
  const double rho_t = rho_inf - 2.0 * t * std::pow(b2, static_cast<double>(t)) / bc2;
  const float step_size = static_cast<float>(lr / bc1);
  if (rho_t > 5.0) {
    const double r = std::sqrt((rho_t - 4.0) * (rho_t - 2.0) * rho_inf / ((rho_inf - 4.0) * (rho_inf - 2.0) * rho_t));
    const float adaptive = static_cast<float>(step_size * r);
    const float sqrt_bc2 = static_cast<float>(std::sqrt(bc2));
    for (size_t i = 0; i < n; ++i) {
      p[i] *= decay;
      m[i] = m[i] * o.beta1 + c1 * g[i];
      v[i] = v[i] * o.beta2 + c2 * g[i] * g[i];
      p[i] -= adaptive * m[i] * sqrt_bc2 / (std::sqrt(v[i]) + o.eps);
    }
  } else {
    for (size_t i = 0; i < n; ++i) {
      p[i] *= decay;
      m[i] = m[i] * o.beta1 + c1 * g[i];
      v[i] = v[i] * o.beta2 + c2 * g[i] * g[i];
      p[i] -= step_size * m[i];
    }
  }
}

float StepDecaySchedule::at(int64_t step) const {
  return static_cast<float>(lr * std::pow(static_cast<double>(gamma), static_cast<double>(step / every)));
}

}  // namespace trajaug
