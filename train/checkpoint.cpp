#include "train/checkpoint.h"

#include <cmath>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {

constexpr char kMagic[4] = {'T', 'A', 'C', 'K'};
constexpr int64_t kMaxFile = int64_t{8} << 30;
constexpr uint32_t kMaxCount = 1u << 31;

void put_floats(BinaryWriter& w, const std::vector<float>& v) {
  w.put<uint64_t>(v.size());
  w.put_array(v);
}

std::vector<float> get_floats(BinaryReader& r, const char* what) {
  const uint64_t n = r.get<uint64_t>(what);
  if (n > kMaxCount) fail("{}: corrupt: {} has {} values", r.source(), what, n);
  std::vector<float> v;
  r.get_array(v, static_cast<size_t>(n), what);
  return v;
}

}  // namespace

void save_checkpoint(const std::string& path, const Checkpoint& c) {
  if (!c.log_columns.empty() && c.log.size() % c.log_columns.size() != 0) {
    fail("{}: the loss log has {} values, not a multiple of its {} columns", path, c.log.size(), c.log_columns.size());
  }
  BinaryWriter w;
  w.put_string(c.network);
  w.put_string(c.signature);
  w.put<int64_t>(c.step);
  w.put_string(c.rng_state);
  put_floats(w, c.parameters);
  w.put<uint32_t>(static_cast<uint32_t>(c.optimizer));
  w.put<int64_t>(c.optimizer_state.step);
  put_floats(w, c.optimizer_state.m);
  put_floats(w, c.optimizer_state.v);
  put_floats(w, c.optimizer_state.vmax);
  w.put<uint32_t>(static_cast<uint32_t>(c.buffers.size()));
  for (const NamedBuffer& b : c.buffers) {
    w.put_string(b.name);
    put_floats(w, b.values);
  }
  w.put<uint32_t>(static_cast<uint32_t>(c.log_columns.size()));
  for (const std::string& s : c.log_columns) w.put_string(s);
  put_floats(w, c.log);
  write_framed_file(path, kMagic, kCheckpointVersion, w.bytes());
}

Checkpoint load_checkpoint(const std::string& path) {
  const std::vector<uint8_t> body =
      read_framed_file(path, kMagic, "trajaug checkpoint", kCheckpointVersion, kCheckpointVersion, nullptr, kMaxFile);
  BinaryReader r(body.data(), body.size(), path);
  Checkpoint c;
  c.network = r.get_string("network");
  c.signature = r.get_string("signature");
  c.step = r.get<int64_t>("step");
  c.rng_state = r.get_string("rng state");
  c.parameters = get_floats(r, "parameters");
  const uint32_t kind = r.get<uint32_t>("optimizer");
  if (kind > static_cast<uint32_t>(OptimizerKind::kRAdam)) fail("{}: corrupt: optimizer kind {}", path, kind);
  c.optimizer = static_cast<OptimizerKind>(kind);
  c.optimizer_state.step = r.get<int64_t>("optimizer step");
  c.optimizer_state.m = get_floats(r, "first moments");
  c.optimizer_state.v = get_floats(r, "second moments");
  c.optimizer_state.vmax = get_floats(r, "max second moments");
  const uint32_t nb = r.get<uint32_t>("buffer count");
  if (nb > 1024) fail("{}: corrupt: {} buffers", path, nb);
  for (uint32_t i = 0; i < nb; ++i) {
    NamedBuffer b;
    b.name = r.get_string("buffer name");
    b.values = get_floats(r, "buffer");
    c.buffers.push_back(std::move(b));
  }
  const uint32_t nc = r.get<uint32_t>("log column count");
  if (nc > 1024) fail("{}: corrupt: {} log columns", path, nc);
  for (uint32_t i = 0; i < nc; ++i) c.log_columns.push_back(r.get_string("log column"));
  c.log = get_floats(r, "loss log");
  if (r.remaining() != 0) fail("{}: corrupt: {} unread bytes after the loss log", path, r.remaining());
  if (c.step < 0 || c.optimizer_state.step < 0) fail("{}: corrupt: negative step", path);
  if (nc > 0 && c.log.size() % nc != 0) fail("{}: corrupt: the loss log is not whole rows", path);
  for (float x : c.parameters) {
    if (!std::isfinite(x)) fail("{}: a parameter is not finite", path);
  }
  return c;
}

}  // namespace trajaug
