#include "models/lmm_architecture.h"

#include "motion/error.h"

namespace trajaug {

LmmArchitecture LmmArchitecture::preset(const std::string& name, int width) {
  auto layers = [width](int n) { return std::vector<int>(static_cast<size_t>(n), width); };
  LmmArchitecture a;
  if (name == "paper") {
    a.compressor = layers(5);
    a.decompressor = layers(3);
    a.stepper = layers(4);
    a.projector = layers(6);
  } else if (name == "holden") {
    a.compressor = layers(3);
    a.decompressor = layers(1);
    a.stepper = layers(2);
    a.projector = layers(4);
  } else {
    fail("lmm: preset '{}' is not one of paper, holden", name);
  }
  return a;
}

}  // namespace trajaug
