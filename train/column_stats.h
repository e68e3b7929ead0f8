#pragma once
// Normalisation statistics of training data, in double: per-column mean and
// standard deviation of a [rows x cols] block of floats at a row stride, and
// the std of the block's elements together (the reference's per-block scales).

#include <cstdint>
#include <vector>

namespace trajaug {

struct ColumnStats {
  std::vector<float> mean, std;
  float group_std = 0.0f;
};

// With `still_floor` > 0, a column whose std is not above it gets std 1 (a
// still channel stays unscaled instead of being divided by ~0).
ColumnStats column_stats(const float* data, int64_t rows, int cols, int64_t stride, double still_floor = 0.0);

}  // namespace trajaug
