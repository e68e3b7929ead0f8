#include "commands/stage_plan.h"

#include <algorithm>
#include <filesystem>
#include <set>

#include <fmt/format.h>

#include "eval/controller_run.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/version.h"

namespace trajaug {

namespace fs = std::filesystem;

namespace {

bool safe_id(const std::string& n) {
  if (n.empty() || n.size() > 200 || n == "." || n == "..") return false;
  return std::all_of(n.begin(), n.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.';
  });
}

std::string json_list(const std::vector<std::string>& items) {
  std::string out = "[";
  for (size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + json_string(items[i]);
  return out + "]";
}


}  // namespace

std::string shell_quote(const std::string& s) {
  const bool plain = !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
           std::string("_./:=,+@%-").find(c) != std::string::npos;
  });
  if (plain) return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string PlannedStage::command() const {
  std::string text = cwd.empty() ? "" : "cd " + shell_quote(cwd) + " && ";
  for (size_t i = 0; i < argv.size(); ++i) text += (i ? " " : "") + shell_quote(argv[i]);
  return text;
}

void StagePlan::validate() const {
  std::set<std::string> seen;
  for (const PlannedStage& s : stages) {
    if (!safe_id(s.id)) fail("stage plan: stage id '{}' must be letters, digits, '_', '-' or '.'", shorten(s.id));
    if (seen.count(s.id)) fail("stage plan: stage {} is in the plan twice", s.id);
    for (const std::string& a : s.after) {
      if (!seen.count(a)) fail("stage plan: stage {} runs after '{}', which is not a stage before it", s.id, shorten(a));
    }
    if (s.threads < 1) fail("stage plan: stage {}: thread budget {} must be at least 1", s.id, s.threads);
    if (s.time_min < 1) fail("stage plan: stage {}: time limit {} min must be at least 1", s.id, s.time_min);
    if (s.argv.empty() || !fs::path(s.argv[0]).is_absolute()) {
      fail("stage plan: stage {}: the command must start with the binary's absolute path, found '{}'", s.id,
           s.argv.empty() ? std::string() : shorten(s.argv[0]));
    }
    if (!s.cwd.empty() && !fs::path(s.cwd).is_absolute()) fail("stage plan: stage {}: cwd {} is not absolute", s.id, s.cwd);
    seen.insert(s.id);
  }
}

std::string stage_plan_json(const StagePlan& plan) {
  plan.validate();
  std::string o = "{\"format\": \"trajaug-plan\", \"version\": 1, \"trajaug\": " + json_string(TRAJAUG_VERSION) +
                  ", \"out\": " + json_string(plan.out) + ",\n \"stages\": [\n";
  for (size_t i = 0; i < plan.stages.size(); ++i) {
    const PlannedStage& s = plan.stages[i];
    o += fmt::format("  {{\"id\": {}, \"key\": {}, \"after\": {}, \"outputs\": {}, \"threads\": {}, \"time_min\": {}, "
                     "\"cwd\": {}, \"argv\": {}, \"command\": {}}}{}\n",
                     json_string(s.id), s.key.empty() ? std::string("null") : json_string(s.key), json_list(s.after),
                     json_list(s.outputs), s.threads, s.time_min, s.cwd.empty() ? std::string("null") : json_string(s.cwd),
                     json_list(s.argv), json_string(s.command()), i + 1 < plan.stages.size() ? "," : "");
  }
  return o + " ]}\n";
}

void write_slurm_submit(const StagePlan& plan, const std::string& dir_in, const SlurmOptions& so) {
  plan.validate();
  if (so.mem_mb < 1) fail("reproduce --slurm: --slurm-mem {} MB must be at least 1", so.mem_mb);
  if (so.sbatch_args.find_first_of("\n\r'\"`$;&|") != std::string::npos) {
    fail("reproduce --slurm: --slurm-sbatch '{}' may hold sbatch options only (no newline, quote, $, ;, & or |)",
         shorten(so.sbatch_args));
  }
  const std::string dir = fs::absolute(dir_in).lexically_normal().string();
  fs::create_directories(dir + "/stages");
  fs::create_directories(dir + "/logs");
  std::string sub =
      "#!/bin/bash\n"
      "# The stages of " + plan.out + " as Slurm jobs, made by `trajaug reproduce --slurm` (trajaug " +
      TRAJAUG_VERSION + "); docs/DISTRIBUTED.md.\n"
      "# Run it where sbatch works (a login node): bash " + shell_quote(dir + "/submit.sh") + "\n"
      "# Each stage is one job that starts when the jobs of the stages it reads ended well\n"
      "# (--dependency=afterok); when one fails, those after it are cancelled\n"
      "# (--kill-on-invalid-dep=yes). Logs: " + dir + "/logs/ID.JOBID.log. Job ids: jobs.txt.\n"
      "# Submitting again after a failure is safe: a stage that is current ends at once.\n"
      "set -euo pipefail\n"
      "SBATCH=\"${SBATCH:-sbatch}\"\n"
      "DIR=" + shell_quote(dir) + "\n"
      ": > \"$DIR/jobs.txt.tmp\"\n";
  for (size_t i = 0; i < plan.stages.size(); ++i) {
    const PlannedStage& s = plan.stages[i];
    std::string script = "#!/bin/bash\n# Stage " + s.id + " of " + plan.out + " (trajaug reproduce --slurm).\n";
    script += "# Reads the outputs of: " + (s.after.empty() ? std::string("(no stage)") : fmt::format("{}", fmt::join(s.after, ", "))) + "\n";
    script += "# Thread budget: " + std::to_string(s.threads) + "\n";
    script += s.command() + "\n";
    const std::string script_path = dir + "/stages/" + s.id + ".sh";
    write_file_atomic(script_path, script);
    fs::permissions(script_path, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                    fs::perm_options::add);
    std::string deps;
    for (const std::string& a : s.after) {
      const auto at = std::find_if(plan.stages.begin(), plan.stages.end(), [&](const PlannedStage& p) { return p.id == a; });
      deps += (deps.empty() ? "" : ":") + fmt::format("${{j{}}}", at - plan.stages.begin());
    }
    sub += fmt::format("j{}=$(\"$SBATCH\" --parsable --job-name={} --cpus-per-task={} --time={} --mem={}M --output={}", i,
                       shell_quote("trajaug-" + s.id), s.threads, s.time_min, so.mem_mb,
                       shell_quote(dir + "/logs/" + s.id + ".%j.log"));
    if (!deps.empty()) sub += " --dependency=afterok:" + deps + " --kill-on-invalid-dep=yes";
    if (!so.sbatch_args.empty()) sub += " " + so.sbatch_args;
    sub += " " + shell_quote(script_path) + ")\n";
    sub += fmt::format("j{0}=${{j{0}%%;*}}\n", i);  // --parsable: "ID" or "ID;CLUSTER"
    sub += fmt::format("echo \"{} $j{}\" >> \"$DIR/jobs.txt.tmp\"\n", s.id, i);
    sub += fmt::format("echo \"submitted {} as job $j{}\"\n", s.id, i);
  }
  sub += "mv \"$DIR/jobs.txt.tmp\" \"$DIR/jobs.txt\"\n";
  sub += fmt::format("echo \"{} jobs; the last ({}) writes {}/table1.md\"\n", plan.stages.size(),
                     plan.stages.empty() ? std::string("none") : plan.stages.back().id, plan.out);
  write_file_atomic(dir + "/plan.json", stage_plan_json(plan));
  write_file_atomic(dir + "/submit.sh", sub);
  fs::permissions(dir + "/submit.sh", fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                  fs::perm_options::add);
}

}  // namespace trajaug
