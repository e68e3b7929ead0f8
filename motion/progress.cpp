#include "motion/progress.h"

#include <atomic>
#include <cstdio>

#include <fmt/format.h>
#include <unistd.h>

namespace trajaug {

namespace {
std::atomic<bool> g_enabled{true};

std::string clock_text(double s) {
  if (!(s >= 0.0) || s > 1e7) return "--:--";
  const int t = static_cast<int>(s + 0.5);
  return t >= 3600 ? fmt::format("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60) : fmt::format("{:02}:{:02}", t / 60, t % 60);
}
}  // namespace

void Progress::set_enabled(bool enabled) { g_enabled = enabled; }

Progress::Progress(std::string stage, int64_t total, std::string unit, double log_interval_s)
    : stage_(std::move(stage)),
      unit_(std::move(unit)),
      total_(total),
      interval_s_(log_interval_s),
      tty_(::isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

Progress::~Progress() {
  if (!finished_ && drawn_ && tty_ && g_enabled) std::fputc('\n', stderr);
}

void Progress::add(int64_t n) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ += n;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (since >= (tty_ ? 0.2 : interval_s_)) {
    last_ = now;
    report(false);
  }
}

void Progress::set_detail(std::string detail) {
  std::lock_guard<std::mutex> lock(mutex_);
  detail_ = std::move(detail);
}

void Progress::set_done(int64_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ = first_ = done;
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_) return;
  finished_ = true;
  report(true);
}

void Progress::report(bool final_line) {
  if (!g_enabled) return;
  drawn_ = true;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0.0 ? (done_ - first_) / elapsed : 0.0;
  const double eta = rate > 0.0 ? (total_ - done_) / rate : -1.0;
  const double pct = total_ > 0 ? 100.0 * done_ / total_ : 100.0;
  const std::string line = fmt::format("{}: {}/{} {} ({:.0f}%), {:.1f} {}/s, {} {}", stage_, done_, total_, unit_, pct,
                                       rate, unit_, final_line ? "took" : "ETA",
                                       clock_text(final_line ? elapsed : eta));
  const std::string full = detail_.empty() ? line : line + ", " + detail_;
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s%s", full.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "[progress] %s\n", full.c_str());
  }
  std::fflush(stderr);
}

}  // namespace trajaug
