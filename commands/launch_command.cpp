// `trajaug launch`: N ranks of one data-parallel job on this machine
// (commands/commands.h; docs/DISTRIBUTED.md).

#include <fcntl.h>
#include <poll.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "motion/error.h"

namespace trajaug {

namespace {

int g_wake_fd = -1;  // the self-pipe's write end: SIGCHLD, SIGINT and SIGTERM wake the loop
volatile sig_atomic_t g_stop_signal = 0;

void on_signal(int sig) {
  if (sig != SIGCHLD) g_stop_signal = sig;
  const int saved = errno;
  const char c = 0;
  if (g_wake_fd >= 0 && ::write(g_wake_fd, &c, 1) < 0) {
    // the pipe is full: the loop is awake anyway
  }
  errno = saved;
}

// One stream of one rank: its pipe and the line it has not finished yet.
struct Stream {
  int fd = -1;
  FILE* to = nullptr;
  std::string partial;
};

struct Rank {
  pid_t pid = -1;
  bool running = false;
  int status = 0;
  Stream out, err;
};

void emit(Stream& s, int rank, const char* data, size_t n) {
  s.partial.append(data, n);
  size_t start = 0;
  for (size_t nl; (nl = s.partial.find('\n', start)) != std::string::npos; start = nl + 1) {
    std::fprintf(s.to, "[rank %d] %.*s\n", rank, static_cast<int>(nl - start), s.partial.data() + start);
  }
  s.partial.erase(0, start);
  std::fflush(s.to);
}

// Reads what the pipe has; closes it at end of file.
void drain(Stream& s, int rank) {
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(s.fd, buf, sizeof buf);
    if (n > 0) {
      emit(s, rank, buf, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    ::close(s.fd);  // end of file (or an error: nothing more will come)
    s.fd = -1;
    if (!s.partial.empty()) {
      std::fprintf(s.to, "[rank %d] %s\n", rank, s.partial.c_str());
      std::fflush(s.to);
      s.partial.clear();
    }
    return;
  }
}

std::string describe_status(int status) {
  if (WIFEXITED(status)) return fmt::format("exited with status {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = strsignal(sig);
    return fmt::format("was killed by signal {} ({})", sig, name != nullptr ? name : "?");
  }
  return fmt::format("ended with wait status {}", status);
}

bool failed(int status) { return !(WIFEXITED(status) && WEXITSTATUS(status) == 0); }

}  // namespace

void run_launch(const LaunchArgs& a, const Config&) {
  if (a.nproc < 1) fail("launch: --nproc {}: expected at least 1", a.nproc);
  if (a.master_port < 1 || a.master_port > 65535) fail("launch: --master-port {}: expected 1..65535", a.master_port);
  if (a.command.empty()) fail("launch: no command given (usage: trajaug launch --nproc N -- COMMAND ARGS...)");
  int wake[2];
  if (::pipe2(wake, O_CLOEXEC | O_NONBLOCK) != 0) fail("launch: pipe: {}", std::strerror(errno));
  g_wake_fd = wake[1];
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART | SA_NOCLDSTOP;
  struct sigaction old_chld {}, old_int {}, old_term {};
  sigaction(SIGCHLD, &sa, &old_chld);
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  g_stop_signal = 0;

  std::vector<Rank> ranks(static_cast<size_t>(a.nproc));
  std::vector<char*> argv;
  for (const std::string& s : a.command) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  std::fflush(stdout);
  std::fflush(stderr);
  std::string spawn_error;
  for (int r = 0; r < a.nproc && spawn_error.empty(); ++r) {
    int out[2], err[2];
    if (::pipe2(out, O_CLOEXEC) != 0 || ::pipe2(err, O_CLOEXEC) != 0) {
      spawn_error = fmt::format("pipe: {}", std::strerror(errno));
      break;
    }
    // The launcher's signals stay blocked from before the fork until the
    // child has its default handlers back: a SIGTERM that reached the child
    // in between would otherwise run the launcher's handler there and be
    // lost, and the rank would start anyway (seen under load: a rank only
    // SIGKILL stopped, 5 s later). Once unblocked, a pending one kills it.
    sigset_t launcher_signals, saved_mask;
    sigemptyset(&launcher_signals);
    sigaddset(&launcher_signals, SIGCHLD);
    sigaddset(&launcher_signals, SIGINT);
    sigaddset(&launcher_signals, SIGTERM);
    ::pthread_sigmask(SIG_BLOCK, &launcher_signals, &saved_mask);
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::pthread_sigmask(SIG_SETMASK, &saved_mask, nullptr);
      spawn_error = fmt::format("fork: {}", std::strerror(errno));
      break;
    }
    if (pid == 0) {
      // The child: torchrun's environment, the pipes as stdout and stderr,
      // and death with the launcher (no orphaned rank keeps a port).
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      ::setpgid(0, 0);  // a process group per rank: stopping it stops what it started
      ::dup2(out[1], 1);
      ::dup2(err[1], 2);
      ::setenv("RANK", std::to_string(r).c_str(), 1);
      ::setenv("LOCAL_RANK", std::to_string(r).c_str(), 1);
      ::setenv("WORLD_SIZE", std::to_string(a.nproc).c_str(), 1);
      ::setenv("LOCAL_WORLD_SIZE", std::to_string(a.nproc).c_str(), 1);
      ::setenv("MASTER_ADDR", "127.0.0.1", 1);
      ::setenv("MASTER_PORT", std::to_string(a.master_port).c_str(), 1);
      struct sigaction dfl {};
      dfl.sa_handler = SIG_DFL;
      sigaction(SIGCHLD, &dfl, nullptr);
      sigaction(SIGINT, &dfl, nullptr);
      sigaction(SIGTERM, &dfl, nullptr);
      ::pthread_sigmask(SIG_SETMASK, &saved_mask, nullptr);
      ::execvp(argv[0], argv.data());
      const std::string msg = fmt::format("[error] launch: cannot run '{}': {}\n", a.command[0], std::strerror(errno));
      if (::write(2, msg.data(), msg.size()) < 0) {
        // nothing more to say
      }
      ::_exit(127);
    }
    ::pthread_sigmask(SIG_SETMASK, &saved_mask, nullptr);
    ::setpgid(pid, pid);  // (both sides, so that a signal cannot come before the child's own call)
    ::close(out[1]);
    ::close(err[1]);
    Rank& k = ranks[static_cast<size_t>(r)];
    k.pid = pid;
    k.running = true;
    k.out = Stream{out[0], stdout, {}};
    k.err = Stream{err[0], stderr, {}};
    ::fcntl(out[0], F_SETFL, O_NONBLOCK);
    ::fcntl(err[0], F_SETFL, O_NONBLOCK);
  }

