// `trajaug import`.

#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/config.h"
#include "commands/stages.h"
#include "motion/synth/synth_capture.h"
#include "motion/bvh.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/holden_io.h"
#include "motion/skeleton_profile.h"

namespace trajaug {

namespace {

// Holden's database.bin has no bone names: 'Simulation' first, then the
// joints of `names_from` (a BVH), or LaFAN1's for the lafan1 profile.
std::vector<std::string> holden_bone_names(const std::string& names_from, const SkeletonProfile& profile) {
  std::vector<std::string> names = {"Simulation"};
  if (!names_from.empty()) {
    for (const BvhJoint& j : read_bvh(names_from).joints) names.push_back(j.name);
  } else if (profile.name == "lafan1") {
    for (const std::string& n : lafan1_skeleton().names) names.push_back(n);
  } else {
    fail("import --holden: give --names-from FILE.bvh to name the bones of profile '{}'", profile.name);
  }
  return names;
}

}  // namespace

void run_import(const ImportArgs& a, const Config& config) {
  ImportOptions opt = config.import;
  if (a.mirror) opt.mirror = *a.mirror;
  if (a.fps) opt.fps = *a.fps;
  if (!a.labels.empty()) opt.label_file = a.labels;
  opt.threads = config.threads;
  ensure_parent_dir(a.out);
  const SkeletonProfile profile = SkeletonProfile::load(a.profile);
  MotionDatabase db;
  if (a.holden) {
    if (a.paths.size() != 1) fail("import --holden: expected one database.bin, found {} paths", a.paths.size());
    db = load_holden_database(a.paths[0], holden_bone_names(a.names_from, profile), &profile, opt.fps);
  } else {
    db = import_bvh(a.paths, profile, opt);
  }
  // The motion-matching normalisation travels with the database.
  save_with_normalisation(a.out, db, config, "import");
  spdlog::info("import: wrote {} ({} frames, {} ranges)", a.out, db.num_frames, db.ranges.size());
}

}  // namespace trajaug
