#pragma once
// The pieces that a subcommand and `reproduce`'s stage of the same name share,
// so the two paths cannot drift apart: a database saved with its
// motion-matching normalisation, a test set chosen by name, an augmented
// database.

#include <string>

#include "augment/synthesis.h"
#include "eval/test_sets.h"
#include "motion/database.h"

namespace trajaug {

struct Config;

// Throws Error when the folder `path` is to be written in does not exist.
void ensure_parent_dir(const std::string& path);

// Stores the motion-matching feature normalisation of `config` in `db` (a
// capture without the variety to normalise, e.g. one still pose, is kept
// without it and `what` is named in a warning) and saves it to `path`.
void save_with_normalisation(const std::string& path, MotionDatabase& db, const Config& config, const std::string& what);

// The test set `name` at `fps` (the database's rate; the recordings are 60 Hz
// only): a scripted set (walk, strafe, run), a recorded one cut from the
// simulation_*.bin `recording`, or a user set FILE.csv recorded at `file_fps`
// (0: taken to be the database's). Throws Error for a wrong name or file.
TestSet choose_test_set(const Config& config, const std::string& name, const std::string& recording, float fps,
                        float file_fps = 0.0f);

// The config's augmentation of `source` on config.threads workers, with its
// normalisation stored (save it with save_augmented or save_tadb).
AugmentResult augment_with_config(const MotionDatabase& source, const Config& config);
// The same streamed to PATH (augment/synthesis.h augment_to_file): the bytes
// augment_with_config + save_augmented would write, in bounded memory.
AugmentSummary augment_file_with_config(const MotionDatabase& source, const Config& config, const std::string& path);

}  // namespace trajaug
