// `trajaug augment`.

#include <iostream>

#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/config.h"
#include "commands/info.h"
#include "commands/stages.h"
#include "motion/database_export.h"
#include "motion/tadb_io.h"

namespace trajaug {

void run_augment(const AugmentArgs& a, const Config& config) {
  ensure_parent_dir(a.out);
  const MotionDatabase source = load_tadb(a.source);
  // Streamed: the output is written as segments finish (OUT, OUT.controls.csv
  // and OUT.cells.csv committed together), never held whole.
  const AugmentSummary summary = augment_file_with_config(source, config, a.out);
  std::cout << "source:\n" << describe_database(source);
  std::vector<std::string> names = {"source", "synthesized", "output"};
  std::vector<GaitDirectionHistogram> hs = {summary.source_cells, summary.synthesized_cells, summary.output_cells};
  if (!summary.plan.target.counts.empty()) {
    names.push_back("target");
    hs.push_back(summary.plan.target);
  }
  std::cout << "gait x direction of travel relative to facing (1 s ahead), before and after:\n"
            << gait_direction_table(names, hs);
  const int64_t original = config.augment.include_original ? source.num_frames : 0;
  spdlog::info("augment: wrote {} ({} synthesized + {} original frames, {:.1f}x the source; histograms in {}.cells.csv)",
               a.out, summary.synthesized_frames, original,
               static_cast<double>(summary.synthesized_frames + original) / source.num_frames, a.out);
  if (!a.bvh_dir.empty()) {
    const auto paths = export_database_bvh(load_tadb(a.out), a.bvh_dir);
    spdlog::info("augment: wrote {} BVH files to {}", paths.size(), a.bvh_dir);
  }
}

}  // namespace trajaug
