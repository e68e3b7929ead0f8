#pragma once
// Which kernels OpenBLAS runs the training's matrix products with, and a
// warning when the environment pins ones this CPU outgrows: OpenBLAS reads
// OPENBLAS_CORETYPE once, when it is loaded, so a variable set for another
// machine (e.g. Haswell on an AVX-512 host) silently costs 1.4-1.8x on every
// product (docs/PERFORMANCE.md, "The BLAS kernels").

#include <optional>
#include <string>

namespace trajaug {

// The warning for these facts, or none: `core` is the kernel family OpenBLAS
// reports (openblas_get_corename), `pinned` the value of OPENBLAS_CORETYPE
// (empty: unset), `cpu_has_avx512` whether this CPU runs AVX-512 F/BW/DQ/VL.
// None when the variable is unset, when the CPU has no AVX-512, or when the
// core already is an AVX-512 one.
std::optional<std::string> blas_kernel_warning(const std::string& core, const std::string& pinned,
                                               bool cpu_has_avx512);

// The same for this process: none when no OpenBLAS is loaded (a build
// without LibTorch, or another BLAS).
std::optional<std::string> blas_kernel_warning();

// oneDNN's name for the instruction set of its 2.x API value (dnnl_cpu_isa_t),
// or the value in hex when it has none.
std::string onednn_isa_name(unsigned value);

// What decides a training run's bytes besides its seed, config and thread
// count, as one line: the CPU's model name, OpenBLAS's kernel family (and
// OPENBLAS_CORETYPE when set) and the instruction set oneDNN runs, e.g.
// "cpu AMD EPYC (family 26, model 2); OpenBLAS Haswell
// (OPENBLAS_CORETYPE=Haswell); oneDNN avx512_core_bf16". A library that is not
// loaded reads "none".
std::string compute_kernels_summary();

}  // namespace trajaug
