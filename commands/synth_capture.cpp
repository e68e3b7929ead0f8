// `trajaug synth-capture`.

#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/config.h"
#include "models/lmm_capture.h"
#include "motion/synth/synth_capture.h"

namespace trajaug {

void run_synth_capture(const SynthCaptureArgs& a, const Config& config) {
  if (!a.from_lmm.empty()) {
    // Defaults from the config's reproduce.lmm_capture, so this writes what reproduce uses.
    LmmCaptureOptions opt = config.reproduce ? config.reproduce->lmm_capture : LmmCaptureOptions{};
    if (a.seed) opt.seed = *a.seed;
    if (a.minutes) opt.minutes = *a.minutes;
    if (a.direction_bias) opt.direction_bias = *a.direction_bias;
    if (a.takes) opt.takes = *a.takes;
    if (a.foot_lock) opt.foot_lock = true;
    opt.simulation = config.motion_matching.simulation;
    opt.threads = config.threads;
    opt.validate();
    spdlog::info("synth-capture --from-lmm {}: {:.1f} minutes in {} takes, seed {}, direction bias {:.2f}", a.from_lmm,
                 opt.minutes, opt.takes, opt.seed, opt.direction_bias);
    const LmmNets nets = load_lmm_nets(a.from_lmm);
    const LmmCapture cap = generate_lmm_capture(nets, lafan1_skeleton(), opt);
    write_lmm_capture(cap, a.out);
    for (const auto& take : cap.takes) {
      spdlog::info("  {}/{}.bvh: {} frames at {:g} Hz, travelled {:.1f} m (the controls ask {:.1f} m)", a.out,
                   take.clip.name, take.clip.num_frames, take.clip.fps, take.travelled_m, take.nominal_m);
    }
    return;
  }
  SynthOptions opt = config.synth;
  if (a.seed) opt.seed = *a.seed;
  if (a.minutes) opt.minutes = *a.minutes;
  opt.threads = config.threads;
  spdlog::info("synth-capture: {:.1f} minutes, seed {}", opt.minutes, opt.seed);
  const SynthCapture cap = generate_capture(opt);
  write_capture(cap, a.out);
  for (const auto& take : cap.takes) {
    spdlog::info("  {}/{}.bvh: {} frames at {:g} Hz", a.out, take.clip.name, take.clip.num_frames, take.clip.fps);
  }
}

}  // namespace trajaug
