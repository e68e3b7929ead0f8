#pragma once
// The portable random source of every stage (procedural capture, controls,
// augmentation): std::mt19937_64 is specified
// bit-for-bit by the standard, the std:: distributions are not, so the uniform
// draws are made here and the same seed gives the same bytes on any library.

#include <cmath>
#include <cstdint>
#include <random>
#include <sstream>
#include <string>

namespace trajaug {

class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}
  // Uniform in [0, 1).
  double uniform() { return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int index(int n) { return static_cast<int>(uniform() * n) % n; }
  bool chance(double p) { return uniform() < p; }
  // Standard normal (Box-Muller on two uniforms; no cached second value, so
  // the state is the engine's alone).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // The engine state in the standard's portable text form (for checkpoints).
  std::string state() const {
    std::ostringstream out;
    out << engine_;
    return out.str();
  }
  // Returns false (and leaves the engine alone) when `s` is not such a state.
  bool set_state(const std::string& s) {
    std::istringstream in(s);
    std::mt19937_64 e;
    in >> e;
    if (in.fail()) return false;
    engine_ = e;
    return true;
  }

 private:
  std::mt19937_64 engine_;
};

// Mixes a seed with a stream number (splitmix64), for independent per-take streams.
inline uint64_t mix_seed(uint64_t seed, uint64_t stream) {
  uint64_t z = seed + 0x9E3779B97F4A7C15ull * (stream + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace trajaug
