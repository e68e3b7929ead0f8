#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>

#include "eval/reproduce.h"
#include "eval/test_sets.h"
#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {

namespace {

std::string resolve(const std::string& base, const std::string& p) {
  if (p.empty()) return p;
  const std::filesystem::path path(p);
  return path.is_absolute() || base.empty() ? p : (std::filesystem::path(base) / path).lexically_normal().string();
}

bool contains(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

}  // namespace

ReproduceSettings ReproduceSettings::from_yaml(const YamlMap& m, const std::string& base_dir) {
  m.expect_keys({"seeds", "controllers", "test_sets", "recorded_walk", "recorded_run", "gamepad_logs", "manual_mirror",
                 "manual_include_original", "warmup_frames", "coverage_samples", "write_bvh", "budget_fractions", "source",
                 "lmm_reference", "lmm_capture"});
  ReproduceSettings s;
  if (m.has("seeds")) {
    s.seeds.clear();
    for (const std::string& v : m.strings("seeds")) {
      uint64_t seed = 0;
      const auto r = std::from_chars(v.data(), v.data() + v.size(), seed);
      if (r.ec != std::errc() || r.ptr != v.data() + v.size()) fail("{}: expected an unsigned integer seed, found '{}'", m.where("seeds"), v);
      s.seeds.push_back(seed);
    }
  }
  if (m.has("controllers")) s.controllers = m.strings("controllers");
  if (m.has("test_sets")) {
    s.test_sets = m.strings("test_sets");
    for (std::string& t : s.test_sets) {
      if (is_test_set_file(t)) t = resolve(base_dir, t);  // a user set: relative to the config
    }
  }
  s.recorded_walk = resolve(base_dir, m.string("recorded_walk", ""));
  s.recorded_run = resolve(base_dir, m.string("recorded_run", ""));
  if (m.has("gamepad_logs")) {
    for (const std::string& p : m.strings("gamepad_logs")) s.gamepad_logs.push_back(resolve(base_dir, p));
  }
  s.manual_mirror = m.boolean("manual_mirror", s.manual_mirror);
  s.manual_include_original = m.boolean("manual_include_original", s.manual_include_original);
  s.warmup_frames = m.integer("warmup_frames", s.warmup_frames, 0, 100000);
  s.coverage_samples = m.integer("coverage_samples", s.coverage_samples, 10, 10000000);
  s.write_bvh = m.boolean("write_bvh", s.write_bvh);
  if (m.has("budget_fractions")) {
    s.budget_fractions.clear();
    for (const std::string& v : m.strings("budget_fractions")) {
      double f = 0.0;
      const auto r = std::from_chars(v.data(), v.data() + v.size(), f);
      if (r.ec != std::errc() || r.ptr != v.data() + v.size()) {
        fail("{}: expected a fraction of the training budget in (0, 1], found '{}'", m.where("budget_fractions"), v);
      }
      s.budget_fractions.push_back(f);
    }
  }
  s.source = m.string("source", s.source);
  s.lmm_reference = resolve(base_dir, m.string("lmm_reference", ""));
  if (m.has("lmm_capture")) s.lmm_capture = LmmCaptureOptions::from_yaml(m.map("lmm_capture"), s.lmm_capture);
  try {
    s.validate();
  } catch (const Error& e) {
    fail("{}: reproduce: {}", m.source(), e.what());
  }
  return s;
}

void ReproduceSettings::validate() const {
  if (seeds.empty()) fail("no training seed (seeds: [1, 2, 3])");
  if (budget_fractions.empty() || budget_fractions.back() != 1.0) {
    fail("budget_fractions must end with 1 (the full budget, the table's); e.g. [0.25, 0.5, 1]");
  }
  for (size_t i = 0; i < budget_fractions.size(); ++i) {
    const double f = budget_fractions[i];
    if (!(f > 0.0 && f <= 1.0)) fail("budget fraction {} must be in (0, 1]", f);
    if (i > 0 && !(f > budget_fractions[i - 1])) fail("budget_fractions must ascend: {} after {}", f, budget_fractions[i - 1]);
  }
  for (size_t i = 0; i < seeds.size(); ++i) {
    for (size_t j = 0; j < i; ++j) {
      if (seeds[i] == seeds[j]) fail("seed {} is given twice; each seed trains once", seeds[i]);
    }
  }
  auto unique = [](const std::vector<std::string>& v, const char* what) {
    for (size_t i = 0; i < v.size(); ++i) {
      if (std::find(v.begin(), v.begin() + i, v[i]) != v.begin() + i) fail("{} '{}' is listed twice", what, v[i]);
    }
  };
  unique(controllers, "controller");
  unique(test_sets, "test set");
  if (controllers.empty()) fail("no controller; expected some of mann, lmm, mm");
  for (const std::string& c : controllers) {
    if (c != "mann" && c != "lmm" && c != "mm") fail("unknown controller '{}'; expected mann, lmm or mm", c);
  }
  if (test_sets.empty()) fail("no test set; expected some of walk, strafe, run, recorded-walk, recorded-run, FILE.csv");
  std::vector<std::string> names;  // as in tables and file names
  for (const std::string& t : test_sets) {
    const std::string name = test_set_display_name(t);
    if (is_test_set_file(t)) {
      if (contains(scripted_test_set_names(), name) || contains(recorded_test_set_names(), name)) {
        fail("test set file '{}' would be named '{}' (its stem), like the built-in set; rename the file", t, name);
      }
      // Read it now, so a bad file stops the run before any training.
      user_test_set(t, SimulationOptions{}, 60.0f);
    } else if (!contains(scripted_test_set_names(), t) && !contains(recorded_test_set_names(), t)) {
      fail("unknown test set '{}'; expected walk, strafe, run, recorded-walk, recorded-run or a FILE.csv of controls",
           t);
    }
    if (contains(names, name)) fail("two test sets are named '{}' (file stems must differ)", name);
    names.push_back(name);
  }
  if (contains(test_sets, "recorded-walk") && recorded_walk.empty()) fail("test set recorded-walk needs recorded_walk: FILE");
  if (contains(test_sets, "recorded-run") && recorded_run.empty()) fail("test set recorded-run needs recorded_run: FILE");
  if (source != "procedural" && source != "lmm-reference") {
    fail("unknown source '{}'; expected procedural or lmm-reference", source);
  }
  if (source == "lmm-reference" && lmm_reference.empty()) {
    fail("source lmm-reference needs lmm_reference: DIR (the folder with decompressor.bin, stepper.bin, projector.bin "
         "and features_norm.txt, e.g. shared/reference/holden-lmm)");
  }
  lmm_capture.validate();
  if (recorded_walk.empty() && recorded_run.empty() && gamepad_logs.empty()) {
    fail("the Manual dataset has no controls: give recorded_walk, recorded_run or gamepad_logs");
  }
}

std::string fnv1a_hex(const std::string& text) {
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return fmt::format("{:016x}", h);
}

std::string file_hash_hex(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot read the file to hash it", path);
  uint64_t h = 14695981039346656037ull;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  return fmt::format("{:016x}", h);
}

}  // namespace trajaug
