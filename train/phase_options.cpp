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
  d.schedule = TrainSchedule::from_yaml(m, d.schedule);
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void PhaseOptions::validate() const {
  schedule.validate("phases");
  if (channels < 1) fail("phases: {} channels", channels);
  if (!(window_s > 0.0f)) fail("phases: window of {} s", window_s);
}

int PhaseOptions::stride(float fps) const { return std::max(1, static_cast<int>(std::lround(fps / sample_fps))); }

int PhaseOptions::window_samples(float fps) const {
  const int n = static_cast<int>(std::lround(window_s * fps / stride(fps)));
  return std::max(5, n % 2 == 0 ? n + 1 : n);
}

std::string PhaseOptions::signature() const {
  return fmt::format("pae channels={} window={:a} sample_fps={:a} batch={} lr={:a} wd={:a} restart={} mult={:a} seed={} iterations={}", channels,
                     window_s, sample_fps, schedule.batch_size, schedule.learning_rate, schedule.weight_decay,
                     schedule.restart_epochs, schedule.restart_mult, seed, schedule.iterations);
}

}  // namespace trajaug
