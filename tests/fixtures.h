#pragma once
// Fixtures the test suites share:
//  - where the test data lives: the repository's data/ (the recorded human
//    steering, always there) and ../shared (the reference LMM nets and the Xia
//    captures, which are not in the repository: a test that needs them skips,
//    saying so, when the folder is absent);
//  - the procedural capture imported as a database, the suites' usual source.
// (A MANN net of random weights: tests/mann_fixture.h.)
// Header-only; every function is inline, so a suite that includes this header
// links only what it calls.

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "motion/database.h"
#include "motion/database_builder.h"
#include "motion/synth/synth_capture.h"

namespace trajaug::test_fixture {

// ---- test data

#ifdef TRAJAUG_SOURCE_DIR
// The recording `name` (simulation_walk.bin, simulation_run.bin) of Holden's
// demo, committed in data/holden-lmm/.
inline std::string recording(const std::string& name) {
  return std::string(TRAJAUG_SOURCE_DIR) + "/data/holden-lmm/" + name;
}
#endif

#ifdef TRAJAUG_SHARED_DIR
// The shared folder: the environment variable TRAJAUG_SHARED_DIR when set
// (e.g. to a missing folder, to check that the suites skip), else ../shared
// beside the source tree.
inline std::string shared_dir() {
  const char* env = std::getenv("TRAJAUG_SHARED_DIR");
  return env && *env ? std::string(env) : std::string(TRAJAUG_SHARED_DIR);
}

// SHARED/reference/holden-lmm (the reference nets, with a trailing "/" when
// `slash`) and SHARED/reference/xia-bvh.
inline std::string reference_nets(bool slash = false) { return shared_dir() + "/reference/holden-lmm" + (slash ? "/" : ""); }
inline std::string xia_bvh(const std::string& file) { return shared_dir() + "/reference/xia-bvh/" + file; }
#endif

// Skips the current test (GTEST_SKIP: reported as skipped, with the reason)
// when SHARED/`sub` is absent. Use it as the first statement of a test body
// (or of a void helper the test calls directly, followed by a check of
// IsSkipped()).
#define TRAJAUG_SKIP_WITHOUT_SHARED(sub)                                                                   \
  do {                                                                                                     \
    const std::string trajaug_shared_path = ::trajaug::test_fixture::shared_dir() + "/" + (sub);           \
    if (!std::filesystem::exists(trajaug_shared_path)) {                                                   \
      GTEST_SKIP() << trajaug_shared_path << " is absent: this test needs the shared reference data "      \
                   << "(../shared beside the source tree, or set TRAJAUG_SHARED_DIR)";                    \
    }                                                                                                      \
  } while (0)

inline const char* const kReferenceNets = "reference/holden-lmm";
inline const char* const kXiaCaptures = "reference/xia-bvh";

// ---- golden bytes

// FNV-1a 64 of a byte string, as 16 hex digits: the golden-file checks'
// digest (independent of the library's own checksums).
template <typename Bytes>
std::string fnv1a64_hex(const Bytes& bytes) {
  uint64_t h = 14695981039346656037ull;
  for (const auto c : bytes) {
    h ^= static_cast<uint8_t>(c);
    h *= 1099511628211ull;
  }
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(h));
  return text;
}

// ---- the procedural capture

enum class Mirror { kNo, kYes };

// The procedural capture (motion/synth) of `minutes`, with a standing take of
// `standing_take_s`, from `seed`; the other SynthOptions at their defaults.
inline SynthCapture procedural_capture(double minutes, double standing_take_s, uint64_t seed = 1) {
  SynthOptions o;
  o.seed = seed;
  o.minutes = minutes;
  o.standing_take_s = standing_take_s;
  return generate_capture(o);
}

// That capture imported at 60 Hz (with mirrored copies for Mirror::kYes) on
// `threads` import threads (the bytes do not depend on them).
inline MotionDatabase procedural_database(double minutes, double standing_take_s, Mirror mirror = Mirror::kNo,
                                          uint64_t seed = 1, int threads = 1) {
  ImportOptions io;
  io.mirror = mirror == Mirror::kYes;
  io.threads = threads;
  return capture_database(procedural_capture(minutes, standing_take_s, seed), io);
}

}  // namespace trajaug::test_fixture
