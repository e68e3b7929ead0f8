#include "models/nnet.h"

#include <cmath>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {
constexpr int64_t kMaxFile = int64_t{1} << 31;
constexpr int32_t kMaxWidth = 1 << 16;

Eigen::VectorXf read_vector(BinaryReader& r, const char* what) {
  const int32_t n = r.get<int32_t>(what);
  if (n <= 0 || n > kMaxWidth) fail("{}: corrupt: {} has size {}", r.source(), what, n);
  std::vector<float> v;
  r.get_array(v, static_cast<size_t>(n), what);
  return Eigen::Map<Eigen::VectorXf>(v.data(), n);
}

void put_vector(BinaryWriter& w, const Eigen::VectorXf& v) {
  w.put<int32_t>(static_cast<int32_t>(v.size()));
  w.put_bytes(v.data(), static_cast<size_t>(v.size()) * sizeof(float));
}

void check_finite(const float* p, size_t n, const std::string& what) {
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(p[i])) fail("{}: value {} is not finite", what, i);
  }
}
}  // namespace

void FlatNet::validate() const {
  if (layers.empty()) fail("network: no layers");
  if (input_std.size() != input_mean.size() || output_std.size() != output_mean.size()) {
    fail("network: mean and std sizes differ");
  }
  int width = inputs();
  for (size_t l = 0; l < layers.size(); ++l) {
    const FlatLayer& L = layers[l];
    if (L.weight.rows() != width) fail("network: layer {} takes {} inputs, the previous layer gives {}", l, L.weight.rows(), width);
    if (L.bias.size() != L.weight.cols()) fail("network: layer {} bias has {} values for {} outputs", l, L.bias.size(), L.weight.cols());
    check_finite(L.weight.data(), static_cast<size_t>(L.weight.size()), fmt::format("network: layer {} weights", l));
    check_finite(L.bias.data(), static_cast<size_t>(L.bias.size()), fmt::format("network: layer {} bias", l));
    width = static_cast<int>(L.weight.cols());
  }
  if (width != outputs()) fail("network: the last layer gives {} outputs, the output mean has {}", width, outputs());
  for (const Eigen::VectorXf* v : {&input_mean, &input_std, &output_mean, &output_std}) {
    check_finite(v->data(), static_cast<size_t>(v->size()), "network: normalisation");
  }
  for (int i = 0; i < input_std.size(); ++i) {
    if (!(input_std[i] != 0.0f)) fail("network: input std {} is zero", i);
  }
}

void FlatNet::evaluate(const float* in, float* out, std::vector<Eigen::VectorXf>& scratch) const {
  scratch.resize(layers.size() + 1);
  scratch[0] = (Eigen::Map<const Eigen::VectorXf>(in, inputs()) - input_mean).cwiseQuotient(input_std);
  for (size_t l = 0; l < layers.size(); ++l) {
    scratch[l + 1].noalias() = layers[l].weight.transpose() * scratch[l];
    scratch[l + 1] += layers[l].bias;
    if (l + 1 < layers.size()) scratch[l + 1] = scratch[l + 1].cwiseMax(0.0f);  // ReLU
  }
  Eigen::Map<Eigen::VectorXf>(out, outputs()) = scratch.back().cwiseProduct(output_std) + output_mean;
}

FlatNet read_nnet(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxFile);
  BinaryReader r(bytes.data(), bytes.size(), path);
  FlatNet net;
  net.input_mean = read_vector(r, "input mean");
  net.input_std = read_vector(r, "input std");
  net.output_mean = read_vector(r, "output mean");
  net.output_std = read_vector(r, "output std");
  const int32_t nlayers = r.get<int32_t>("layer count");
  if (nlayers <= 0 || nlayers > 64) fail("{}: corrupt: {} layers", path, nlayers);
  for (int32_t l = 0; l < nlayers; ++l) {
    FlatLayer L;
    const int32_t rows = r.get<int32_t>("weight rows"), cols = r.get<int32_t>("weight cols");
    if (rows <= 0 || cols <= 0 || rows > kMaxWidth || cols > kMaxWidth) fail("{}: corrupt: layer {} is {} x {}", path, l, rows, cols);
    std::vector<float> w;
    r.get_array(w, static_cast<size_t>(rows) * cols, "weights");
    L.weight = Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(w.data(), rows, cols);
    L.bias = read_vector(r, "bias");
    net.layers.push_back(std::move(L));
  }
  if (r.remaining() != 0) fail("{}: corrupt: {} unexpected bytes after the last layer", path, r.remaining());
  try {
    net.validate();
  } catch (const Error& e) {
    fail("{}: {}", path, e.what());
  }
  return net;
}

