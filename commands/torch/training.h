#pragma once
// The training stages shared by `trajaug phases` / `train mann` / `train lmm`
// and reproduce: read the database, train, write the outputs; no printing.
// Under a torchrun environment (WORLD_SIZE > 1; train/torch/distributed.h)
// every rank trains its shard and only rank 0 writes.

#include <cstdint>
#include <optional>
#include <vector>

#include "commands/commands.h"
#include "train/lmm_trainer.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"

namespace trajaug {

// Labels args.db's frames with phases and saves the database to args.out.
PhaseReport write_phases(const PhasesArgs& args, const Config& config);
// `seed`, when given, replaces the config's (reproduce trains once per seed).
MannTrainReport train_mann_files(const TrainArgs& args, const Config& config, std::optional<uint64_t> seed = {});
std::vector<LmmTrainReport> train_lmm_files(const TrainArgs& args, const Config& config,
                                            std::optional<uint64_t> seed = {});

}  // namespace trajaug
