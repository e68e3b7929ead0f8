#include "models/mann.h"

#include <cmath>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {

constexpr char kMagic[4] = {'T', 'A', 'M', 'N'};
constexpr uint32_t kVersion = 2;  // 2: gait_amplitude

void put_matrix(BinaryWriter& w, const Eigen::MatrixXf& m) {
  w.put<uint32_t>(static_cast<uint32_t>(m.rows()));
  w.put<uint32_t>(static_cast<uint32_t>(m.cols()));
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> r = m;
  w.put_bytes(r.data(), sizeof(float) * static_cast<size_t>(r.size()));
}
Eigen::MatrixXf get_matrix(BinaryReader& r, const char* what) {
  const uint32_t rows = r.get<uint32_t>(what), cols = r.get<uint32_t>(what);
  if (rows > 65536 || cols > 65536) fail("{}: corrupt: {} is {} x {}", r.source(), what, rows, cols);
  std::vector<float> v;
  r.get_array(v, static_cast<size_t>(rows) * cols, what);
  return Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), rows, cols);
}
void put_vector(BinaryWriter& w, const Eigen::VectorXf& v) {
  w.put<uint32_t>(static_cast<uint32_t>(v.size()));
  w.put_bytes(v.data(), sizeof(float) * static_cast<size_t>(v.size()));
}
Eigen::VectorXf get_vector(BinaryReader& r, const char* what) {
  const uint32_t n = r.get<uint32_t>(what);
  if (n > 1u << 24) fail("{}: corrupt: {} has {} values", r.source(), what, n);
  std::vector<float> v;
  r.get_array(v, n, what);
  return Eigen::Map<Eigen::VectorXf>(v.data(), n);
}
template <typename T>
void put_ints(BinaryWriter& w, const std::vector<T>& v) {
  w.put<uint32_t>(static_cast<uint32_t>(v.size()));
  for (T x : v) w.put<int32_t>(static_cast<int32_t>(x));
}
std::vector<int> get_ints(BinaryReader& r, const char* what) {
  const uint32_t n = r.get<uint32_t>(what);
  if (n > 4096) fail("{}: corrupt: {} has {} values", r.source(), what, n);
  std::vector<int> v;
  for (uint32_t i = 0; i < n; ++i) v.push_back(r.get<int32_t>(what));
  return v;
}
// o_j[out] = sum_e alpha_je (W_e v_j + b_e) for n inputs j, W_e column-major
// [out x in]: axpy form (vectorises without reassociating sums), compiled for
// AVX-512, AVX2 and baseline x86-64 and picked at load time. Each group of four
// columns is applied to all n inputs while it is in cache, so the weights
// stream through once for the n (20 MB for the paper's shape: more than many
// a last-level cache). Every o_j gets the same operations in the same order
// whatever n is, so a batch's outputs are one input's bit for bit.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define TRAJAUG_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define TRAJAUG_CLONES
#endif
TRAJAUG_CLONES void blend_layer(int experts, int out, int in, const float* const* w, const float* const* b, int n,
                                const float* alpha, const float* const* v, float* const* o) {
  for (int j = 0; j < n; ++j) {
    for (int r = 0; r < out; ++r) o[j][r] = 0.0f;
  }
  for (int e = 0; e < experts; ++e) {
    const float* __restrict we = w[e];
    const float* __restrict be = b[e];
    for (int j = 0; j < n; ++j) {
      const float a = alpha[j * experts + e];
      float* __restrict oj = o[j];
      for (int r = 0; r < out; ++r) oj[r] += a * be[r];
    }
    int i = 0;
    for (; i + 4 <= in; i += 4) {  // four columns per pass over each o_j
      const float* __restrict c0 = we + static_cast<size_t>(i) * out;
      const float* __restrict c1 = c0 + out;
      const float* __restrict c2 = c1 + out;
      const float* __restrict c3 = c2 + out;
      for (int j = 0; j < n; ++j) {
        const float a = alpha[j * experts + e];
        const float* vj = v[j];
        const float s0 = a * vj[i], s1 = a * vj[i + 1], s2 = a * vj[i + 2], s3 = a * vj[i + 3];
        float* __restrict oj = o[j];
        for (int r = 0; r < out; ++r) oj[r] += (s0 * c0[r] + s1 * c1[r]) + (s2 * c2[r] + s3 * c3[r]);
      }
    }
    for (; i < in; ++i) {
      const float* __restrict col = we + static_cast<size_t>(i) * out;
      for (int j = 0; j < n; ++j) {
        const float s = alpha[j * experts + e] * v[j][i];
        float* __restrict oj = o[j];
        for (int r = 0; r < out; ++r) oj[r] += s * col[r];
      }
    }
  }
}

