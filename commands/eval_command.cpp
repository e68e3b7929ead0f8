// `trajaug eval`: one controller, one test set.

#include <iostream>

#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/config.h"
#include "commands/stages.h"
#include "eval/controller_run.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/tadb_io.h"

namespace trajaug {

void run_eval(const EvalArgs& a, const Config& config) {
  const bool mm = a.controller == "mm";
  const std::string skel_path = a.db.empty() && mm ? a.model : a.db;
  if (skel_path.empty()) fail("eval --controller {}: give --db DB.tadb (the skeleton and start pose)", a.controller);
  const MotionDatabase db = load_tadb(skel_path);
  const MotionMatchingOptions& mmo = config.motion_matching;
  const TestSet set = choose_test_set(config, a.test_set, a.recorded, db.fps, a.test_set_fps);
  const MotionDatabase search_db = mm && a.model != skel_path ? load_tadb(a.model) : MotionDatabase{};
  const MotionDatabase& data_db = mm && a.model != skel_path ? search_db : db;
  EvalController ctl(a.controller, a.model, db, data_db, mmo, config.mann_controller);
  const Pose start = evaluation_start_pose(db);
  const ControllerRecording rec = run_controller(ctl.get(), db.skeleton, start, set);
  const ControllerScore score = score_run(rec, db.skeleton, set, follow_reference(set, mmo.simulation, start, data_db));
  const FollowScore& fo = score.follow;
  std::cout << fmt::format("{} on '{}': {} frames, travelled {:.1f} m of {:.1f} m nominal\n", a.controller, set.name,
                           score.frames, score.travelled_m, fo.nominal_m);
  std::cout << fmt::format("  follows the stick: {} (root to the simulation: mean {:.2f} m, p95 {:.2f} m{}{})\n",
                           fo.follows ? "yes" : "NO", fo.mean_deviation_m, fo.p95_deviation_m,
                           fo.strafe_frames > 0 ? fmt::format("; facing while strafing: mean {:.1f} deg, p95 {:.1f} deg",
                                                              fo.mean_facing_deviation_deg, fo.p95_facing_deviation_deg)
                                                : std::string(),
                           fo.follows ? "" : "; " + fo.verdict);
  if (!fo.follows) std::cout << "  its FS and R below are not comparable with a controller that follows\n";
  std::cout << fmt::format("  foot skating (Eq. 5): {:.5f} m/frame at 30 Hz ({:.4f} m/s)\n",
                           score.foot_skating.metres_per_frame_30hz, score.foot_skating.metres_per_second);
  std::cout << fmt::format("  responsiveness (Eq. 6): {:.3f} s over {} of {} turns ({} not completed)\n",
                           score.responsiveness.mean_delay_s, score.responsiveness.completed, score.responsiveness.turns,
                           score.responsiveness.not_completed);
  if (!a.json_path.empty()) {
    ensure_parent_dir(a.json_path);
    const std::string j = score_json(score) + "\n";
    write_file_atomic(a.json_path, j);
  }
  if (!a.path_csv.empty()) {
    ensure_parent_dir(a.path_csv);
    const std::string text = root_path_csv(rec);
    write_file_atomic(a.path_csv, text);
  }
  if (!a.bvh_dir.empty()) {
    const auto paths = export_database_bvh(recording_database(rec, db, a.controller + "_" + set.name), a.bvh_dir);
    spdlog::info("eval: wrote {}", paths.front());
  }
}

}  // namespace trajaug
