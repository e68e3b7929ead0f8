// OpenBLAS's kernel family against the CPU's (commands/blas_kernels.h).

#include "commands/blas_kernels.h"

#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdlib>
#include <fstream>

#include <fmt/format.h>

namespace trajaug {

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// OpenBLAS's kernel family as it reports it (openblas_get_corename), or none
// when no OpenBLAS is loaded.
std::optional<std::string> openblas_core() {
  using CoreName = char* (*)();
  const auto corename = reinterpret_cast<CoreName>(::dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  if (corename == nullptr) return std::nullopt;
  const char* core = corename();
  return std::string(core ? core : "");
}

// OPENBLAS_CORETYPE, empty when unset.
std::string pinned_core() {
  const char* pinned = std::getenv("OPENBLAS_CORETYPE");
  return pinned ? pinned : "";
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
  const std::optional<std::string> core = openblas_core();
  if (!core) return std::nullopt;
  bool avx512 = false;
#if defined(__x86_64__) || defined(__i386__)
  avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
#endif
  return blas_kernel_warning(*core, pinned_core(), avx512);
}

std::string onednn_isa_name(unsigned value) {
  // dnnl_cpu_isa_t as oneDNN 2.x (libdnnl.so.2, LibTorch 1.13's) numbers it.
  switch (value) {
    case 0x0: return "all";
    case 0x1: return "sse41";
    case 0x3: return "avx";
    case 0x7: return "avx2";
    case 0xf: return "avx512_mic";
    case 0x1f: return "avx512_mic_4ops";
    case 0x27: return "avx512_core";
    case 0x67: return "avx512_core_vnni";
    case 0xe7: return "avx512_core_bf16";
    case 0x3e7: return "avx512_core_amx";
    case 0x407: return "avx2_vnni";
    default: return fmt::format("0x{:x}", value);
  }
}

std::string compute_kernels_summary() {
  // The first processor's model name, family and model (a VM may show only
  // "AMD EPYC"; the family tells Zen 2 (23) from Zen 5 (26)).
  std::string name, family, model;
  std::ifstream info("/proc/cpuinfo");
  for (std::string line; std::getline(info, line) && !line.empty();) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon);
    key.erase(key.find_last_not_of(" \t") + 1);
    const size_t b = line.find_first_not_of(" \t", colon + 1);
    const std::string value = b == std::string::npos ? "" : line.substr(b);
    if (key == "model name") name = value;
    if (key == "cpu family") family = value;
    if (key == "model") model = value;
  }
  std::string cpu = name.empty() ? "unknown" : name;
  if (!family.empty()) cpu += fmt::format(" (family {}, model {})", family, model.empty() ? "?" : model);
  std::string blas = "none";
  if (const std::optional<std::string> core = openblas_core()) {
    blas = core->empty() ? "(unnamed)" : *core;
    if (const std::string pinned = pinned_core(); !pinned.empty()) blas += fmt::format(" (OPENBLAS_CORETYPE={})", pinned);
  }
  std::string dnnl = "none";
  using EffectiveIsa = int (*)();
  if (const auto isa = reinterpret_cast<EffectiveIsa>(::dlsym(RTLD_DEFAULT, "dnnl_get_effective_cpu_isa"))) {
    dnnl = onednn_isa_name(static_cast<unsigned>(isa()));
  }
  return fmt::format("cpu {}; OpenBLAS {}; oneDNN {}", cpu, blas, dnnl);
}

}  // namespace trajaug