void write_nnet(const std::string& path, const FlatNet& net) {
  net.validate();
  BinaryWriter w;
  put_vector(w, net.input_mean);
  put_vector(w, net.input_std);
  put_vector(w, net.output_mean);
  put_vector(w, net.output_std);
  w.put<int32_t>(static_cast<int32_t>(net.layers.size()));
  for (const FlatLayer& L : net.layers) {
    w.put<int32_t>(static_cast<int32_t>(L.weight.rows()));
    w.put<int32_t>(static_cast<int32_t>(L.weight.cols()));
    w.put_bytes(L.weight.data(), static_cast<size_t>(L.weight.size()) * sizeof(float));
    put_vector(w, L.bias);
  }
  write_file_atomic(path, w.bytes().data(), w.bytes().size());
}

namespace {
void read_matrix(BinaryReader& r, int* frames, int* dims, std::vector<float>& values, const char* what) {
  const uint32_t f = r.get<uint32_t>(what), d = r.get<uint32_t>(what);
  if (d == 0 || d > static_cast<uint32_t>(kMaxWidth) || f > (1u << 28)) fail("{}: corrupt: {} is {} x {}", r.source(), what, f, d);
  r.get_array(values, static_cast<size_t>(f) * d, what);
  check_finite(values.data(), values.size(), r.source() + ": " + what);
  *frames = static_cast<int>(f);
  *dims = static_cast<int>(d);
}
}  // namespace

HoldenFeatures read_holden_features(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxFile);
  BinaryReader r(bytes.data(), bytes.size(), path);
  HoldenFeatures f;
  read_matrix(r, &f.frames, &f.dims, f.values, "features");
  for (std::vector<float>* v : {&f.offset, &f.scale}) {
    const uint32_t n = r.get<uint32_t>("normalisation size");
    if (n != static_cast<uint32_t>(f.dims)) fail("{}: corrupt: normalisation of {} for {} features", path, n, f.dims);
    r.get_array(*v, n, "normalisation");
    check_finite(v->data(), v->size(), path + ": normalisation");
  }
  if (r.remaining() != 0) fail("{}: corrupt: {} unexpected bytes at the end", path, r.remaining());
  return f;
}

void write_holden_features(const std::string& path, const HoldenFeatures& f) {
  if (f.values.size() != static_cast<size_t>(f.frames) * f.dims || f.offset.size() != static_cast<size_t>(f.dims) ||
      f.scale.size() != static_cast<size_t>(f.dims)) {
    fail("{}: features sizes do not match {} x {}", path, f.frames, f.dims);
  }
  BinaryWriter w;
  w.put<uint32_t>(static_cast<uint32_t>(f.frames));
  w.put<uint32_t>(static_cast<uint32_t>(f.dims));
  w.put_array(f.values);
  w.put<uint32_t>(static_cast<uint32_t>(f.dims));
  w.put_array(f.offset);
  w.put<uint32_t>(static_cast<uint32_t>(f.dims));
  w.put_array(f.scale);
  write_file_atomic(path, w.bytes().data(), w.bytes().size());
}

HoldenLatent read_holden_latent(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxFile);
  BinaryReader r(bytes.data(), bytes.size(), path);
  HoldenLatent l;
  read_matrix(r, &l.frames, &l.dims, l.values, "latent");
  if (r.remaining() != 0) fail("{}: corrupt: {} unexpected bytes at the end", path, r.remaining());
  return l;
}

void write_holden_latent(const std::string& path, const HoldenLatent& l) {
  if (l.values.size() != static_cast<size_t>(l.frames) * l.dims) fail("{}: latent sizes do not match {} x {}", path, l.frames, l.dims);
  BinaryWriter w;
  w.put<uint32_t>(static_cast<uint32_t>(l.frames));
  w.put<uint32_t>(static_cast<uint32_t>(l.dims));
  w.put_array(l.values);
  write_file_atomic(path, w.bytes().data(), w.bytes().size());
}

}  // namespace trajaug
