#include "commands/stage_graph.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <thread>

#include <cerrno>
#include <cstring>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

bool safe_name(const std::string& n) {
  if (n.empty() || n.size() > 200 || n == "." || n == "..") return false;
  return std::all_of(n.begin(), n.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.';
  });
}

// The exit status of a child that found its stage current once it held the
// stage's lock (another process finished it meanwhile).
constexpr int kChildFoundCurrent = 10;

std::string key_path(const std::string& cache_dir, const std::string& name) { return cache_dir + "/" + name + ".key"; }

std::string missing_output(const StageSpec& s) {
  for (const std::string& p : s.outputs) {
    if (!fs::exists(p)) return p;
  }
  return {};
}

// Empty when the stage is current, else why not.
std::string why_stale(const std::string& key_file, const StageSpec& s) {
  if (!fs::exists(key_file)) return fmt::format("{} is absent (the stage never finished here)", key_file);
  std::string text = read_text_file(key_file, 4096);
  if (text != s.key + "\n") {
    while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
    return fmt::format("{} holds key {}, but the config and inputs give {}", key_file, shorten(text), s.key);
  }
  const std::string missing = missing_output(s);
  if (!missing.empty()) return fmt::format("its output {} is missing", missing);
  return {};
}

bool fresh(const std::string& key_file, const StageSpec& s) { return why_stale(key_file, s).empty(); }

// Holding the stage's lock: skips the stage when it became current meanwhile
// (returns false), else removes its key, runs it, checks its outputs and
// writes its key (returns true). Throws when the stage fails.
bool run_locked(const StageSpec& s, const std::string& cache_dir, bool* waited) {
  const StageLock lock(cache_dir, s.name);
  if (waited) *waited = lock.waited();
  const std::string key_file = key_path(cache_dir, s.name);
  if (fresh(key_file, s)) {
    spdlog::info("reproduce: {} is current (another process finished it while this one waited for {})", s.name,
                 lock.path());
    return false;
  }
  fs::remove(key_file);
  s.make();
  const std::string missing = missing_output(s);
  if (!missing.empty()) fail("stage {} did not write {}", s.name, missing);
  const std::string text = s.key + "\n";
  write_file_atomic(key_file, text);
  return true;
}

// The child: the stage's output goes to its log, its exit status says whether
// it succeeded (0), found the stage current under the lock
// (kChildFoundCurrent) or failed. Never returns.
[[noreturn]] void run_child(const StageSpec& s, const std::string& log, const std::string& cache_dir) {
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) _exit(3);
  ::dup2(fd, STDOUT_FILENO);
  ::dup2(fd, STDERR_FILENO);
  ::close(fd);
  // Plain lines into the file (the parent's logger may colour for a tty).
  const auto level = spdlog::get_level();
  auto logger = std::make_shared<spdlog::logger>("trajaug", std::make_shared<spdlog::sinks::stderr_sink_mt>());
  logger->set_pattern("%^[%l]%$ %v");
  logger->set_level(level);
  spdlog::set_default_logger(logger);
  int rc = 0;
  try {
    rc = run_locked(s, cache_dir, nullptr) ? 0 : kChildFoundCurrent;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    rc = 1;
  } catch (...) {
    spdlog::error("stage {}: unknown exception", s.name);
    rc = 1;
  }
  spdlog::default_logger()->flush();
  std::fflush(nullptr);
  _exit(rc);  // no atexit handlers or static destructors: they are the parent's
}

struct Running {
  pid_t pid = 0;
  size_t stage = 0;
  std::string log;
  std::streamoff forwarded = 0;
  std::string partial;  // an incomplete last line
  Clock::time_point start;
};

