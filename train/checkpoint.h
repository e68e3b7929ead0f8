#pragma once
// Training checkpoints (.ckpt): everything a run needs to continue so that N
// straight steps and N/2 + resume + N/2 give the same bytes: the flat
// parameters, the optimizer state, the step, the batch RNG state, the
// normalisation buffers and the loss log so far. The options signature lets a
// resume refuse a checkpoint written under other settings.
//
//   char[4] "TACK", uint32 version, uint64 body size, body, uint32 CRC-32
//   (motion/file_io.h framing; written atomically; layout in docs/FORMATS.md).

#include <cstdint>
#include <string>
#include <vector>

#include "train/optimizer.h"

namespace trajaug {

constexpr uint32_t kCheckpointVersion = 1;

struct NamedBuffer {
  std::string name;
  std::vector<float> values;
};

struct Checkpoint {
  std::string network;    // what was trained, e.g. "decompressor"
  std::string signature;  // the options it was trained with (text)
  int64_t step = 0;       // iterations done
  std::string rng_state;  // trajaug::Random::state()
  std::vector<float> parameters;
  OptimizerKind optimizer = OptimizerKind::kRAdam;
  OptimizerState optimizer_state;
  std::vector<NamedBuffer> buffers;
  std::vector<std::string> log_columns;  // loss log: names of the values per row
  std::vector<float> log;                // rows of log_columns.size() values
};

void save_checkpoint(const std::string& path, const Checkpoint& c);
Checkpoint load_checkpoint(const std::string& path);

}  // namespace trajaug
