#pragma once
// A stage graph (commands/stage_graph.h) as a plan for another scheduler:
// every stage with the stages whose outputs it reads (`after`), its outputs,
// its thread budget, a time limit and the command that runs it alone
// (`trajaug reproduce ... --stage ID`). Running every command once its
// `after` stages are done (the plan's order is one such order) makes the same
// bytes as one `trajaug reproduce` (tests/cli: the plan path and the Slurm
// path against the single run). docs/DISTRIBUTED.md explains the use.
//
//  - stage_plan_json(): what `reproduce --plan` prints (format
//    "trajaug-plan", version 1; fixed key order, one stage per line).
//  - write_slurm_submit(): what `reproduce --slurm DIR` writes: DIR/submit.sh
//    (one `sbatch` per stage, --dependency=afterok on the jobs of its `after`
//    stages, --kill-on-invalid-dep=yes, --cpus-per-task from the thread
//    budget, --time, --mem, a job name, a log per stage in DIR/logs), the
//    stage scripts DIR/stages/ID.sh it submits, and DIR/plan.json. submit.sh
//    records the job ids in DIR/jobs.txt (stage id and job id per line).
//
// LibTorch-free: the plan is data; commands/torch/reproduce.cpp makes it.

#include <string>
#include <vector>

namespace trajaug {

struct PlannedStage {
  std::string id;                    // a file name: [A-Za-z0-9_.-]
  std::string key;                   // its cache key; empty: it has none (always runs)
  std::vector<std::string> after;    // ids of stages before it in the plan
  std::vector<std::string> outputs;  // absolute paths
  int threads = 1;                   // cores it uses (its thread budget), >= 1
  int time_min = 60;                 // a time limit for a scheduler, minutes, >= 1
  std::string cwd;                   // empty: argv runs from any directory
  std::vector<std::string> argv;     // argv[0]: the absolute path of the binary
  // The shell command line: `cd CWD && ARGV...` (every word quoted).
  std::string command() const;
};

struct StagePlan {
  std::string out;                   // the output folder, absolute
  std::vector<PlannedStage> stages;  // a topological order
  // Throws Error on an unsafe or duplicate id, an `after` that names no
  // earlier stage, a budget or time below 1, an empty or relative argv[0].
  void validate() const;
};

struct SlurmOptions {
  int mem_mb = 8192;        // --mem of every stage
  std::string sbatch_args;  // extra sbatch words for every stage, verbatim (e.g. "--partition=cpu --account=lab")
};

// The plan as JSON text (ends with a newline). Validates it first.
std::string stage_plan_json(const StagePlan& plan);

// Writes DIR/submit.sh (executable), DIR/stages/ID.sh, DIR/plan.json and
// makes DIR/logs; every file atomically. Throws Error on an invalid plan, a
// mem_mb below 1 or sbatch_args with a newline or a quote.
void write_slurm_submit(const StagePlan& plan, const std::string& dir, const SlurmOptions& options);

// `s` as one POSIX shell word: unchanged when it is only [A-Za-z0-9_./:=,+@%-]
// (and not empty), else in single quotes.
std::string shell_quote(const std::string& s);

}  // namespace trajaug