  // The first rank that fails (or a signal to the launcher) stops the others.
  int first_failed = -1;
  bool stopping = !spawn_error.empty();
  std::chrono::steady_clock::time_point stop_at;
  auto stop_all = [&](int sig) {
    for (const Rank& k : ranks) {
      if (k.running) ::kill(-k.pid, sig);
    }
  };
  if (stopping) {
    stop_all(SIGTERM);
    stop_at = std::chrono::steady_clock::now();
  }
  bool killed_hard = false;
  std::chrono::steady_clock::time_point drained_at{};
  for (;;) {
    // Reap the ranks that ended (SIGCHLD wakes the loop at once). Of two
    // failures seen together, one killed by a signal is the cause: the other
    // rank's error is its consequence.
    int failed_now = -1;
    for (size_t r = 0; r < ranks.size(); ++r) {
      Rank& k = ranks[r];
      if (!k.running) continue;
      int status = 0;
      if (::waitpid(k.pid, &status, WNOHANG) != k.pid) continue;
      k.running = false;
      k.status = status;
      if (failed(status) && (failed_now < 0 || (WIFSIGNALED(status) && !WIFSIGNALED(ranks[failed_now].status)))) {
        failed_now = static_cast<int>(r);
      }
    }
    if (failed_now >= 0 && !stopping) {
      first_failed = failed_now;
      stopping = true;
      stop_at = std::chrono::steady_clock::now();
      stop_all(SIGTERM);
    }
    if (g_stop_signal != 0 && !stopping) {
      stopping = true;
      stop_at = std::chrono::steady_clock::now();
      stop_all(SIGTERM);
    }
    if (stopping && !killed_hard && std::chrono::steady_clock::now() - stop_at > std::chrono::seconds(5)) {
      stop_all(SIGKILL);
      killed_hard = true;
    }
    std::vector<pollfd> fds;
    std::vector<std::pair<Stream*, int>> who;
    bool any_running = false;
    for (size_t r = 0; r < ranks.size(); ++r) {
      any_running = any_running || ranks[r].running;
      for (Stream* s : {&ranks[r].out, &ranks[r].err}) {
        if (s->fd < 0) continue;
        fds.push_back(pollfd{s->fd, POLLIN, 0});
        who.emplace_back(s, static_cast<int>(r));
      }
    }
    if (!any_running && fds.empty()) break;
    if (!any_running) {
      // Every rank has ended: forward what is still buffered in the pipes
      // and stop (a process a rank left behind may hold them open).
      if (drained_at == std::chrono::steady_clock::time_point{}) drained_at = std::chrono::steady_clock::now();
      if (std::chrono::steady_clock::now() - drained_at > std::chrono::milliseconds(500)) {
        for (const auto& w : who) {
          Stream& st = *w.first;
          drain(st, w.second);
          if (st.fd < 0) continue;
          ::close(st.fd);
          st.fd = -1;
          if (!st.partial.empty()) std::fprintf(st.to, "[rank %d] %s\n", w.second, st.partial.c_str());
          std::fflush(st.to);
        }
        break;
      }
    }
    fds.push_back(pollfd{wake[0], POLLIN, 0});
    const int n = ::poll(fds.data(), fds.size(), 200);
    if (n < 0 && errno != EINTR) break;
    for (size_t i = 0; i + 1 < fds.size(); ++i) {
      if (fds[i].revents != 0) drain(*who[i].first, who[i].second);
    }
    if (fds.back().revents != 0) {
      char buf[256];
      while (::read(wake[0], buf, sizeof buf) > 0) {
      }
    }
  }
  sigaction(SIGCHLD, &old_chld, nullptr);
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  g_wake_fd = -1;
  ::close(wake[0]);
  ::close(wake[1]);

  const std::string cmd = fmt::format("{}", fmt::join(a.command, " "));
  if (!spawn_error.empty()) fail("launch: cannot start the ranks of '{}': {}", shorten(cmd, 200), spawn_error);
  if (first_failed >= 0) {
    std::string others;
    for (size_t r = 0; r < ranks.size(); ++r) {
      if (static_cast<int>(r) == first_failed) continue;
      others += fmt::format("\n  rank {} {}", r, describe_status(ranks[r].status));
    }
    fail("launch: rank {} of {} {} (command: {}); the other ranks were stopped:{}", first_failed, a.nproc,
         describe_status(ranks[static_cast<size_t>(first_failed)].status), shorten(cmd, 200), others);
  }
  if (g_stop_signal != 0) fail("launch: stopped by signal {}; the ranks were stopped", static_cast<int>(g_stop_signal));
  spdlog::debug("launch: {} ranks of '{}' finished", a.nproc, shorten(cmd, 200));
}

}  // namespace trajaug