void check(const Eigen::MatrixXf& m, int rows, int cols, const char* what) {
  if (m.rows() != rows || m.cols() != cols) fail("mann: {} is {} x {}, expected {} x {}", what, m.rows(), m.cols(), rows, cols);
  if (!m.allFinite()) fail("mann: {} has a non-finite value", what);
}

}  // namespace

void MannNet::validate() const {
  const MannLayout& l = layout;
  if (l.bones < 2 || l.channels < 1 || l.contacts < 0) fail("mann: layout of {} bones, {} channels", l.bones, l.channels);
  if (static_cast<int>(skeleton_parents.size()) != l.bones || static_cast<int>(bone_lengths.size()) != l.bones ||
      static_cast<int>(contact_bones.size()) != l.contacts) {
    fail("mann: skeleton data does not fit {} bones and {} contacts", l.bones, l.contacts);
  }
  for (int j = 1; j < l.bones; ++j) {
    if (skeleton_parents[j] < 0 || skeleton_parents[j] >= j) fail("mann: bone {} has parent {}", j, skeleton_parents[j]);
  }
  if (experts < 1 || weights.empty() || weights.size() != biases.size()) fail("mann: {} experts, {} layers", experts, weights.size());
  check(gating_w0, static_cast<int>(gating_b0.size()), l.g_size(), "gating layer 0");
  check(gating_w1, experts, static_cast<int>(gating_b0.size()), "gating layer 1");
  check(gating_b1, experts, 1, "gating bias 1");
  int in = l.x_size();
  for (size_t k = 0; k < weights.size(); ++k) {
    if (static_cast<int>(weights[k].size()) != experts || static_cast<int>(biases[k].size()) != experts) {
      fail("mann: layer {} has {} experts, expected {}", k, weights[k].size(), experts);
    }
    const int out = static_cast<int>(weights[k][0].rows());
    for (int e = 0; e < experts; ++e) {
      check(weights[k][e], out, in, "a motion layer");
      check(biases[k][e], out, 1, "a motion bias");
    }
    in = out;
  }
  if (in != l.y_size()) fail("mann: the last layer gives {} outputs, the layout needs {}", in, l.y_size());
  check(x_mean, l.x_size(), 1, "input mean");
  check(x_std, l.x_size(), 1, "input std");
  check(g_mean, l.g_size(), 1, "gating mean");
  check(g_std, l.g_size(), 1, "gating std");
  if (static_cast<int>(gait_amplitude.size()) != MannLayout::kGaitClasses * l.channels) {
    fail("mann: {} gait amplitudes, expected {} ({} gait classes x {} channels)", gait_amplitude.size(),
         MannLayout::kGaitClasses * l.channels, MannLayout::kGaitClasses, l.channels);
  }
  for (float a : gait_amplitude) {
    if (!std::isfinite(a) || a < 0.0f) fail("mann: a gait amplitude of {}: expected finite and >= 0", a);
  }
  check(y_mean, l.y_size(), 1, "output mean");
  check(y_std, l.y_size(), 1, "output std");
  if ((x_std.array() <= 0.0f).any() || (g_std.array() <= 0.0f).any()) fail("mann: an input std is not positive");
}

void MannNet::evaluate(const float* x, const float* g, float* y, std::vector<float>* alpha_out) const {
  evaluate_batch(1, &x, &g, &y, &alpha_out);
}

void MannNet::evaluate_batch(int n, const float* const* x, const float* const* g, float* const* y,
                             std::vector<float>* const* alpha_out) const {
  if (n <= 0) return;
  const MannLayout& l = layout;
  std::vector<float> alpha(static_cast<size_t>(n) * experts);
  std::vector<Eigen::VectorXf> v(static_cast<size_t>(n)), o(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    const Eigen::VectorXf gn = (Eigen::Map<const Eigen::VectorXf>(g[j], l.g_size()) - g_mean).cwiseQuotient(g_std);
    Eigen::VectorXf h = gating_w0 * gn + gating_b0;
    h = h.unaryExpr([](float t) { return t > 0.0f ? t : std::expm1(t); });
    Eigen::VectorXf a = gating_w1 * h + gating_b1;
    a = (a.array() - a.maxCoeff()).exp();
    a /= a.sum();
    std::copy(a.data(), a.data() + experts, alpha.data() + static_cast<size_t>(j) * experts);
    v[j] = (Eigen::Map<const Eigen::VectorXf>(x[j], l.x_size()) - x_mean).cwiseQuotient(x_std);
  }
  std::vector<const float*> w(experts), b(experts), vp(static_cast<size_t>(n));
  std::vector<float*> op(static_cast<size_t>(n));
  for (size_t k = 0; k < weights.size(); ++k) {
    const int out = static_cast<int>(weights[k][0].rows()), in = static_cast<int>(weights[k][0].cols());
    for (int e = 0; e < experts; ++e) {
      w[e] = weights[k][e].data();
      b[e] = biases[k][e].data();
    }
    for (int j = 0; j < n; ++j) {
      o[j].resize(out);
      vp[j] = v[j].data();
      op[j] = o[j].data();
    }
    blend_layer(experts, out, in, w.data(), b.data(), n, alpha.data(), vp.data(), op.data());
    for (int j = 0; j < n; ++j) {
      if (k + 1 < weights.size()) o[j] = o[j].unaryExpr([](float t) { return t > 0.0f ? t : std::expm1(t); });
      std::swap(v[j], o[j]);
    }
  }
  for (int j = 0; j < n; ++j) {
    Eigen::Map<Eigen::VectorXf>(y[j], l.y_size()) = v[j].cwiseProduct(y_std) + y_mean;
    if (alpha_out[j]) alpha_out[j]->assign(alpha.begin() + j * experts, alpha.begin() + (j + 1) * experts);
  }
}

