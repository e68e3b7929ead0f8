#include "report/player_clip.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <zlib.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/plausibility.h"
#include "report/base64.h"

namespace trajaug {

namespace {

constexpr char kMagic[4] = {'T', 'A', 'P', 'C'};
constexpr const char* kPrefix = "(self.trajaugClips = self.trajaugClips || []).push(\"";
constexpr const char* kSuffix = "\");\n";
constexpr const char* kComment =
    "// trajaug player clip: a TAPC file (format 1, docs/FORMATS.md \"Player clip\") in base64; report/player.js "
    "decodes it\n";
// Caps against hostile files, checked before anything is allocated.
constexpr int64_t kMaxValues = int64_t{1} << 28;
constexpr int kMaxJoints = 4096;
constexpr int64_t kMaxTextBytes = int64_t{1} << 30;

uint64_t zigzag(int64_t v) { return (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63); }
int64_t unzigzag(uint64_t u) { return static_cast<int64_t>(u >> 1) ^ -static_cast<int64_t>(u & 1); }

void put_varint(std::vector<uint8_t>& out, uint64_t u) {
  while (u >= 0x80) {
    out.push_back(static_cast<uint8_t>(u | 0x80));
    u >>= 7;
  }
  out.push_back(static_cast<uint8_t>(u));
}

// The prediction of frame f from the two before: 0, then the previous value,
// then linear extrapolation. Smooth motion leaves residuals of a few mm.
int64_t predict(const int64_t* q, int f) { return f == 0 ? 0 : f == 1 ? q[0] : 2 * q[f - 1] - q[f - 2]; }

int64_t to_mm(float x) { return std::llround(static_cast<double>(x) / kPlayerClipPositionUnitM); }

uint16_t speed_code(bool below, float mps) {
  if (!below) return 0;
  const double v = std::round(static_cast<double>(mps) / kPlayerClipSpeedUnitMps);
  return static_cast<uint16_t>(1 + std::min(v, 65534.0));
}

// 1/32767 steps: the rounding keeps |stick| within validate()'s 1e-4 of 1.
int16_t stick_code(float x) { return static_cast<int16_t>(std::lround(std::clamp(x, -1.0f, 1.0f) * 32767.0f)); }

void put_int16(std::vector<uint8_t>& out, int16_t v) {
  const auto u = static_cast<uint16_t>(v);
  out.push_back(static_cast<uint8_t>(u & 0xff));
  out.push_back(static_cast<uint8_t>(u >> 8));
}

// The payload's uncompressed bytes (layout in docs/FORMATS.md).
std::vector<uint8_t> payload_of(const PlayerClip& c) {
  const int nj = c.num_joints(), nc = c.num_contacts(), nf = c.frames;
  std::vector<uint8_t> out;
  out.reserve(static_cast<size_t>(nf) * nj * 3 + static_cast<size_t>(nf) * (nc * 2 + 4));
  std::vector<int64_t> q(static_cast<size_t>(nf));
  for (int j = 0; j < nj; ++j) {
    for (int a = 0; a < 3; ++a) {
      for (int f = 0; f < nf; ++f) q[f] = to_mm(c.positions[static_cast<size_t>(f) * nj + j][a]);
      for (int f = 0; f < nf; ++f) put_varint(out, zigzag(q[f] - predict(q.data(), f)));
    }
  }
  for (int k = 0; k < nc; ++k) {
    for (int f = 0; f < nf; ++f) {
      const size_t i = static_cast<size_t>(f) * nc + k;
      put_int16(out, static_cast<int16_t>(speed_code(c.below[i] != 0, c.skate_mps[i])));
    }
  }
  for (const Vec3& s : c.stick) {
    put_int16(out, stick_code(s.x()));
    put_int16(out, stick_code(s.z()));
  }
  return out;
}

class PayloadReader {
 public:
  PayloadReader(const std::vector<uint8_t>& bytes, const std::string& source) : b_(bytes), source_(source) {}
  uint64_t varint(const char* what) {
    uint64_t u = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (pos_ >= b_.size()) fail("{}: corrupt payload: {} runs past its end ({} bytes)", source_, what, b_.size());
      const uint8_t byte = b_[pos_++];
      u |= static_cast<uint64_t>(byte & 0x7f) << shift;
      if (!(byte & 0x80)) return u;
    }
    fail("{}: corrupt payload: {} at offset {} is a varint longer than 64 bits", source_, what, pos_);
  }
  uint16_t u16(const char* what) {
    if (b_.size() - pos_ < 2) fail("{}: corrupt payload: {} runs past its end ({} bytes)", source_, what, b_.size());
    const auto v = static_cast<uint16_t>(b_[pos_] | b_[pos_ + 1] << 8);
    pos_ += 2;
    return v;
  }
  size_t pos() const { return pos_; }