// Prints the lines the child wrote since the last call, prefixed by its name.
void forward(Running& r, const std::string& name) {
  std::ifstream in(r.log, std::ios::binary);
  if (!in) return;
  in.seekg(r.forwarded);
  std::string chunk((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (chunk.empty()) return;
  r.forwarded += static_cast<std::streamoff>(chunk.size());
  r.partial += chunk;
  size_t begin = 0;
  for (size_t nl; (nl = r.partial.find('\n', begin)) != std::string::npos; begin = nl + 1) {
    std::fprintf(stderr, "[%s] %s\n", name.c_str(), r.partial.substr(begin, nl - begin).c_str());
  }
  r.partial.erase(0, begin);
  std::fflush(stderr);
}

// The last "[error]" line of a log (else its last line), for the message.
std::string last_error(const std::string& log) {
  std::ifstream in(log);
  std::string line, last, error;
  while (std::getline(in, line)) {
    if (!line.empty()) last = line;
    if (line.rfind("[error] ", 0) == 0) error = line.substr(8);
  }
  return error.empty() ? last : error;
}

std::string exit_text(int status) {
  if (WIFEXITED(status)) return fmt::format("exit status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return fmt::format("killed by signal {}", WTERMSIG(status));
  return "stopped";
}

// Stops and reaps children still running when run() leaves early.
struct Reaper {
  std::vector<Running>* running;
  ~Reaper() {
    for (const Running& r : *running) ::kill(r.pid, SIGTERM);
    for (const Running& r : *running) {
      int status = 0;
      ::waitpid(r.pid, &status, 0);
    }
  }
};

}  // namespace

StageLock::StageLock(const std::string& cache_dir, const std::string& name) : path_(cache_dir + "/" + name + ".lock") {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) fail("stage lock: cannot open {}: {}", path_, std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) return;
  if (errno == EWOULDBLOCK) {
    waited_ = true;
    spdlog::info("reproduce: {} is locked by another process ({}); waiting for it", name, path_);
    int rc = 0;
    while ((rc = ::flock(fd_, LOCK_EX)) != 0 && errno == EINTR) {
    }
    if (rc == 0) return;
  }
  const std::string why = std::strerror(errno);
  ::close(fd_);
  fail("stage lock: cannot lock {}: {} (the cache's filesystem must support flock)", path_, why);
}

StageLock::~StageLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

const StageSpec& StageGraph::stage(const std::string& name) const {
  for (const StageSpec& s : stages_) {
    if (s.name == name) return s;
  }
  std::string names;
  for (const StageSpec& s : stages_) names += (names.empty() ? "" : ", ") + s.name;
  fail("stage graph: no stage '{}'; the stages are: {}", shorten(name), names);
}

std::string StageGraph::why_not_current(const std::string& name, const std::string& cache_dir) const {
  return why_stale(key_path(cache_dir, name), stage(name));
}

void StageGraph::require_current(const std::vector<std::string>& names, const std::string& cache_dir,
                                 const std::string& what) const {
  for (const std::string& n : names) {
    const std::string why = why_not_current(n, cache_dir);
    if (!why.empty()) {
      fail("reproduce: {} reads the outputs of stage {}, which is not current: {}; run stage {} first (reproduce "
           "--stage {}, or the whole chain)",
           what, n, why, n, n);
    }
  }
}

StageRunOneResult StageGraph::run_one(const std::string& name, const StageGraphOptions& o) const {
  const StageSpec& s = stage(name);
  fs::create_directories(o.cache_dir);
  require_current(s.after, o.cache_dir, "stage " + name);
  StageRunOneResult r;
  if (fresh(key_path(o.cache_dir, name), s)) {
    spdlog::info("reproduce: {} is current (key {})", name, s.key);
    return r;
  }
  const auto t0 = Clock::now();
  spdlog::info("reproduce: {} started (key {})", name, s.key);
  try {
    r.ran = run_locked(s, o.cache_dir, &r.waited);
  } catch (const std::exception& e) {
    fail("reproduce: stage {} failed: {}", name, e.what());
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (r.ran) spdlog::info("reproduce: {} done in {:.1f} s", name, r.seconds);
  return r;
}

void StageGraph::add(StageSpec stage) {
  if (!safe_name(stage.name)) fail("stage graph: stage name '{}' must be letters, digits, '_', '-' or '.'", shorten(stage.name));
  if (!stage.make) fail("stage graph: stage {} has nothing to run", stage.name);
  for (const StageSpec& s : stages_) {
    if (s.name == stage.name) fail("stage graph: stage {} is added twice", stage.name);
  }
  for (const std::string& a : stage.after) {
    const bool known = std::any_of(stages_.begin(), stages_.end(), [&](const StageSpec& s) { return s.name == a; });
    if (!known) fail("stage graph: stage {} runs after '{}', which is not a stage added before it", stage.name, a);
  }
  stages_.push_back(std::move(stage));
}

StageGraphResult StageGraph::run(const StageGraphOptions& o) const {
  if (o.jobs < 1) fail("stage graph: jobs {} must be at least 1", o.jobs);
  fs::create_directories(o.cache_dir);
  fs::create_directories(o.log_dir);
  const auto t0 = Clock::now();
  StageGraphResult result;
  const size_t n = stages_.size();
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < n; ++i) index[stages_[i].name] = i;
  enum class State { kWaiting, kRunning, kDone };
  std::vector<State> state(n, State::kWaiting);
  std::vector<Running> running;
  const Reaper reaper{&running};
  size_t done = 0;
  auto key_file = [&](const StageSpec& s) { return o.cache_dir + "/" + s.name + ".key"; };
  auto running_names = [&] {
    std::string text;
    for (const Running& r : running) text += (text.empty() ? "" : ", ") + stages_[r.stage].name;
    return text.empty() ? std::string("none") : text;
  };

  // The stages after each stage (`after` names only earlier ones, so the
  // order added is a topological order).
  std::vector<std::vector<size_t>> next(n);
  for (size_t i = 0; i < n; ++i) {
    for (const std::string& a : stages_[i].after) next[index.at(a)].push_back(i);
  }
  auto cost_of = [&](size_t i) {
    if (!stages_[i].cost) return 1.0;
    try {
      const double c = stages_[i].cost();
      return std::isfinite(c) && c > 0.0 ? c : 1.0;
    } catch (const std::exception&) {
      return 1.0;  // e.g. an input it sizes itself by does not exist yet
    }
  };
  // Ready stages, the longest path to the end first (ties: the order added).
  auto start_order = [&] {
    std::vector<double> path(n, 0.0);
    for (size_t k = n; k-- > 0;) {
      if (state[k] == State::kDone) continue;
      double tail = 0.0;
      for (size_t j : next[k]) tail = std::max(tail, path[j]);
      path[k] = (state[k] == State::kWaiting ? cost_of(k) : 0.0) + tail;
    }
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return path[a] > path[b]; });
    return order;
  };

  bool changed = true;  // a stage finished since the last look at the ready ones
  while (done < n) {
    // Start every ready stage while a slot is free; current ones complete at
    // once.
    bool started = changed;
    changed = false;
    while (started) {
      started = false;
      for (size_t i : start_order()) {
        if (state[i] != State::kWaiting) continue;
        const StageSpec& s = stages_[i];
        const bool ready = std::all_of(s.after.begin(), s.after.end(),
                                       [&](const std::string& a) { return state[index.at(a)] == State::kDone; });
        if (!ready) continue;
        if (fresh(key_file(s), s)) {
          spdlog::info("reproduce: {} is current (key {})", s.name, s.key);
          state[i] = State::kDone;
          ++done;
          result.current.push_back(s.name);
          started = true;
          continue;
        }
        if (static_cast<int>(running.size()) >= o.jobs) continue;
        Running r;
        r.stage = i;
        r.log = o.log_dir + "/" + s.name + ".log";
        r.start = Clock::now();
        std::fflush(nullptr);
        spdlog::default_logger()->flush();
        const pid_t pid = ::fork();
        if (pid < 0) fail("reproduce: cannot start stage {} (fork failed)", s.name);
        if (pid == 0) run_child(s, r.log, o.cache_dir);
        r.pid = pid;
        running.push_back(std::move(r));
        state[i] = State::kRunning;
        started = true;
        spdlog::info("reproduce: {} started (key {}; {}/{} stages done; running: {})", s.name, s.key, done, n,
                     running_names());
      }
    }
    if (running.empty()) {
      if (done < n) fail("stage graph: no stage can start (a cycle in `after`)");
      break;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(o.poll_s));
    for (size_t k = 0; k < running.size();) {
      Running& r = running[k];
      const StageSpec& s = stages_[r.stage];
      forward(r, s.name);
      int status = 0;
      const pid_t got = ::waitpid(r.pid, &status, WNOHANG);
      if (got == 0) {
        ++k;
        continue;
      }
      forward(r, s.name);
      if (!r.partial.empty()) std::fprintf(stderr, "[%s] %s\n", s.name.c_str(), r.partial.c_str());
      const double secs = std::chrono::duration<double>(Clock::now() - r.start).count();
      const std::string log = r.log;
      const size_t i = r.stage;
      const pid_t pid = r.pid;
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
      const bool found_current = got == pid && WIFEXITED(status) && WEXITSTATUS(status) == kChildFoundCurrent;
      const bool ok = got == pid && WIFEXITED(status) && (WEXITSTATUS(status) == 0 || found_current);
      if (!ok) {
        // The reaper stops the others as this unwinds.
        fail("reproduce: stage {} failed ({}): {}; its log: {}", s.name,
             got == pid ? exit_text(status) : std::string("lost"), last_error(log), log);
      }
      // The child wrote the key under the stage's lock; it must be there now.
      const std::string why = why_stale(key_file(s), s);
      if (!why.empty()) fail("reproduce: stage {} exited 0 but is not current: {}; its log: {}", s.name, why, log);
      state[i] = State::kDone;
      ++done;
      changed = true;
      if (found_current) {
        result.current.push_back(s.name);
        spdlog::info("reproduce: {} is current (another process finished it; {}/{} stages done; running: {})", s.name,
                     done, n, running_names());
        continue;
      }
      result.ran.push_back(s.name);
      spdlog::info("reproduce: {} done in {:.1f} s ({}/{} stages done; running: {})", s.name, secs, done, n,
                   running_names());
    }
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return result;
}

}  // namespace trajaug
