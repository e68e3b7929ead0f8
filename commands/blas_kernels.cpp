// OpenBLAS's kernel family against the CPU's (commands/blas_kernels.h).

#include "commands/blas_kernels.h"

#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdlib>

#include <fmt/format.h>

namespace trajaug {

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

std::optional<std::string> blas_kernel_warning(const std::string& core, const std::string& pinned,
                                               bool cpu_has_avx512) {
  if (pinned.empty() || !cpu_has_avx512) return std::nullopt;
  // OpenBLAS's AVX-512 kernel families (0.3.21 names them so).
  static constexpr std::array<const char*, 3> kAvx512 = {"skylakex", "cooperlake", "sapphirerapids"};
  const std::string c = lower(core);
  if (std::find(kAvx512.begin(), kAvx512.end(), c) != kAvx512.end()) return std::nullopt;
  return fmt::format(
      "BLAS: OpenBLAS runs its {} kernels because OPENBLAS_CORETYPE={} is set, but this CPU has AVX-512; "
      "unset the variable (or set SkylakeX) and OpenBLAS picks its AVX-512 kernels, which ran the LMM "
      "training's matrix products 1.4-1.8x faster on such a host (docs/PERFORMANCE.md). Training bytes "
      "depend on the kernels, so compare runs made with the same ones.",
      core.empty() ? "(unnamed)" : core, pinned);
}

std::optional<std::string> blas_kernel_warning() {
  using CoreName = char* (*)();
  const auto name = reinterpret_cast<CoreName>(::dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  if (name == nullptr) return std::nullopt;
  const char* pinned = std::getenv("OPENBLAS_CORETYPE");
  bool avx512 = false;
#if defined(__x86_64__) || defined(__i386__)
  avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
#endif
  const char* core = name();
  return blas_kernel_warning(core ? core : "", pinned ? pinned : "", avx512);
}

}  // namespace trajaug
