// `trajaug export`.

#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/stages.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/holden_io.h"
#include "motion/skeleton_profile.h"
#include "motion/tadb_io.h"

namespace trajaug {

void run_export(const ExportArgs& a, const Config&) {
  if (a.bvh_dir.empty() && a.holden.empty()) fail("export: give --bvh DIR or --holden FILE");
  const MotionDatabase db = load_tadb(a.db);
  if (!a.holden.empty()) {
    ensure_parent_dir(a.holden);
    save_holden_database(a.holden, db);
    spdlog::info("export: wrote {}", a.holden);
    return;
  }
  // Lengths go out in the unit of the profile the database was imported with.
  float units_to_m = 0.01f;
  try {
    units_to_m = SkeletonProfile::load(db.profile).units_to_m;
  } catch (const Error&) {
    spdlog::warn("export: profile '{}' is not available; writing centimetres", db.profile);
  }
  const auto paths = export_database_bvh(db, a.bvh_dir, units_to_m);
  spdlog::info("export: wrote {} BVH files to {}", paths.size(), a.bvh_dir);
}

}  // namespace trajaug
