#include "commands/stages.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "control/features.h"
#include "commands/config.h"
#include "motion/error.h"
#include "motion/tadb_io.h"

namespace trajaug {

namespace {

void store_normalisation(MotionDatabase& db, const Config& config, const std::string& what) {
  try {
    store_feature_normalisation(db, config.motion_matching.features);
  } catch (const Error& e) {
    spdlog::warn("{}: no feature normalisation stored: {}", what, e.what());
  }
}

}  // namespace

void ensure_parent_dir(const std::string& path) {
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty() && !std::filesystem::exists(parent)) {
    fail("{}: the output directory '{}' does not exist", path, parent.string());
  }
}

void save_with_normalisation(const std::string& path, MotionDatabase& db, const Config& config, const std::string& what) {
  store_normalisation(db, config, what);
  save_tadb(path, db);
}

TestSet choose_test_set(const Config& config, const std::string& name, const std::string& recording, float fps,
                        float file_fps) {
  const SimulationOptions& sim = config.motion_matching.simulation;
  if (is_test_set_file(name)) return user_test_set(name, sim, fps, file_fps);
  if (file_fps > 0.0f) fail("--test-set-fps applies to a test set FILE.csv, not to the built-in set '{}'", name);
  const auto& rec = recorded_test_set_names();
  if (std::find(rec.begin(), rec.end(), name) != rec.end()) {
    if (recording.empty()) fail("test set '{}': give --recorded simulation_*.bin (the recording it is cut from)", name);
    if (std::abs(fps - 60.0f) > 1e-3f) fail("test set '{}': the recordings run at 60 Hz, the database at {:g} Hz", name, fps);
    return recorded_test_set(name, recording, RecordedControlOptions::for_simulation(sim));
  }
  return scripted_test_set(name, sim, fps);
}

AugmentResult augment_with_config(const MotionDatabase& source, const Config& config) {
  AugmentOptions ao = config.augment;
  ao.threads = config.threads;
  AugmentResult r = augment_database(source, ao);
  store_normalisation(r.database, config, "augment");
  return r;
}

AugmentSummary augment_file_with_config(const MotionDatabase& source, const Config& config, const std::string& path) {
  AugmentOptions ao = config.augment;
  ao.threads = config.threads;
  return augment_to_file(source, ao, path);
}

}  // namespace trajaug