void write_mann(const std::string& path, const MannNet& n) {
  n.validate();
  BinaryWriter w;
  w.put<int32_t>(n.layout.bones);
  w.put<int32_t>(n.layout.channels);
  w.put<int32_t>(n.layout.contacts);
  w.put<float>(n.fps);
  put_ints(w, n.skeleton_parents);
  put_ints(w, n.contact_bones);
  put_vector(w, Eigen::Map<const Eigen::VectorXf>(n.bone_lengths.data(), n.bone_lengths.size()));
  w.put<int32_t>(n.experts);
  put_matrix(w, n.gating_w0);
  put_vector(w, n.gating_b0);
  put_matrix(w, n.gating_w1);
  put_vector(w, n.gating_b1);
  w.put<uint32_t>(static_cast<uint32_t>(n.weights.size()));
  for (size_t k = 0; k < n.weights.size(); ++k) {
    for (int e = 0; e < n.experts; ++e) {
      put_matrix(w, n.weights[k][e]);
      put_vector(w, n.biases[k][e]);
    }
  }
  for (const Eigen::VectorXf* v : {&n.x_mean, &n.x_std, &n.g_mean, &n.g_std, &n.y_mean, &n.y_std}) put_vector(w, *v);
  put_vector(w, Eigen::Map<const Eigen::VectorXf>(n.gait_amplitude.data(), n.gait_amplitude.size()));
  write_framed_file(path, kMagic, kVersion, w.bytes());
}

MannNet read_mann(const std::string& path) {
  const std::vector<uint8_t> body = read_framed_file(path, kMagic, "trajaug MANN network", kVersion, kVersion, nullptr,
                                                     int64_t{4} << 30);
  BinaryReader r(body.data(), body.size(), path);
  MannNet n;
  n.layout.bones = r.get<int32_t>("bones");
  n.layout.channels = r.get<int32_t>("channels");
  n.layout.contacts = r.get<int32_t>("contacts");
  n.fps = r.get<float>("fps");
  n.skeleton_parents = get_ints(r, "parents");
  n.contact_bones = get_ints(r, "contact bones");
  const Eigen::VectorXf lengths = get_vector(r, "bone lengths");
  n.bone_lengths.assign(lengths.data(), lengths.data() + lengths.size());
  n.experts = r.get<int32_t>("experts");
  if (n.experts < 1 || n.experts > 1024) fail("{}: corrupt: {} experts", path, n.experts);
  n.gating_w0 = get_matrix(r, "gating weights");
  n.gating_b0 = get_vector(r, "gating bias");
  n.gating_w1 = get_matrix(r, "gating weights");
  n.gating_b1 = get_vector(r, "gating bias");
  const uint32_t layers = r.get<uint32_t>("layer count");
  if (layers < 1 || layers > 64) fail("{}: corrupt: {} layers", path, layers);
  n.weights.resize(layers);
  n.biases.resize(layers);
  for (uint32_t k = 0; k < layers; ++k) {
    for (int e = 0; e < n.experts; ++e) {
      n.weights[k].push_back(get_matrix(r, "motion weights"));
      n.biases[k].push_back(get_vector(r, "motion bias"));
    }
  }
  for (Eigen::VectorXf* v : {&n.x_mean, &n.x_std, &n.g_mean, &n.g_std, &n.y_mean, &n.y_std}) *v = get_vector(r, "normalisation");
  const Eigen::VectorXf amp = get_vector(r, "gait amplitudes");
  n.gait_amplitude.assign(amp.data(), amp.data() + amp.size());
  if (r.remaining() != 0) fail("{}: corrupt: {} trailing bytes", path, r.remaining());
  try {
    n.validate();
  } catch (const Error& e) {
    fail("{}: {}", path, e.what());
  }
  return n;
}

}  // namespace trajaug
