#pragma once
// Fused first-order optimizers over one flat parameter buffer (DESIGN.md
// "Trainers keep one flat parameter and gradient buffer per network"): one
// pass over the floats per step, no per-tensor dispatch and no temporaries,
// which is what makes small-batch training fast here (LibTorch 1.13's C++
// Adam costs ~13 ms a step on a 0.7 M parameter net, and it has no RAdam).
//
//   AdamW (Loshchilov & Hutter), optionally with AMSGrad (the LMM reference's
//   choice), exactly as torch.optim.AdamW computes it.
//   RAdam (Liu et al. 2020; the paper's choice), as torch.optim.RAdam
//   computes it, with decoupled weight decay (p *= 1 - lr * wd) like AdamW.
//
// The state (moments, step) is plain floats, saved in checkpoints.

#include <cstdint>
#include <string>
#include <vector>

namespace trajaug {

class YamlMap;

enum class OptimizerKind { kAdamW, kRAdam };
OptimizerKind parse_optimizer_kind(const std::string& name, const std::string& where);
const char* optimizer_kind_name(OptimizerKind k);

struct OptimizerOptions {
  OptimizerKind kind = OptimizerKind::kRAdam;
  float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  float weight_decay = 0.001f;
  bool amsgrad = true;  // AdamW only
  void validate() const;
};

struct OptimizerState {
  int64_t step = 0;
  std::vector<float> m, v, vmax;  // vmax: AMSGrad only (else empty)
};

class FusedOptimizer {
 public:
  FusedOptimizer(const OptimizerOptions& options, size_t parameters);
  // One update of `params` [n] with `grads` [n] at learning rate `lr`; the
  // gradient is consumed (zeroed, ready for the next accumulation).
  void step(float* params, float* grads, float lr);
  const OptimizerOptions& options() const { return options_; }
  const OptimizerState& state() const { return state_; }
  // Throws Error when the sizes do not fit this optimizer.
  void set_state(OptimizerState s);
  size_t size() const { return n_; }

 private:
  OptimizerOptions options_;
  size_t n_;
  OptimizerState state_;
};

// Exponential decay by steps: lr0 * gamma^floor(step / every) (the LMM
// reference's ExponentialLR(0.99) stepped every 1000 iterations). Stateless, so
// a resumed run needs only the step.
struct StepDecaySchedule {
  float lr = 1e-3f, gamma = 0.99f;
  int64_t every = 1000;
  float at(int64_t step) const;
};

}  // namespace trajaug
