// The stage plan (commands/stage_plan.h): its JSON, its checks, the shell
// quoting of its commands and the Slurm submit script.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <yaml-cpp/yaml.h>

#include "commands/stage_plan.h"
#include "tests/error_of.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
namespace fs = std::filesystem;

std::string read(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

PlannedStage stage(const std::string& id, std::vector<std::string> after, int threads) {
  PlannedStage s;
  s.id = id;
  s.key = "k" + id;
  s.after = std::move(after);
  s.outputs = {"/out/" + id + ".bin"};
  s.threads = threads;
  s.time_min = 30;
  s.argv = {"/opt/trajaug/bin/trajaug", "--threads", std::to_string(threads), "reproduce", "--out", "my out",
            "--stage", id};
  return s;
}

StagePlan three() {
  StagePlan p;
  p.out = "/out";
  p.stages = {stage("original", {}, 4), stage("lmm_original_seed1", {"original"}, 1),
              stage("table", {"original", "lmm_original_seed1"}, 4)};
  p.stages.back().key.clear();
  p.stages.back().cwd = "/home/me/runs";
  return p;
}

TEST(StagePlan, ShellQuoting) {
  EXPECT_EQ(shell_quote("/a/b-c_d.yaml"), "/a/b-c_d.yaml");
  EXPECT_EQ(shell_quote("my out"), "'my out'");
  EXPECT_EQ(shell_quote("it's"), "'it'\\''s'");
  EXPECT_EQ(shell_quote(""), "''");
  EXPECT_EQ(shell_quote("$HOME"), "'$HOME'");
}

// The JSON parses (yaml-cpp reads JSON), lists every stage in order with its
// key (null for none), after, outputs, budget, time, cwd, argv and command.
TEST(StagePlan, JsonListsEveryStage) {
  const std::string json = stage_plan_json(three());
  const YAML::Node n = YAML::Load(json);
  EXPECT_EQ(n["format"].as<std::string>(), "trajaug-plan");
  EXPECT_EQ(n["version"].as<int>(), 1);
  EXPECT_EQ(n["out"].as<std::string>(), "/out");
  const YAML::Node st = n["stages"];
  ASSERT_EQ(st.size(), 3u);
  EXPECT_EQ(st[0]["id"].as<std::string>(), "original");
  EXPECT_EQ(st[0]["key"].as<std::string>(), "koriginal");
  EXPECT_EQ(st[0]["after"].size(), 0u);
  EXPECT_EQ(st[1]["after"][0].as<std::string>(), "original");
  EXPECT_EQ(st[1]["outputs"][0].as<std::string>(), "/out/lmm_original_seed1.bin");
  EXPECT_EQ(st[1]["threads"].as<int>(), 1);
  EXPECT_EQ(st[1]["time_min"].as<int>(), 30);
  EXPECT_TRUE(st[1]["cwd"].IsNull());
  EXPECT_EQ(st[1]["argv"][5].as<std::string>(), "my out");
  EXPECT_EQ(st[1]["command"].as<std::string>(),
            "/opt/trajaug/bin/trajaug --threads 1 reproduce --out 'my out' --stage lmm_original_seed1");
  EXPECT_TRUE(st[2]["key"].IsNull());
  EXPECT_EQ(st[2]["after"].size(), 2u);
  EXPECT_EQ(st[2]["command"].as<std::string>(),
            "cd /home/me/runs && /opt/trajaug/bin/trajaug --threads 4 reproduce --out 'my out' --stage table");
}

// One check per rule of StagePlan::validate.
TEST(StagePlan, RefusesABadPlan) {
  auto refused = [](auto change) {
    StagePlan p = three();
    change(p);
    return error_of([&] { stage_plan_json(p); });
  };
  EXPECT_NE(refused([](StagePlan& p) { p.stages[1].id = "../x"; }).find("must be letters"), std::string::npos);
  EXPECT_NE(refused([](StagePlan& p) { p.stages[1].id = "original"; }).find("in the plan twice"), std::string::npos);
  EXPECT_NE(refused([](StagePlan& p) { p.stages[1].after = {"table"}; }).find("runs after 'table', which is not a "
                                                                               "stage before it"),
            std::string::npos);
  EXPECT_NE(refused([](StagePlan& p) { p.stages[0].threads = 0; }).find("thread budget 0"), std::string::npos);
  EXPECT_NE(refused([](StagePlan& p) { p.stages[0].time_min = 0; }).find("time limit 0"), std::string::npos);
  EXPECT_NE(refused([](StagePlan& p) { p.stages[0].argv[0] = "trajaug"; }).find("absolute path, found 'trajaug'"),
            std::string::npos);
  EXPECT_NE(refused([](StagePlan& p) { p.stages[0].cwd = "runs"; }).find("cwd runs is not absolute"), std::string::npos);
}

// submit.sh: one sbatch per stage, in plan order, each with its resources,
// its job name, its log, its script, and --dependency=afterok on the jobs of
// its `after` stages; the stage scripts run the plan's commands. The script
// is valid bash (bash -n).
TEST(StagePlan, SlurmSubmitScript) {
  const std::string dir = (fs::temp_directory_path() / ("trajaug_stage_plan_slurm_" + std::to_string(::getpid()))).string();
  fs::remove_all(dir);
  SlurmOptions so;
  so.mem_mb = 2000;
  so.sbatch_args = "--partition=cpu --account=lab";
  write_slurm_submit(three(), dir, so);
  const std::string sub = read(dir + "/submit.sh");
  EXPECT_EQ(sub.rfind("#!/bin/bash\n", 0), 0u);
  EXPECT_NE(sub.find("j0=$(\"$SBATCH\" --parsable --job-name=trajaug-original --cpus-per-task=4 --time=30 --mem=2000M "
                     "--output=" + dir + "/logs/original.%j.log --partition=cpu --account=lab " + dir +
                     "/stages/original.sh)\n"),
            std::string::npos)
      << sub;
  EXPECT_NE(sub.find("--job-name=trajaug-lmm_original_seed1 --cpus-per-task=1 "), std::string::npos) << sub;
  EXPECT_NE(sub.find(" --dependency=afterok:${j0} --kill-on-invalid-dep=yes "), std::string::npos) << sub;
  EXPECT_NE(sub.find(" --dependency=afterok:${j0}:${j1} --kill-on-invalid-dep=yes "), std::string::npos) << sub;
  EXPECT_NE(sub.find("echo \"table $j2\" >> \"$DIR/jobs.txt.tmp\""), std::string::npos) << sub;
  EXPECT_EQ(sub.find("sbatch --parsable"), std::string::npos);  // only through $SBATCH
  EXPECT_TRUE(fs::is_directory(dir + "/logs"));
  EXPECT_NE(read(dir + "/stages/table.sh")
                .find("\ncd /home/me/runs && /opt/trajaug/bin/trajaug --threads 4 reproduce --out 'my out' --stage "
                      "table\n"),
            std::string::npos);
  EXPECT_NE(fs::status(dir + "/submit.sh").permissions() & fs::perms::owner_exec, fs::perms::none);
  EXPECT_NE(fs::status(dir + "/stages/original.sh").permissions() & fs::perms::owner_exec, fs::perms::none);
  EXPECT_EQ(YAML::Load(read(dir + "/plan.json"))["stages"].size(), 3u);
  EXPECT_EQ(std::system(("bash -n " + dir + "/submit.sh").c_str()), 0);

  so.sbatch_args = "--partition=cpu; rm -rf ~";
  EXPECT_NE(error_of([&] { write_slurm_submit(three(), dir, so); }).find("sbatch options only"), std::string::npos);
  so.sbatch_args.clear();
  so.mem_mb = 0;
  EXPECT_NE(error_of([&] { write_slurm_submit(three(), dir, so); }).find("--slurm-mem 0"), std::string::npos);
}

}  // namespace
}  // namespace trajaug
