#pragma once
// The paper's Table 1 (`trajaug reproduce`): rows are the training datasets
// (Original, Manual, TrajAug), columns foot skating and responsiveness per test
// set for each controller, plus the coverage std of each dataset. Each cell
// holds one score per training seed; the report gives mean ± std over seeds
// (the paper reports single runs), and the turns a controller never completed
// in a table of their own.

#include <string>
#include <vector>

#include "eval/controller_run.h"

namespace trajaug {

struct Table1Run {
  std::string dataset, controller, test_set;
  uint64_t seed = 0;
  double budget = 1.0;    // the fraction of the training budget (the learning curve; 1: the table's)
  bool ok = false;
  ControllerScore score;  // when ok
  std::string error;      // when not: why the run has no score (e.g. the controller diverged)
};

struct Table1Dataset {
  std::string name;
  int frames = 0;
  double coverage_std = 0.0, coverage_std_max_normalised = 0.0;
  double foot_skating_m_per_frame_30hz = 0.0;  // of the dataset itself (Eq. 5 over its ranges)
};

// One training stage of the chain: what it trained and how far.
struct Table1Training {
  std::string dataset;    // row title
  std::string network;    // phases, mann, decompressor, stepper, projector
  uint64_t seed = 0;      // the training seed (phases: the `phases:` seed, one per dataset)
  double budget = 1.0;    // fraction of the budget
  int64_t iterations = 0; // batches in all
  double epochs = 0.0;    // iterations in passes over the dataset's items
  double first_loss = 0.0, final_loss = 0.0;  // first and last loss-log rows
  // Where it trained: CPU, OpenBLAS kernels, oneDNN instruction set
  // (compute_kernels_summary); training bytes depend on them. Empty for a
  // record written before 0.3.4.
  std::string kernels;
};

struct Table1 {
  std::string preset;                    // the config file
  std::string config_hash;               // 16 hex digits
  std::string version;                   // trajaug version
  std::vector<uint64_t> seeds;
  std::vector<std::string> datasets, controllers, test_sets;  // row and column order
  std::vector<Table1Dataset> dataset_info;                    // in `datasets` order
  std::vector<Table1Run> runs;            // every budget fraction's
  std::vector<double> budget_fractions = {1.0};
  std::vector<Table1Training> training;
  double wall_s = 0.0;
  std::vector<std::string> notes;  // one line each, printed under the table

  // Runs of one cell at one budget fraction (1: the table's), in seed order
  // (motion matching has no training seed: its one run carries the first
  // seed and budget 1).
  std::vector<const Table1Run*> cell(const std::string& dataset, const std::string& controller,
                                     const std::string& test_set, double budget = 1.0) const;
  // True when every cell has at least one run, every run has a score with a
  // completed turn, and every number is finite.
  bool complete() const;
};

// Display name of a controller id: mann -> "Phase-based (MANN)", lmm ->
// "Learned motion matching", mm -> "Motion matching".
std::string controller_title(const std::string& controller);

std::string table1_markdown(const Table1& t);
// Long format, one row per (dataset, controller, test set): the means and stds
// over seeds, the seed count, turns and not-completed turns (mean over seeds).
std::string table1_csv(const Table1& t);
// Everything, per seed included.
std::string table1_json(const Table1& t);
// Writes DIR/table1.md, DIR/table1.csv and DIR/table1.json, each atomically.
void write_table1(const std::string& dir, const Table1& t);

}  // namespace trajaug