 private:
  const std::vector<uint8_t>& b_;
  const std::string& source_;
  size_t pos_ = 0;
};

void check_finite(double x, const std::string& label, const char* what) {
  if (!std::isfinite(x)) fail("player clip '{}': {} is {}; expected a finite number", label, what, x);
}

}  // namespace

void PlayerClip::validate() const {
  const std::string& l = label;
  const int nj = num_joints(), nc = num_contacts();
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("player clip '{}': frame rate {} is not positive", l, fps);
  if (frames < 1) fail("player clip '{}': {} frames; expected at least 1", l, frames);
  if (nj < 1 || nj > kMaxJoints) fail("player clip '{}': {} joints; expected 1 to {}", l, nj, kMaxJoints);
  if (static_cast<int64_t>(frames) * nj * 3 > kMaxValues) {
    fail("player clip '{}': {} frames x {} joints is more than the format's cap of {} values", l, frames, nj, kMaxValues);
  }
  if (parents.size() != static_cast<size_t>(nj)) fail("player clip '{}': {} parents for {} joints", l, parents.size(), nj);
  for (int j = 0; j < nj; ++j) {
    if (parents[j] < -1 || parents[j] >= j) {
      fail("player clip '{}': joint {} ({}) has parent {}; expected -1 or a joint before it", l, j, joint_names[j],
           parents[j]);
    }
  }
  if (root_joint < 0 || root_joint >= nj) fail("player clip '{}': root joint {} of {} joints", l, root_joint, nj);
  if (contact_thresholds_m.size() != static_cast<size_t>(nc)) {
    fail("player clip '{}': {} contact thresholds for {} contact joints", l, contact_thresholds_m.size(), nc);
  }
  for (int k = 0; k < nc; ++k) {
    if (contact_joints[k] < 0 || contact_joints[k] >= nj) {
      fail("player clip '{}': contact {} is joint {}; expected 0 to {}", l, k, contact_joints[k], nj - 1);
    }
    check_finite(contact_thresholds_m[k], l, "a contact threshold");
  }
  const size_t nfs = static_cast<size_t>(frames);
  if (positions.size() != nfs * nj) fail("player clip '{}': {} positions for {} frames x {} joints", l, positions.size(), frames, nj);
  if (below.size() != nfs * nc || skate_mps.size() != nfs * nc) {
    fail("player clip '{}': {} contact flags and {} speeds for {} frames x {} contacts", l, below.size(),
         skate_mps.size(), frames, nc);
  }
  if (!stick.empty() && stick.size() != nfs) fail("player clip '{}': {} stick inputs for {} frames", l, stick.size(), frames);
  for (size_t i = 0; i < positions.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const float x = positions[i][a];
      if (!std::isfinite(x) || std::abs(x) > kMaxAbsPositionM) {
        fail("player clip '{}': frame {} joint {} ({}): position {} {}; expected finite and within +-{} m", l,
             i / nj, i % nj, joint_names[i % nj], "xyz"[a], x, kMaxAbsPositionM);
      }
    }
  }
  for (size_t i = 0; i < skate_mps.size(); ++i) {
    if (!std::isfinite(skate_mps[i]) || skate_mps[i] < 0.0f) {
      fail("player clip '{}': frame {} contact {}: speed {}; expected finite and >= 0", l, i / nc, i % nc, skate_mps[i]);
    }
  }
  for (size_t f = 0; f < stick.size(); ++f) {
    if (!stick[f].allFinite() || stick[f].norm() > 1.0f + 1e-4f) {
      fail("player clip '{}': frame {}: stick ({}, {}) is not finite or longer than 1", l, f, stick[f].x(), stick[f].z());
    }
  }
  check_finite(fs_m_per_frame_30hz, l, "FS");
  if (!std::isfinite(skate_display_mps) || skate_display_mps < 0.0f) {
    fail("player clip '{}': skate display floor {}; expected finite and >= 0", l, skate_display_mps);
  }
}

