#include <fmt/format.h>
#include <fmt/ranges.h>

#include "motion/error.h"
#include "motion/yaml_config.h"
#include "train/mann_trainer.h"

namespace trajaug {

MannTrainOptions MannTrainOptions::from_yaml(const YamlMap& m, MannTrainOptions d) {
  m.expect_keys({"experts", "gating_hidden", "width", "layers", "dropout", "epochs", "iterations", "batch_size", "learning_rate",
                 "weight_decay", "restart_epochs", "restart_mult", "foot_skating_weight", "bone_length_weight",
                 "gating_phase_noise", "gating_amplitude_noise", "pose_noise", "rollout_frames",
                 "checkpoint_every", "log_every", "seed"});
  d.experts = m.integer("experts", d.experts, 1, 64);
  d.gating_hidden = m.integer("gating_hidden", d.gating_hidden, 1, 4096);
  const int width = m.integer("width", d.hidden.empty() ? 512 : d.hidden[0], 1, 8192);
  const int layers = m.integer("layers", static_cast<int>(d.hidden.size()) + 1, 1, 16);
  d.hidden.assign(static_cast<size_t>(layers - 1), width);
  d.dropout = static_cast<float>(m.number("dropout", d.dropout, 0.0, 0.95));
  d.schedule = TrainSchedule::from_yaml(m, d.schedule);
  d.foot_skating_weight = static_cast<float>(m.number("foot_skating_weight", d.foot_skating_weight, 0.0, 1e6));
  d.bone_length_weight = static_cast<float>(m.number("bone_length_weight", d.bone_length_weight, 0.0, 1e6));
  d.gating_phase_noise = static_cast<float>(m.number("gating_phase_noise", d.gating_phase_noise, 0.0, 0.5));
  d.gating_amplitude_noise = static_cast<float>(m.number("gating_amplitude_noise", d.gating_amplitude_noise, 0.0, 2.0));
  d.pose_noise = static_cast<float>(m.number("pose_noise", d.pose_noise, 0.0, 10.0));
  d.rollout_frames = m.integer("rollout_frames", d.rollout_frames, 1, 60);
  d.seed = static_cast<uint64_t>(m.integer64("seed", static_cast<int64_t>(d.seed), 0, int64_t{1} << 53));
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void MannTrainOptions::validate() const {
  schedule.validate("mann");
  if (experts < 1) fail("mann: experts {} must be at least 1", experts);
  if (gating_hidden < 1) fail("mann: gating_hidden {} must be at least 1", gating_hidden);
  if (!(dropout >= 0.0f && dropout < 1.0f)) fail("mann: dropout {} must be in [0, 1)", dropout);
  if (!(gating_phase_noise >= 0.0f && gating_phase_noise <= 0.5f)) {
    fail("mann: gating_phase_noise {} must be in [0, 0.5] cycles", gating_phase_noise);
  }
  if (!(gating_amplitude_noise >= 0.0f && gating_amplitude_noise <= 2.0f)) {
    fail("mann: gating_amplitude_noise {} must be in [0, 2]", gating_amplitude_noise);
  }
  if (!(pose_noise >= 0.0f && pose_noise <= 10.0f)) fail("mann: pose_noise {} must be in [0, 10]", pose_noise);
  if (rollout_frames < 1 || rollout_frames > 60) fail("mann: rollout_frames {} must be in [1, 60]", rollout_frames);
  for (double f : snapshot_fractions) {
    if (!(f > 0.0 && f < 1.0)) fail("mann: snapshot fraction {} must be in (0, 1)", f);
  }
}

std::string snapshot_dir(double fraction) { return fmt::format("p{:g}", fraction * 100.0); }

std::string MannTrainOptions::signature() const {
  return fmt::format(
      "mann experts={} gating={} hidden=[{}] dropout={:a} batch={} lr={:a} wd={:a} restart={} mult={:a} fs={:a} bl={:a} "
      "seed={} iterations={}{}{}",
      experts, gating_hidden, fmt::join(hidden, ","), dropout, schedule.batch_size, schedule.learning_rate,
      schedule.weight_decay, schedule.restart_epochs, schedule.restart_mult, foot_skating_weight, bone_length_weight,
      seed, schedule.iterations,
      // Absent when off: a signature (and the stage cache keyed on it) of a
      // run without noise stays what it was.
      gating_phase_noise > 0.0f || gating_amplitude_noise > 0.0f || pose_noise > 0.0f
          ? fmt::format(" noise=[{:a},{:a},{:a}]", gating_phase_noise, gating_amplitude_noise, pose_noise)
          : std::string(),
      rollout_frames > 1 ? fmt::format(" rollout={}", rollout_frames) : std::string());
}

}  // namespace trajaug
