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

}  // namespace
}  // namespace trajaug
