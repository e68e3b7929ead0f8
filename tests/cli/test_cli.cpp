#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace {

struct RunResult {
  int code = -1;
  std::string output;
};

// Runs the trajaug binary with a shell command line, capturing stdout+stderr.
RunResult run(const std::string& args) {
  const std::string cmd = std::string(TRAJAUG_BINARY) + " " + args + " 2>&1";
  RunResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string temp_dir(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("trajaug_cli_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d.string();
}

TEST(Cli, VersionAndHelp) {
  const RunResult v = run("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.output.find("trajaug "), std::string::npos);
  const RunResult h = run("--help");
  EXPECT_EQ(h.code, 0);
  for (const char* sub : {"synth-capture", "import", "info", "export"}) {
    EXPECT_NE(h.output.find(sub), std::string::npos) << sub;
  }
}

TEST(Cli, NoSubcommandIsAUsageError) { EXPECT_NE(run("").code, 0); }

TEST(Cli, UnknownConfigKeyNamesKeyAndFile) {
  const std::string dir = temp_dir("cfg");
  const std::string cfg = dir + "/bad.yaml";
  std::ofstream(cfg) << "import:\n  fps: 60\n  mirorr: true\n";
  const RunResult r = run("--config " + cfg + " info " + cfg);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("mirorr"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("bad.yaml"), std::string::npos) << r.output;
}

TEST(Cli, OutOfRangeConfigValueIsRefused) {
  const std::string dir = temp_dir("range");
  const std::string cfg = dir + "/range.yaml";
  std::ofstream(cfg) << "import:\n  fps: -5\n";
  const RunResult r = run("--config " + cfg + " import " + dir + " --profile lafan1 --out " + dir + "/x.tadb");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("import.fps"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.tadb"));
}

}  // namespace
