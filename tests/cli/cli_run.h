#pragma once
// Running the built trajaug binary from the CLI suites: a shell command line,
// its stdout and stderr together, and its exit code.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace trajaug_test {

struct CliRun {
  int code = -1;  // the exit status; -1 when killed by a signal or not started
  std::string output;
};

// The binary under test: TRAJAUG_BINARY, or the environment variable
// TRAJAUG_TEST_BINARY when set (to run the suites against another build).
inline std::string binary() {
  const char* env = std::getenv("TRAJAUG_TEST_BINARY");
  return env && *env ? std::string(env) : std::string(TRAJAUG_BINARY);
}

// Runs a shell command line, capturing stdout+stderr.
inline CliRun run_shell(const std::string& cmd) {
  CliRun r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs the trajaug binary with these arguments.
inline CliRun run(const std::string& args) { return run_shell(binary() + " " + args); }

}  // namespace trajaug_test
