#pragma once
// The stages of `trajaug reproduce` as a graph (commands/reproduce.h): each
// stage names the stages whose outputs it reads, and run() starts every stage
// as soon as those are done, up to `jobs` at a time.
//
// Each stage that is not current runs in a child process (fork): LibTorch's
// random generator and thread count are process-wide, so two trainings in one
// process would draw from one generator in an order that depends on timing. A
// child runs exactly the code the single-process chain ran, with the stage's
// own seed and threads, so the bytes of every output are the same for any
// `jobs` (tested on the tiny chain). The parent only schedules: it never uses
// LibTorch or a thread pool while children may still be forked.
//
// Order: of the stages ready to start, the one with the longest estimated
// path to the end of the graph (its cost plus the longest such path of the
// stages after it) starts first, so a long chain (the PAE then MANN of the
// largest dataset) does not end the run alone on one core.
//
// Cache: OUT/cache/NAME.key holds the key the stage's outputs were made with
// (removed by the child before the stage runs, written by it after the stage
// succeeded and every output exists), so an interrupted or failed stage
// reruns; a current stage is skipped without a child. Each child's stdout and stderr go to
// LOGS/NAME.log (plain lines, no tty redraw); the parent forwards every new
// line, prefixed by the stage's name, so the progress of every running stage
// shows. When a stage fails, the parent stops the others (SIGTERM), waits for
// them and throws an Error naming the stage, its exit status, its last error
// line and its log file.
//
// Several writers (`reproduce --stage ID` on the nodes of a cluster, a
// second `reproduce` in the same OUT): every stage runs holding
// OUT/cache/NAME.lock (flock, exclusive; released by the kernel when the
// process ends, however it ends), and looks at its key again once it holds
// it, so a stage another process finished while this one waited is skipped.
// The key is removed and rewritten (atomically, write_file_atomic) only under
// the lock, by the process that ran the stage. The lock files are never
// removed (removing one would let two processes lock two different files).
// On a shared filesystem flock must reach every client: NFS v4 and Lustre
// with -o flock do; a local /tmp on each node does not make a shared cache.

#include <functional>
#include <string>
#include <vector>

namespace trajaug {

struct StageSpec {
  std::string name;                  // a file name: [A-Za-z0-9_.-]
  std::string key;                   // changes whenever the outputs would
  std::vector<std::string> outputs;  // files the stage must leave behind
  std::vector<std::string> after;    // stages (added before) whose outputs this one reads
  std::function<void()> make;        // writes the outputs; throws on failure
  // An estimate of the stage's seconds (only its order with the others'
  // matters), asked when the stage or one before it is ready; empty or
  // throwing: 1. The order of the stages never changes their bytes.
  std::function<double()> cost;
};

struct StageGraphOptions {
  int jobs = 1;           // stages running at once (>= 1)
  std::string cache_dir;  // NAME.key files
  std::string log_dir;    // NAME.log files
  double poll_s = 0.1;    // how often the parent looks at its children
};

struct StageGraphResult {
  std::vector<std::string> ran, current;  // stage names, in completion order
  double seconds = 0.0;
};

// An exclusive flock on CACHE/NAME.lock, held while the object lives (the
// file is created when absent, never removed). Blocks until it is this
// process's; `waited()` says whether another held it first. Not inherited
// across exec. Throws Error when the file cannot be opened or locked.
class StageLock {
 public:
  StageLock(const std::string& cache_dir, const std::string& name);
  ~StageLock();
  StageLock(const StageLock&) = delete;
  StageLock& operator=(const StageLock&) = delete;
  bool waited() const { return waited_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  bool waited_ = false;
};

struct StageRunOneResult {
  bool ran = false;     // false: it was current (before or after the lock)
  bool waited = false;  // another process held its lock first
  double seconds = 0.0;
};

class StageGraph {
 public:
  // Throws Error on a duplicate or unsafe name, an `after` that names no
  // added stage, or a stage without `make`.
  void add(StageSpec stage);
  const std::vector<StageSpec>& stages() const { return stages_; }
  StageGraphResult run(const StageGraphOptions& options) const;

  // The stage named `name`; Error listing the stages when there is none.
  const StageSpec& stage(const std::string& name) const;
  // Empty when the stage is current in `cache_dir` (its key file holds its
  // key and every output exists), else why not, in words.
  std::string why_not_current(const std::string& name, const std::string& cache_dir) const;
  // Throws Error when one of `names` is not current, naming it, why, and
  // that `what` reads its outputs.
  void require_current(const std::vector<std::string>& names, const std::string& cache_dir,
                       const std::string& what) const;
  // Runs exactly one stage, in this process, against the cache: refuses
  // (Error) when a stage in its `after` is not current; skips it when it is
  // current; else takes its lock, looks again (another process may have
  // finished it meanwhile), removes its key, runs `make`, checks every
  // output exists and writes the key. Its lines go to this process's log
  // (no OUT/logs file: under Slurm, sbatch --output is its log). Throws
  // Error naming the stage when `make` throws or an output is missing; the
  // key is then absent, so it reruns.
  StageRunOneResult run_one(const std::string& name, const StageGraphOptions& options) const;

 private:
  std::vector<StageSpec> stages_;
};

}  // namespace trajaug
