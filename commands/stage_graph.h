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
// (removed before the stage runs, written after it succeeded and every output
// exists), so an interrupted or failed stage reruns; a current stage is
// skipped without a child. Each child's stdout and stderr go to
// LOGS/NAME.log (plain lines, no tty redraw); the parent forwards every new
// line, prefixed by the stage's name, so the progress of every running stage
// shows. When a stage fails, the parent stops the others (SIGTERM), waits for
// them and throws an Error naming the stage, its exit status, its last error
// line and its log file.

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

class StageGraph {
 public:
  // Throws Error on a duplicate or unsafe name, an `after` that names no
  // added stage, or a stage without `make`.
  void add(StageSpec stage);
  const std::vector<StageSpec>& stages() const { return stages_; }
  StageGraphResult run(const StageGraphOptions& options) const;

 private:
  std::vector<StageSpec> stages_;
};

}  // namespace trajaug
