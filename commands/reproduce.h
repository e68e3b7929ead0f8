#pragma once
// `trajaug reproduce`: the paper's experiment in one command (DESIGN.md, paper
// §5). From one source capture it builds the three training datasets
//   Original  the source database;
//   Manual    motion matching steered by recorded human control (the first two
//             thirds of Holden's two recordings, optionally mirrored, plus any
//             gamepad CSV logs), with the source appended — the paper's
//             user-recorded dataset;
//   TrajAug   the augment preset (balanced + forward-biased parts + the source);
// labels their phases (DeepPhase), trains MANN and the LMM networks on each
// (once per seed), steers every controller with the test sets, and writes
// Table 1 (table1.md / .csv / .json), the coverage of each dataset and the
// figures. Each stage calls the function its own subcommand calls
// (commands/stages.h, commands/torch/training.h).
//
// Stages: the chain is a graph (commands/stage_graph.h). Every stage starts as
// soon as the stages whose outputs it reads are done, up to `--jobs` at once
// (default one per core), each in its own process with its thread budget
// (`--threads` for the data stages; LibTorch's `train_threads` for training):
//   original -> manual, trajaug -> phases_D -> mann_D_seedS
//                                -> lmm_D_seedS_p25 -> lmm_D_seedS_p50 -> lmm_D_seedS
// (the lmm_*_pF stages are the learning curve's, reproduce.budget_fractions;
// MANN writes its snapshots while it trains). Outputs are the same bytes for
// any --jobs. Each stage logs to OUT/logs/STAGE.log; the terminal gets every
// running stage's lines under its name. When a stage fails the others are
// stopped and the error names it and its log. Evaluation follows, on a pool of
// --threads workers (one job per dataset, controller, seed and budget).
//
// Budgets: MANN and the PAE train the same number of epochs on every dataset
// (`epochs:`, fractions allowed), the LMM networks the same iterations; each
// training stage writes a record (iterations, epochs, first and final loss)
// that table1.json and table1.md list.
//
// Caching: every data and training stage has a key, the FNV-1a 64 hash of the
// trajaug version, its config sections (as YAML text), its seed and the keys of
// its inputs (external inputs — BVH files, recordings, gamepad logs — by the
// hash of their bytes). A stage whose key file (OUT/cache/STAGE.key) matches
// and whose outputs exist is skipped; any other is redone from scratch, and so
// is everything downstream of it, because its key changes with its inputs'.
// Stages are deterministic (same key, same bytes), so a chained key stands for
// the content of its outputs. Evaluation always reruns (a minute for one
// seed of quick, a few for three).
//
// Units of work (docs/DISTRIBUTED.md): `--plan` prints the stage graph as
// JSON (commands/stage_plan.h: each stage's id, key, after, outputs, thread
// budget, time limit and the command that runs it alone), ending with the
// stage `table` (test sets, evaluation, the table, the figures: what follows
// the graph in the single run), after every other stage. `--stage ID` runs
// that one stage in this process against OUT/cache (StageGraph::run_one): it
// refuses while a stage it reads is not current, skips a current one, and
// holds OUT/cache/ID.lock while it runs, so any number of processes on any
// machines sharing OUT may run stages at once. `--stage table` refuses until
// every stage is current; it has no key (it always reruns, as the single
// run's evaluation does). Running every plan command in the plan's order
// writes the same bytes as the single run (table1.json's wall_s aside).
// `--slurm DIR` writes DIR/submit.sh: one sbatch per stage with
// --dependency=afterok on the stages it reads. The single run takes the same
// locks (each stage's child, and `table` around the evaluation).
//
// The `reproduce:` section's settings (ReproduceSettings) are LibTorch-free, in
// eval/reproduce.h; run_reproduce() exists only in builds with LibTorch.

#include <optional>

#include "commands/commands.h"
#include "eval/table1.h"

namespace trajaug {

// Runs (or resumes from the cache) the whole chain with `config` (which must
// come from a file: its hash goes into the table); writes the table and
// returns it. Throws Error when a stage fails (a controller that diverges on a
// test set is not a failure: its cell says so). With --plan, --slurm or a
// --stage other than `table`: nothing evaluated, std::nullopt.
std::optional<Table1> run_reproduce(const ReproduceArgs& args, const Config& config);

}  // namespace trajaug
