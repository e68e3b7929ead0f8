#pragma once
// `reproduce`'s report: OUT/report.html beside table1.md with Table 1 (as
// table1.md has it, follow and verdict columns included), the figures
// (OUT/figures/*.png, linked relatively) and the player, which shows every
// controller on every test set: per test set one clip per dataset and
// controller (the first seed, the full budget), side by side in sync, rows
// the controllers and columns the datasets.

#include <string>

#include "eval/controller_run.h"
#include "eval/table1.h"
#include "eval/test_sets.h"

namespace trajaug {

// The player clip of one evaluation run, STEM.clip.js beside STEM.json
// (reproduce calls it for the first seed at the full budget). Never throws
// for a clip it cannot write: it logs a warning and the report lacks that
// clip.
void save_player_clip(const std::string& stem, const ControllerRecording& rec, const Skeleton& skeleton,
                      const TestSet& set, const Table1Run& run);

// The order of the report's player: test sets (groups), controllers (rows),
// datasets (columns), and the seed whose clips it shows.
struct ReportLayout {
  std::vector<std::string> test_sets, controllers, datasets;
  uint64_t seed = 0;
};

// Writes OUT/report.html (and OUT/player/) from OUT/table1.md, OUT/figures/
// and the clips OUT/eval/*.clip.js of `layout`'s seed (a clip whose
// STEM.json is gone belongs to a run that failed since: it is left out).
// Without three.js the page is written without its player and says why
// (warning logged); other faults throw Error.
void write_reproduce_report(const std::string& out_dir, const ReportLayout& layout);
// The same, laid out as `t`.
void write_reproduce_report(const std::string& out_dir, const Table1& t);
// The same, laid out as OUT/table1.json says (`trajaug view --report OUT`).
void write_reproduce_report(const std::string& out_dir);

}  // namespace trajaug
