#include "train/train_schedule.h"

#include <algorithm>
#include <cmath>

#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {

TrainSchedule TrainSchedule::from_yaml(const YamlMap& m, TrainSchedule d) {
  d.epochs = m.number("epochs", d.epochs, 1e-3, 1 << 20);
  d.iterations = m.integer64("iterations", d.iterations, 0, int64_t{1} << 40);
  d.batch_size = m.integer("batch_size", d.batch_size, 1, 1 << 16);
  d.learning_rate = static_cast<float>(m.number("learning_rate", d.learning_rate, 1e-12, 10.0));
  d.weight_decay = static_cast<float>(m.number("weight_decay", d.weight_decay, 0.0, 1.0));
  d.restart_epochs = m.number("restart_epochs", d.restart_epochs, 1e-3, 1 << 20);
  d.restart_mult = static_cast<float>(m.number("restart_mult", d.restart_mult, 1.0, 100.0));
  d.checkpoint_every = m.integer64("checkpoint_every", d.checkpoint_every, 1, int64_t{1} << 40);
  d.log_every = m.integer("log_every", d.log_every, 1, 1 << 24);
  return d;
}

void TrainSchedule::validate(const std::string& who) const {
  if (!(epochs >= 1e-3 && epochs <= (1 << 20))) fail("{}: epochs {} must be in [0.001, 2^20]", who, epochs);
  if (iterations < 0) fail("{}: iterations {} must not be negative (0: train `epochs` epochs)", who, iterations);
  if (batch_size < 1) fail("{}: batch_size {} must be at least 1", who, batch_size);
  if (!(learning_rate > 0.0f) || !std::isfinite(learning_rate)) {
    fail("{}: learning_rate {} must be positive and finite", who, learning_rate);
  }
  if (!(weight_decay >= 0.0f && weight_decay <= 1.0f)) fail("{}: weight_decay {} must be in [0, 1]", who, weight_decay);
  if (!(restart_epochs >= 1e-3 && restart_epochs <= (1 << 20))) {
    fail("{}: restart_epochs {} must be in [0.001, 2^20]", who, restart_epochs);
  }
  if (!(restart_mult >= 1.0f) || !std::isfinite(restart_mult)) {
    fail("{}: restart_mult {} must be at least 1", who, restart_mult);
  }
  if (checkpoint_every < 1) fail("{}: checkpoint_every {} must be at least 1", who, checkpoint_every);
  if (log_every < 1) fail("{}: log_every {} must be at least 1", who, log_every);
}

int64_t TrainSchedule::total_iterations(int64_t batches_per_epoch) const {
  return iterations > 0 ? iterations : std::max<int64_t>(1, std::llround(static_cast<double>(batches_per_epoch) * epochs));
}

int64_t TrainSchedule::first_period(int64_t batches_per_epoch) const {
  return iterations > 0 ? iterations
                        : std::max<int64_t>(1, std::llround(static_cast<double>(batches_per_epoch) * restart_epochs));
}

float TrainSchedule::period_mult() const { return iterations > 0 ? 1.0f : restart_mult; }

float TrainSchedule::learning_rate_at(int64_t step, int64_t batches_per_epoch) const {
  return cosine_restart_lr(learning_rate, step, first_period(batches_per_epoch), period_mult());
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
