// `trajaug phases`, `train mann`, `train lmm` (builds with LibTorch).

#include "commands/torch/training.h"

#include <iostream>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands/blas_kernels.h"
#include "commands/config.h"
#include "commands/info.h"
#include "commands/stages.h"
#include "motion/progress.h"
#include "motion/tadb_io.h"
#include "train/torch/distributed.h"

namespace trajaug {

namespace {

// Joins the data-parallel group of the torchrun environment (a no-op in one
// process) before the data is read, so a wrong rendezvous fails first; the
// ranks other than 0 draw no progress and print no results.
ProcessGroup& join_group() {
  ProcessGroup& group = process_group();
  if (!group.is_root()) Progress::set_enabled(false);
  if (group.is_root()) {
    if (const auto w = blas_kernel_warning()) spdlog::warn("{}", *w);
  }
  return group;
}

}  // namespace

PhaseReport write_phases(const PhasesArgs& a, const Config& config) {
  PhaseOptions po = config.phases;
  po.threads = config.train_threads;
  const bool root = process_group().is_root();  // only rank 0 writes
  if (root) ensure_parent_dir(a.out);
  MotionDatabase db = load_tadb(a.db);
  const PhaseReport r = label_phases(db, po, a.work.empty() ? a.out + ".pae" : a.work, a.resume);
  if (root) save_tadb(a.out, db);
  return r;
}

MannTrainReport train_mann_files(const TrainArgs& a, const Config& config, std::optional<uint64_t> seed) {
  MannTrainOptions mo = config.mann;
  if (seed) mo.seed = *seed;
  mo.threads = config.train_threads;
  return train_mann(load_tadb(a.db), mo, a.out, a.resume);
}

std::vector<LmmTrainReport> train_lmm_files(const TrainArgs& a, const Config& config, std::optional<uint64_t> seed) {
  LmmTrainOptions lo = config.lmm;
  if (seed) lo.seed = *seed;
  lo.threads = config.train_threads;
  std::vector<LmmNetwork> only;
  for (const std::string& n : a.only) only.push_back(parse_lmm_network(n, "--only"));
  return train_lmm(load_tadb(a.db), lo, a.out, only, a.resume);
}

void run_phases(const PhasesArgs& a, const Config& config) {
  const bool root = join_group().is_root();
  const PhaseReport r = write_phases(a, config);
  if (!root) return;
  const MotionDatabase db = load_tadb(a.out);
  std::cout << describe_database(db);
  spdlog::info("phases: wrote {} ({} frames, {} channels; loss {:.4g} -> {:.4g})", a.out, db.num_frames,
               db.phases.channels, r.first_loss, r.final_loss);
}

void run_train_mann(const TrainArgs& a, const Config& config) {
  const bool root = join_group().is_root();
  const MannTrainReport r = train_mann_files(a, config);
  if (!root) return;
  std::cout << fmt::format("mann: {} pairs, {} iterations, {:.2f} ms/it, loss {:.4g} -> {:.4g}\n", r.pairs,
                           r.iterations, r.ms_per_iteration, r.first_loss, r.final_loss);
}

void run_train_lmm(const TrainArgs& a, const Config& config) {
  const bool root = join_group().is_root();
  const auto reports = train_lmm_files(a, config);
  if (!root) return;
  std::cout << fmt::format("{:<14} {:>10} {:>10} {:>12} {:>12}\n", "network", "iterations", "ms/it", "first loss",
                           "final loss");
  for (const LmmTrainReport& r : reports) {
    std::cout << fmt::format("{:<14} {:>10} {:>10.2f} {:>12.4g} {:>12.4g}\n", lmm_network_name(r.network),
                             r.iterations, r.ms_per_iteration, r.first_loss, r.final_loss);
  }
}

}  // namespace trajaug
