// The warning for BLAS kernels pinned below what the CPU runs.

#include <gtest/gtest.h>

#include <string>

#include "commands/blas_kernels.h"

namespace trajaug {
namespace {

TEST(BlasKernels, WarnsWhenTheEnvironmentPinsAvx2KernelsOnAnAvx512Cpu) {
  const auto w = blas_kernel_warning("Haswell", "Haswell", true);
  ASSERT_TRUE(w.has_value());
  EXPECT_NE(w->find("Haswell kernels"), std::string::npos) << *w;
  EXPECT_NE(w->find("OPENBLAS_CORETYPE=Haswell"), std::string::npos) << *w;
  EXPECT_NE(w->find("AVX-512"), std::string::npos) << *w;
  // The name as OpenBLAS reports it and as the user spelled it may differ.
  EXPECT_TRUE(blas_kernel_warning("Zen", "zen", true).has_value());
  EXPECT_TRUE(blas_kernel_warning("", "Prescott", true).has_value());
}

TEST(BlasKernels, SilentWhenNothingIsPinnedTheCpuLacksAvx512OrTheCoreHasIt) {
  EXPECT_FALSE(blas_kernel_warning("Haswell", "", true).has_value());  // OpenBLAS's own choice
  EXPECT_FALSE(blas_kernel_warning("Haswell", "Haswell", false).has_value());
  EXPECT_FALSE(blas_kernel_warning("SkylakeX", "SkylakeX", true).has_value());
  EXPECT_FALSE(blas_kernel_warning("Cooperlake", "cooperlake", true).has_value());
  EXPECT_FALSE(blas_kernel_warning("SapphireRapids", "SAPPHIRERAPIDS", true).has_value());
}

TEST(BlasKernels, NamesOneDnnsInstructionSets) {
  EXPECT_EQ(onednn_isa_name(0x7), "avx2");
  EXPECT_EQ(onednn_isa_name(0x27), "avx512_core");
  EXPECT_EQ(onednn_isa_name(0xe7), "avx512_core_bf16");
  EXPECT_EQ(onednn_isa_name(0x1234), "0x1234");  // a value this table does not know
}

TEST(BlasKernels, SummaryNamesTheCpuTheBlasAndOneDnnOnOneLine) {
  const std::string s = compute_kernels_summary();
  EXPECT_EQ(s.rfind("cpu ", 0), 0u) << s;
  const size_t blas = s.find("; OpenBLAS ");
  const size_t dnnl = s.find("; oneDNN ");
  ASSERT_NE(blas, std::string::npos) << s;
  ASSERT_NE(dnnl, std::string::npos) << s;
  EXPECT_LT(blas, dnnl) << s;
  EXPECT_EQ(s.find('\n'), std::string::npos) << s;
  EXPECT_GT(dnnl, 4u + 1u) << s;  // a CPU name or "unknown" before the BLAS
}

}  // namespace
}  // namespace trajaug
