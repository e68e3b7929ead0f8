#include "train/lmm_trainer.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {

const char* lmm_network_name(LmmNetwork n) {
  switch (n) {
    case LmmNetwork::kDecompressor: return "decompressor";
    case LmmNetwork::kStepper: return "stepper";
    case LmmNetwork::kProjector: return "projector";
  }
  return "?";
}

LmmNetwork parse_lmm_network(const std::string& name, const std::string& where) {
  for (LmmNetwork n : {LmmNetwork::kDecompressor, LmmNetwork::kStepper, LmmNetwork::kProjector}) {
    if (name == lmm_network_name(n)) return n;
  }
  fail("{}: network '{}' is not one of decompressor, stepper, projector", where, name);
}

LmmTrainOptions LmmTrainOptions::from_yaml(const YamlMap& m, LmmTrainOptions d) {
  m.expect_keys({"preset", "width", "latent", "layers", "optimizer", "learning_rate", "lr_decay", "lr_decay_every",
                 "weight_decay", "amsgrad", "batch_size", "iterations", "checkpoint_every", "log_every",
                 "stepper_window", "seed"});
  if (m.has("preset") || m.has("width")) {
    d.preset = m.string("preset", d.preset);
    const int width = m.integer("width", 512, 1, 65536);
    try {
      d.architecture = LmmArchitecture::preset(d.preset, width);
    } catch (const Error& e) {
      fail("{}: {}", m.where("preset"), e.what());
    }
  }
  d.architecture.latent = m.integer("latent", d.architecture.latent, 1, 4096);
  const YamlMap layers = m.map("layers");
  layers.expect_keys({"compressor", "decompressor", "stepper", "projector"});
  for (auto [key, v] : {std::pair{"compressor", &d.architecture.compressor},
                        std::pair{"decompressor", &d.architecture.decompressor},
                        std::pair{"stepper", &d.architecture.stepper}, std::pair{"projector", &d.architecture.projector}}) {
    if (!layers.has(key)) continue;
    const int width = v->empty() ? 512 : v->front();
    v->assign(static_cast<size_t>(layers.integer(key, 0, 0, 64)), width);
  }
  if (m.has("optimizer")) d.optimizer.kind = parse_optimizer_kind(m.string("optimizer", ""), m.where("optimizer"));
  d.optimizer.weight_decay = static_cast<float>(m.number("weight_decay", d.optimizer.weight_decay, 0.0, 1.0));
  d.optimizer.amsgrad = m.boolean("amsgrad", d.optimizer.amsgrad);
  d.schedule.lr = static_cast<float>(m.number("learning_rate", d.schedule.lr, 1e-12, 1e12));
  d.schedule.gamma = static_cast<float>(m.number("lr_decay", d.schedule.gamma, 1e-6, 1.0));
  d.schedule.every = m.integer64("lr_decay_every", d.schedule.every, 1, int64_t{1} << 40);
  d.batch_size = m.integer("batch_size", d.batch_size, 1, 1 << 16);
  const YamlMap it = m.map("iterations");
  it.expect_keys({"decompressor", "stepper", "projector"});
  for (LmmNetwork n : {LmmNetwork::kDecompressor, LmmNetwork::kStepper, LmmNetwork::kProjector}) {
    d.iterations[static_cast<int>(n)] =
        it.integer64(lmm_network_name(n), d.iterations[static_cast<int>(n)], 1, int64_t{1} << 40);
  }
  d.checkpoint_every = m.integer64("checkpoint_every", d.checkpoint_every, 1, int64_t{1} << 40);
  d.log_every = m.integer("log_every", d.log_every, 1, 1 << 24);
  d.stepper_window = m.integer("stepper_window", d.stepper_window, 2, 10000);
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void LmmTrainOptions::validate() const {
  optimizer.validate();
  if (batch_size < 1) fail("lmm: batch size {} must be positive", batch_size);
  if (architecture.latent < 1) fail("lmm: latent size {} must be positive", architecture.latent);
  if (stepper_window < 2) fail("lmm: the stepper window of {} frames must be at least 2", stepper_window);
  for (int64_t n : iterations) {
    if (n < 1) fail("lmm: iteration counts must be positive");
  }
}

std::string LmmTrainOptions::signature(LmmNetwork net) const {
  auto widths = [](const std::vector<int>& v) { return fmt::format("[{}]", fmt::join(v, ",")); };
  std::string s = fmt::format(
      "net={} optimizer={} b1={:a} b2={:a} eps={:a} wd={:a} amsgrad={} lr={:a} gamma={:a} every={} batch={} "
      "seed={} latent={}",
      lmm_network_name(net), optimizer_kind_name(optimizer.kind), optimizer.beta1, optimizer.beta2, optimizer.eps,
      optimizer.weight_decay, optimizer.amsgrad, schedule.lr, schedule.gamma, schedule.every, batch_size, seed,
      architecture.latent);
  switch (net) {
    case LmmNetwork::kDecompressor:
      s += " compressor=" + widths(architecture.compressor) + " decompressor=" + widths(architecture.decompressor);
      break;
    case LmmNetwork::kStepper:
      s += fmt::format(" stepper={} window={}", widths(architecture.stepper), stepper_window);
      break;
    case LmmNetwork::kProjector: s += " projector=" + widths(architecture.projector); break;
  }
  return s;
}

}  // namespace trajaug
