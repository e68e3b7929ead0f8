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
  const AugmentResult result = augment_with_config(source, config);
  save_augmented(a.out, result.database, result.controls);  // both files or neither
  std::cout << "source:\n" << describe_database(source) << "augmented:\n" << describe_database(result.database);
  spdlog::info("augment: wrote {} ({} synthesized + {} original frames, {:.1f}x the source)", a.out,
               result.synthesized_frames, config.augment.include_original ? source.num_frames : 0,
               static_cast<double>(result.database.num_frames) / source.num_frames);
  if (!a.bvh_dir.empty()) {
    const auto paths = export_database_bvh(result.database, a.bvh_dir);
    spdlog::info("augment: wrote {} BVH files to {}", paths.size(), a.bvh_dir);
  }
}

}  // namespace trajaug