std::string encode_player_clip(const PlayerClip& c) {
  c.validate();
  const std::vector<uint8_t> payload = payload_of(c);
  uLongf packed_size = compressBound(payload.size());
  std::vector<uint8_t> packed(packed_size);
  if (compress2(packed.data(), &packed_size, payload.data(), payload.size(), 9) != Z_OK) {
    fail("player clip '{}': zlib could not compress {} bytes", c.label, payload.size());
  }
  packed.resize(packed_size);

  BinaryWriter w;
  begin_frame(w, kMagic, kPlayerClipVersion);
  for (const std::string* s : {&c.label, &c.group, &c.dataset, &c.controller, &c.source, &c.follow}) w.put_string(*s);
  w.put<float>(c.fps);
  w.put<int32_t>(c.frames);
  w.put<int32_t>(c.num_joints());
  w.put<int32_t>(c.num_contacts());
  w.put<int32_t>(c.root_joint);
  w.put<uint8_t>(c.stick.empty() ? 0 : 1);
  w.put<double>(c.fs_m_per_frame_30hz);
  w.put<double>(c.responsiveness_s);
  w.put<int32_t>(c.turns);
  w.put<int32_t>(c.turns_completed);
  w.put<float>(c.skate_display_mps);
  for (int j = 0; j < c.num_joints(); ++j) {
    w.put_string(c.joint_names[j]);
    w.put<int32_t>(c.parents[j]);
  }
  for (int k = 0; k < c.num_contacts(); ++k) {
    w.put<int32_t>(c.contact_joints[k]);
    w.put<float>(c.contact_thresholds_m[k]);
  }
  w.put<uint32_t>(static_cast<uint32_t>(payload.size()));
  w.put<uint32_t>(static_cast<uint32_t>(packed.size()));
  w.put_array(packed);
  end_frame(w);
  return std::string(kComment) + kPrefix + base64_encode(w.bytes().data(), w.bytes().size()) + kSuffix;
}

