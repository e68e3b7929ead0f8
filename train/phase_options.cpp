#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "motion/error.h"
#include "motion/yaml_config.h"
#include "train/phase_trainer.h"

namespace trajaug {

PhaseOptions PhaseOptions::from_yaml(const YamlMap& m, PhaseOptions d) {
  m.expect_keys({"channels", "window_s", "sample_fps", "epochs", "iterations", "batch_size", "learning_rate", "weight_decay", "restart_epochs",
                 "restart_mult", "checkpoint_every", "log_every", "seed"});
  d.channels = m.integer("channels", d.channels, 1, 64);
  d.window_s = static_cast<float>(m.number("window_s", d.window_s, 0.1, 60.0));
  d.sample_fps = static_cast<float>(m.number("sample_fps", d.sample_fps, 1.0, 1000.0));
  d.epochs = m.integer("epochs", d.epochs, 1, 1 << 20);
  d.iterations = m.integer64("iterations", d.iterations, 0, int64_t{1} << 40);
  d.batch_size = m.integer("batch_size", d.batch_size, 1, 1 << 16);
  d.learning_rate = static_cast<float>(m.number("learning_rate", d.learning_rate, 1e-12, 10.0));
  d.weight_decay = static_cast<float>(m.number("weight_decay", d.weight_decay, 0.0, 1.0));
  d.restart_epochs = m.integer("restart_epochs", d.restart_epochs, 1, 1 << 20);
  d.restart_mult = static_cast<float>(m.number("restart_mult", d.restart_mult, 1.0, 100.0));
  d.checkpoint_every = m.integer64("checkpoint_every", d.checkpoint_every, 1, int64_t{1} << 40);
  d.log_every = m.integer("log_every", d.log_every, 1, 1 << 24);
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void PhaseOptions::validate() const {
  if (channels < 1) fail("phases: {} channels", channels);
  if (!(window_s > 0.0f)) fail("phases: window of {} s", window_s);
  if (epochs < 1 || batch_size < 1 || restart_epochs < 1) fail("phases: epochs, batch size and restart period must be positive");
  if (!(restart_mult >= 1.0f)) fail("phases: restart multiplier {} must be at least 1", restart_mult);
}

int PhaseOptions::stride(float fps) const { return std::max(1, static_cast<int>(std::lround(fps / sample_fps))); }

int PhaseOptions::window_samples(float fps) const {
  const int n = static_cast<int>(std::lround(window_s * fps / stride(fps)));
  return std::max(5, n % 2 == 0 ? n + 1 : n);
}

std::string PhaseOptions::signature() const {
  return fmt::format("pae channels={} window={:a} sample_fps={:a} batch={} lr={:a} wd={:a} restart={} mult={:a} seed={} iterations={}", channels,
                     window_s, sample_fps, batch_size, learning_rate, weight_decay, restart_epochs, restart_mult, seed, iterations);
}

float cosine_restart_lr(float lr0, int64_t step, int64_t first_period, float mult) {
  double period = static_cast<double>(std::max<int64_t>(1, first_period));
  double t = static_cast<double>(step);
  while (t >= period) {
    t -= period;
    period *= mult;
  }
  return static_cast<float>(0.5 * lr0 * (1.0 + std::cos(M_PI * t / period)));
}

}  // namespace trajaug
