#pragma once
// Progress of long work: stage, count, rate and ETA. On a terminal (stderr is a
// tty) one line is redrawn in place; otherwise a plain log line is written at
// most every `log_interval_s` seconds and at the end, so CI logs stay readable.
// Thread-safe: workers call add() concurrently.

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace trajaug {

class Progress {
 public:
  Progress(std::string stage, int64_t total, std::string unit, double log_interval_s = 10.0);
  ~Progress();  // abandoned (an error): ends a drawn tty line, reports nothing
  void add(int64_t n = 1);
  // Text shown after the count (e.g. the current loss terms).
  void set_detail(std::string detail);
  // Starts the count at `done` (a resumed run); the rate counts from here.
  void set_done(int64_t done);
  void finish();
  // Process-wide switch (tests and --log-level off silence it).
  static void set_enabled(bool enabled);

 private:
  void report(bool final_line);

  std::string stage_, unit_, detail_;
  int64_t total_, done_ = 0, first_ = 0;
  double interval_s_;
  bool tty_, finished_ = false, drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
  std::mutex mutex_;
};

}  // namespace trajaug
