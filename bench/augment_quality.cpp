// What augmentation makes of a source under given settings: for each config
// file (its augment:, controls: and motion_matching: sections, as `augment`
// reads them), the synthesized frames' foot skating (Eq. 5) against the
// source's and how well their root follows the controls that drove it
// (augment/control_adherence.h: speed and direction error per moving gait).
// docs/AUGMENTATION.md ("Skating against following") was measured with it.
//
//   build/bin/augment_quality [--source DB.tadb] CONFIG.yaml...
//
// Without --source the source is the quick preset's: the embedded procedural
// capture, 8 minutes, seed 1, mirrored at 60 Hz. Configs usually set
// augment: {size_multiplier: 1, include_original: false}, so only synthesized
// frames are scored.

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "augment/control_adherence.h"
#include "augment/synthesis.h"
#include "eval/foot_skating.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"
#include "motion/tadb_io.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

MotionDatabase quick_source() {
  SynthOptions so;  // the defaults are configs/quick.yaml's synth section: 8 minutes, seed 1
  ImportOptions io;
  io.mirror = true;
  io.threads = 2;
  return capture_database(generate_capture(so), io);
}

int run(int argc, char** argv) {
  std::string source;
  std::vector<std::string> configs;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--source") == 0 && i + 1 < argc) {
      source = argv[++i];
    } else {
      configs.push_back(argv[i]);
    }
  }
  if (configs.empty()) {
    std::fprintf(stderr, "usage: augment_quality [--source DB.tadb] CONFIG.yaml...\n");
    return 2;
  }
  const MotionDatabase src = source.empty() ? quick_source() : load_tadb(source);
  const double fs_src = foot_skating(src).metres_per_frame_30hz;
  std::printf("source %s: %d frames, foot skating %.5f m/frame at 30 Hz\n",
              source.empty() ? "procedural (quick)" : source.c_str(), src.num_frames, fs_src);
  std::printf("%-32s %9s %6s %11s %9s %11s %9s\n", "config", "FS", "x src", "walk speed", "walk dir", "run speed",
              "run dir");
  for (const std::string& path : configs) {
    AugmentOptions o = augment_options_from_config(YamlMap::load_file(path));
    o.threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));  // the bytes do not depend on it
    const AugmentResult r = augment_database(src, o);
    const double fs = foot_skating(r.database).metres_per_frame_30hz;
    const ControlAdherence a =
        control_adherence(r.database, concatenated_controls(r.controls, src.fps), o.motion_matching.simulation);
    std::printf("%-32s %9.5f %5.2fx %11.3f %8.1f° %11.3f %8.1f°\n", path.c_str(), fs, fs / fs_src,
                a.gait[1].mean_speed_error, a.gait[1].mean_direction_error_deg, a.gait[2].mean_speed_error,
                a.gait[2].mean_direction_error_deg);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace
}  // namespace trajaug

int main(int argc, char** argv) {
  try {
    return trajaug::run(argc, argv);
  } catch (const trajaug::Error& e) {
    std::fprintf(stderr, "augment_quality: %s\n", e.what());
    return 1;
  }
}
