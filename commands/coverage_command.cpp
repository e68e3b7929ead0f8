// `trajaug coverage`.

#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "commands/commands.h"
#include "eval/coverage.h"
#include "motion/tadb_io.h"

namespace trajaug {

void run_coverage(const CoverageArgs& a, const Config&) {
  CoverageOptions co;
  co.samples = a.samples;
  co.seed = a.seed;
  if (!a.out_dir.empty()) std::filesystem::create_directories(a.out_dir);
  std::cout << fmt::format("{:<40} {:>10} {:>8} {:>8} {:>10}\n", "database", "std", "samples", "skipped", "std/max");
  for (const std::string& path : a.databases) {
    const std::string name = std::filesystem::path(path).stem().string();
    const CoverageResult r = database_coverage(load_tadb(path), co, name);
    std::cout << fmt::format("{:<40} {:>10.4f} {:>8} {:>8} {:>10.4f}\n", name, r.std, r.samples_used, r.samples_skipped,
                             r.std_max_normalised);
    if (!a.out_dir.empty()) {
      write_coverage_paths_csv(a.out_dir + "/" + name + ".coverage_paths.csv", r);
      write_coverage_density_csv(a.out_dir + "/" + name + ".coverage_density.csv", r);
    }
  }
}

}  // namespace trajaug
