#include "train/column_stats.h"

#include <algorithm>
#include <cmath>

namespace trajaug {

ColumnStats column_stats(const float* data, int64_t rows, int cols, int64_t stride, double still_floor) {
  std::vector<double> s(cols, 0.0), s2(cols, 0.0);
  for (int64_t r = 0; r < rows; ++r) {
    const float* p = data + r * stride;
    for (int c = 0; c < cols; ++c) {
      s[c] += p[c];
      s2[c] += static_cast<double>(p[c]) * p[c];
    }
  }
  ColumnStats st;
  double gs = 0.0, gs2 = 0.0;
  for (int c = 0; c < cols; ++c) {
    const double m = s[c] / rows;
    const double sd = std::sqrt(std::max(0.0, s2[c] / rows - m * m));
    st.mean.push_back(static_cast<float>(m));
    st.std.push_back(still_floor > 0.0 && !(sd > still_floor) ? 1.0f : static_cast<float>(sd));
    gs += s[c];
    gs2 += s2[c];
  }
  const double n = static_cast<double>(rows) * cols;
  st.group_std = static_cast<float>(std::sqrt(std::max(0.0, gs2 / n - (gs / n) * (gs / n))));
  return st;
}

}  // namespace trajaug