PlayerClip decode_player_clip(const std::string& text, const std::string& source) {
  const std::string head = std::string(kComment) + kPrefix;
  const std::string suffix = kSuffix;
  if (text.size() < head.size() + suffix.size() || text.compare(0, head.size(), head) != 0 ||
      text.compare(text.size() - suffix.size(), suffix.size(), suffix) != 0) {
    fail("{}: not a trajaug player clip: expected the two lines `trajaug view` writes ('{}' ... '{}'), found '{}'",
         source, shorten(kPrefix, 40), "\");", shorten(text, 60));
  }
  const std::vector<uint8_t> bytes =
      base64_decode(std::string_view(text).substr(head.size(), text.size() - head.size() - suffix.size()), source);
  FrameSpec spec;
  spec.magic = kMagic;
  spec.what = "player clip";
  spec.min_version = spec.max_version = kPlayerClipVersion;
  spec.version_fix = "rewrite it with this trajaug (trajaug view, or rerun reproduce)";
  const FramedBody body = unframe(bytes.data(), bytes.size(), source, spec);
  BinaryReader r(body.data, body.size, source);

  PlayerClip c;
  for (std::string* s : {&c.label, &c.group, &c.dataset, &c.controller, &c.source, &c.follow}) *s = r.get_string("a name");
  c.fps = r.get<float>("fps");
  c.frames = r.get<int32_t>("frames");
  const int nj = r.get<int32_t>("joints"), nc = r.get<int32_t>("contacts");
  c.root_joint = r.get<int32_t>("root joint");
  const bool has_stick = r.get<uint8_t>("stick flag") != 0;
  c.fs_m_per_frame_30hz = r.get<double>("FS");
  c.responsiveness_s = r.get<double>("R");
  c.turns = r.get<int32_t>("turns");
  c.turns_completed = r.get<int32_t>("completed turns");
  c.skate_display_mps = r.get<float>("skate display floor");
  if (c.frames < 1 || nj < 1 || nj > kMaxJoints || nc < 0 || nc > nj ||
      static_cast<int64_t>(c.frames) * nj * 3 > kMaxValues) {
    fail("{}: corrupt: {} frames, {} joints, {} contacts; expected frames >= 1, 1 to {} joints, at most one contact "
         "per joint, at most {} values",
         source, c.frames, nj, nc, kMaxJoints, kMaxValues);
  }
  for (int j = 0; j < nj; ++j) {
    c.joint_names.push_back(r.get_string("a joint name", 4096));
    c.parents.push_back(r.get<int32_t>("a parent"));
  }
  for (int k = 0; k < nc; ++k) {
    c.contact_joints.push_back(r.get<int32_t>("a contact joint"));
    c.contact_thresholds_m.push_back(r.get<float>("a contact threshold"));
  }
  const uint32_t payload_size = r.get<uint32_t>("payload size"), packed_size = r.get<uint32_t>("compressed size");
  const size_t nf = static_cast<size_t>(c.frames);
  const uint64_t most = static_cast<uint64_t>(nf) * nj * 3 * 10 + nf * nc * 2 + nf * 4;  // 10: the longest varint
  if (payload_size > most) fail("{}: corrupt: payload of {} bytes; at most {} fit the sizes", source, payload_size, most);
  std::vector<uint8_t> packed;
  r.get_array(packed, packed_size, "the compressed payload");
  if (r.remaining() != 0) fail("{}: corrupt: {} bytes after the payload", source, r.remaining());
  std::vector<uint8_t> payload(payload_size);
  uLongf got = payload_size;
  const int z = uncompress(payload.data(), &got, packed.data(), packed.size());
  if (z != Z_OK || got != payload_size) {
    fail("{}: corrupt: the payload does not decompress to its {} bytes (zlib {}, {} bytes)", source, payload_size, z,
         static_cast<uint64_t>(got));
  }

  PayloadReader p(payload, source);
  c.positions.assign(nf * nj, Vec3::Zero());
  std::vector<int64_t> q(nf);
  for (int j = 0; j < nj; ++j) {
    for (int a = 0; a < 3; ++a) {
      for (size_t f = 0; f < nf; ++f) {
        const int64_t v = unzigzag(p.varint("a position")) + predict(q.data(), static_cast<int>(f));
        if (std::abs(static_cast<double>(v) * kPlayerClipPositionUnitM) > kMaxAbsPositionM) {
          fail("{}: corrupt: frame {} joint {} position {} decodes to {} mm", source, f, j, "xyz"[a], v);
        }
        q[f] = v;
        c.positions[f * nj + j][a] = static_cast<float>(static_cast<double>(v) * kPlayerClipPositionUnitM);
      }
    }
  }
  c.below.assign(nf * nc, 0);
  c.skate_mps.assign(nf * nc, 0.0f);
  for (int k = 0; k < nc; ++k) {
    for (size_t f = 0; f < nf; ++f) {
      const uint16_t v = p.u16("a contact speed");
      c.below[f * nc + k] = v > 0 ? 1 : 0;
      c.skate_mps[f * nc + k] = v > 0 ? static_cast<float>((v - 1) * kPlayerClipSpeedUnitMps) : 0.0f;
    }
  }
  if (has_stick) {
    c.stick.resize(nf);
    for (size_t f = 0; f < nf; ++f) {
      const auto x = static_cast<int16_t>(p.u16("the stick")), z = static_cast<int16_t>(p.u16("the stick"));
      c.stick[f] = Vec3(x / 32767.0f, 0.0f, z / 32767.0f);
    }
  }
  if (p.pos() != payload.size()) fail("{}: corrupt: {} payload bytes left over", source, payload.size() - p.pos());
  try {
    c.validate();
  } catch (const Error& e) {
    fail("{}: {}", source, e.what());
  }
  return c;
}

void write_player_clip_file(const std::string& path, const PlayerClip& clip) {
  const std::string text = encode_player_clip(clip);
  write_file_atomic(path, text);
}

PlayerClip read_player_clip_file(const std::string& path) {
  return decode_player_clip(read_text_file(path, kMaxTextBytes), path);
}

}  // namespace trajaug
