// `trajaug controls`.

#include <spdlog/spdlog.h>

#include "control/control_generator.h"
#include "commands/commands.h"
#include "commands/config.h"
#include "commands/stages.h"
#include "eval/test_sets.h"

namespace trajaug {

void run_controls(const ControlsArgs& a, const Config& config) {
  ensure_parent_dir(a.out);
  if (!a.test_set.empty()) {
    const TestSet set = choose_test_set(config, a.test_set, a.recorded, 60.0f);
    write_controls_csv(a.out, set.controls);
    const bool csv = a.out.size() > 4 && a.out.compare(a.out.size() - 4, 4, ".csv") == 0;
    const std::string stem = csv ? a.out.substr(0, a.out.size() - 4) : a.out;
    write_test_turns_csv(stem + ".turns.csv", set);
    spdlog::info("controls: wrote test set '{}' to {} ({} frames, {} marked turns in {}.turns.csv)", set.name, a.out,
                 set.controls.num_frames(), set.turns.size(), stem);
    return;
  }
  const GeneratedControls gen = generate_controls_detailed(config.controls);
  write_controls_csv(a.out, gen.trajectory);
  if (!a.plot_data.empty()) write_control_plot_files(a.plot_data, gen, config.controls.segments);
  spdlog::info("controls: wrote {} ({} frames, {} windows)", a.out, gen.trajectory.num_frames(),
               gen.trajectory.window_starts.size());
}

}  // namespace trajaug
