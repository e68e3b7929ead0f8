#include "motion/tadb_io.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <climits>
#include <cstring>
#include <fstream>
#include <type_traits>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {
constexpr char kMagic[4] = {'T', 'A', 'D', 'B'};
constexpr char kChunkTag[4] = {'C', 'H', 'N', 'K'};
constexpr char kTrailerTag[4] = {'T', 'E', 'N', 'D'};
// Versions 1 to 3 are one framed body, read whole into memory before parsing.
constexpr int64_t kMaxWholeFile = int64_t{16} << 30;
constexpr size_t kSegmentHead = 16;  // tag, value, payload size
constexpr size_t kCrcBytes = 4;
// 4096 bone names of up to 4096 bytes fit.
constexpr uint64_t kMaxHeaderPayload = uint64_t{64} << 20;
// Frame count, range count, feature flag.
constexpr uint64_t kMinTrailerPayload = 8 + 4 + 1;
constexpr uint64_t kFrameCountOffset = kSegmentHead;  // the header's first payload field, patched on commit
// The frame count until commit: what a killed writer's temporary holds.
constexpr uint64_t kUnfinishedFrames = ~uint64_t{0};
constexpr int kMaxBones = 4096;
constexpr uint32_t kMaxNameBytes = 4096;

// The reader copies file bytes straight into these arrays.
static_assert(sizeof(Vec3) == 3 * sizeof(float), "Vec3 must be three packed floats");
static_assert(sizeof(Quat) == 4 * sizeof(float), "Quat must be four packed floats");
static_assert(sizeof(GaitSpeed) == 1 && sizeof(GaitDirection) == 1, "gait labels are bytes");

std::vector<Vec3> get_vec3s(BinaryReader& r, size_t n, const char* what) {
  std::vector<float> raw;
  r.get_array(raw, n * 3, what);
  return vec3s_from_floats(raw);
}

// A segment's tag as it may appear in a message.
std::string tag_text(const uint8_t* tag) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>(tag[i]);
    s += (c >= 0x20 && c < 0x7F) ? std::string(1, c) : fmt::format("\\x{:02x}", tag[i]);
  }
  return s;
}

// ------------------------------------------------------------ shared sections

void put_skeleton(BinaryWriter& w, const Skeleton& s) {
  for (const std::string& n : s.names) w.put_string(n);
  for (int p : s.parents) w.put<int32_t>(p);
  put_vec3s(w, s.offsets);
  const SkeletonRoles& r = s.roles;
  for (int v : {r.hips, r.root_position, r.root_direction, r.left_foot, r.right_foot, r.left_toe, r.right_toe}) {
    w.put<int32_t>(v);
  }
  put_vec3s(w, {r.root_direction_axis});
  w.put<uint32_t>(static_cast<uint32_t>(r.contacts.size()));
  for (const auto& c : r.contacts) {
    w.put<int32_t>(c.joint);
    w.put<float>(c.height_threshold_m);
    w.put<uint8_t>(c.detect ? 1 : 0);
  }
  w.put<uint32_t>(static_cast<uint32_t>(s.mirror.size()));
  for (int m : s.mirror) w.put<int32_t>(m);
  put_vec3s(w, {s.mirror_local_flip});
}

void get_skeleton(BinaryReader& r, size_t nb, Skeleton& s, const std::string& source) {
  for (size_t j = 0; j < nb; ++j) s.names.push_back(r.get_string("bone name", kMaxNameBytes));
  for (size_t j = 0; j < nb; ++j) s.parents.push_back(r.get<int32_t>("bone parent"));
  s.offsets = get_vec3s(r, nb, "bone offsets");
  int* roles[] = {&s.roles.hips, &s.roles.root_position, &s.roles.root_direction, &s.roles.left_foot,
                  &s.roles.right_foot, &s.roles.left_toe, &s.roles.right_toe};
  for (int* role : roles) *role = r.get<int32_t>("joint role");
  s.roles.root_direction_axis = get_vec3s(r, 1, "root direction axis")[0];
  const uint32_t ncontact = r.get<uint32_t>("contact joint count");
  if (ncontact > nb) fail("{}: corrupt: {} contact joints for {} bones", source, ncontact, nb);
  for (uint32_t c = 0; c < ncontact; ++c) {
    ContactJoint cj;
    cj.joint = r.get<int32_t>("contact joint");
    cj.height_threshold_m = r.get<float>("contact height");
    cj.detect = r.get<uint8_t>("contact detect flag") != 0;
    s.roles.contacts.push_back(cj);
  }
  const uint32_t nmirror = r.get<uint32_t>("mirror map size");
  if (nmirror != 0 && nmirror != nb) fail("{}: corrupt: mirror map of {} for {} bones", source, nmirror, nb);
  for (uint32_t j = 0; j < nmirror; ++j) s.mirror.push_back(r.get<int32_t>("mirror map"));
  s.mirror_local_flip = get_vec3s(r, 1, "mirror flip")[0];
}

void put_contact_bones(BinaryWriter& w, const std::vector<int>& bones) {
  w.put<uint32_t>(static_cast<uint32_t>(bones.size()));
  for (int b : bones) w.put<int32_t>(b);
}

void get_contact_bones(BinaryReader& r, size_t nb, std::vector<int>& out, const std::string& source) {
  const uint32_t ncb = r.get<uint32_t>("contact bone count");
  if (ncb > nb) fail("{}: corrupt: {} contact bones for {} bones", source, ncb, nb);
  for (uint32_t c = 0; c < ncb; ++c) out.push_back(r.get<int32_t>("contact bone"));
}

void put_ranges(BinaryWriter& w, const std::vector<ClipRange>& ranges) {
  w.put<uint32_t>(static_cast<uint32_t>(ranges.size()));
  for (const ClipRange& cr : ranges) {
    w.put<int32_t>(cr.start);
    w.put<int32_t>(cr.stop);
    w.put_string(cr.source);
    w.put<uint8_t>(cr.mirrored ? 1 : 0);
  }
}

void get_ranges(BinaryReader& r, uint64_t frames, std::vector<ClipRange>& out, const std::string& source) {
  const uint32_t nranges = r.get<uint32_t>("range count");
  if (nranges > frames) fail("{}: corrupt: {} ranges for {} frames", source, nranges, frames);
  for (uint32_t i = 0; i < nranges; ++i) {
    ClipRange cr;
    cr.start = r.get<int32_t>("range start");
    cr.stop = r.get<int32_t>("range stop");
    cr.source = r.get_string("range source", kMaxNameBytes);
    cr.mirrored = r.get<uint8_t>("range mirror flag") != 0;
    out.push_back(cr);
  }
}

// The flag and, when present, the normalisation (version 2 on).
void put_features(BinaryWriter& w, const FeatureNormalisation& fn) {
  w.put<uint8_t>(fn.empty() ? 0 : 1);
  if (fn.empty()) return;
  w.put<uint32_t>(static_cast<uint32_t>(fn.blocks.size()));
  w.put_array(fn.blocks);
  w.put_array(fn.weights);
  w.put<uint32_t>(static_cast<uint32_t>(fn.trajectory_offsets.size()));
  w.put_array(fn.trajectory_offsets);
  w.put<uint32_t>(static_cast<uint32_t>(fn.offset.size()));
  w.put_array(fn.offset);
  w.put_array(fn.scale);
}

// The reader's caps on the feature normalisation, which the writer checks too.
constexpr uint32_t kMaxFeatureBlocks = 64, kMaxTrajectoryOffsets = 64, kMaxFeatureDims = 4096;

void get_features(BinaryReader& r, FeatureNormalisation& fn, const std::string& source) {
  if (r.get<uint8_t>("feature normalisation flag") == 0) return;
  const uint32_t nblocks = r.get<uint32_t>("feature block count");
  if (nblocks == 0 || nblocks > kMaxFeatureBlocks) fail("{}: corrupt: {} feature blocks", source, nblocks);
  r.get_array(fn.blocks, nblocks, "feature blocks");
  r.get_array(fn.weights, nblocks, "feature weights");
  const uint32_t noff = r.get<uint32_t>("trajectory offset count");
  if (noff > kMaxTrajectoryOffsets) fail("{}: corrupt: {} trajectory offsets", source, noff);
  r.get_array(fn.trajectory_offsets, noff, "trajectory offsets");
  const uint32_t dims = r.get<uint32_t>("feature dimension count");
  if (dims == 0 || dims > kMaxFeatureDims) fail("{}: corrupt: {} feature dimensions", source, dims);
  r.get_array(fn.offset, dims, "feature offsets");
  r.get_array(fn.scale, dims, "feature scales");
}

// ------------------------------------------------------------ versions 1 to 3

std::vector<Quat> get_quats(BinaryReader& r, size_t n, const char* what) {
  std::vector<float> raw;
  r.get_array(raw, n * 4, what);
  return quats_from_wxyz(raw);
}

MotionDatabase decode_v1_to_v3(const FramedBody& framed, const std::string& source) {
  const uint32_t version = framed.version;
  BinaryReader r(framed.data, framed.size, source);
  MotionDatabase db;
  db.profile = r.get_string("profile name");
  db.fps = r.get<float>("fps");
  db.num_frames = r.get<int32_t>("frame count");
  db.num_bones = r.get<int32_t>("bone count");
  if (db.num_frames < 0 || db.num_bones <= 0 || db.num_bones > kMaxBones) {
    fail("{}: corrupt: {} frames, {} bones", source, db.num_frames, db.num_bones);
  }
  const size_t nb = static_cast<size_t>(db.num_bones);
  const size_t n = static_cast<size_t>(db.num_frames) * nb;
  get_skeleton(r, nb, db.skeleton, source);
  db.bone_positions = get_vec3s(r, n, "bone positions");
  db.bone_rotations = get_quats(r, n, "bone rotations");
  db.bone_velocities = get_vec3s(r, n, "bone velocities");
  db.bone_angular_velocities = get_vec3s(r, n, "bone angular velocities");
  get_contact_bones(r, nb, db.contact_bones, source);
  r.get_array(db.contacts, static_cast<size_t>(db.num_frames) * db.contact_bones.size(), "contacts");
  std::vector<uint8_t> gs, gd;
  r.get_array(gs, db.num_frames, "gait speed labels");
  r.get_array(gd, db.num_frames, "gait direction labels");
  for (int f = 0; f < db.num_frames; ++f) {
    if (gs[f] >= kNumGaitSpeeds || gd[f] >= kNumGaitDirections) {
      fail("{}: corrupt: frame {} has gait label {}/{}", source, f, gs[f], gd[f]);
    }
    db.gait_speed.push_back(static_cast<GaitSpeed>(gs[f]));
    db.gait_direction.push_back(static_cast<GaitDirection>(gd[f]));
  }
  get_ranges(r, static_cast<uint64_t>(db.num_frames), db.ranges, source);
  if (version >= 2) get_features(r, db.features, source);
  if (version >= 3 && r.get<uint8_t>("phase flag") != 0) {
    PhaseData& ph = db.phases;
    const uint32_t channels = r.get<uint32_t>("phase channel count");
    if (channels == 0 || channels > 256) fail("{}: corrupt: {} phase channels", source, channels);
    ph.channels = static_cast<int>(channels);
    ph.window_s = r.get<float>("phase window");
    const size_t m = static_cast<size_t>(db.num_frames) * channels;
    r.get_array(ph.phase, m, "phases");
    r.get_array(ph.frequency, m, "phase frequencies");
    r.get_array(ph.amplitude, m, "phase amplitudes");
    r.get_array(ph.offset, m, "phase offsets");
    r.get_array(ph.manifold, 2 * m, "phase manifold");
  }
  if (r.remaining() != 0) fail("{}: corrupt: {} unexpected bytes after the ranges", source, r.remaining());
  try {
    db.validate();
  } catch (const Error& e) {
    fail("{}: invalid content: {}", source, e.what());
  }
  return db;
}

// ------------------------------------------------------------ version 4 layout

// The per-frame arrays of a chunk, in file order.
enum Section : int {
  kPositions, kRotations, kVelocities, kAngularVelocities, kContacts, kGaitSpeed, kGaitDirection,
  kPhase, kFrequency, kAmplitude, kPhaseOffset, kManifold, kNumSections
};
constexpr const char* kSectionNames[kNumSections] = {
    "bone positions", "bone rotations", "bone velocities", "bone angular velocities", "contacts",
    "gait speed labels", "gait direction labels", "phases", "phase frequencies", "phase amplitudes",
    "phase offsets", "phase manifold"};

struct ChunkLayout {
  std::array<size_t, kNumSections> frame_bytes_of{};  // bytes per frame of each section
  size_t frame_bytes = 0;                             // all sections

  ChunkLayout(size_t bones, size_t contacts, size_t channels) {
    frame_bytes_of = {bones * 12,   bones * 16,   bones * 12,   bones * 12,   contacts,     1, 1,
                      channels * 4, channels * 4, channels * 4, channels * 4, channels * 8};
    for (size_t b : frame_bytes_of) frame_bytes += b;
  }
};

uint64_t chunk_count(uint64_t frames, uint64_t chunk_frames) { return (frames + chunk_frames - 1) / chunk_frames; }

// The metadata of `db` without its frames: what the header describes, checked
// by MotionDatabase::validate with the same rules and messages.
MotionDatabase metadata_of(const MotionDatabase& db) {
  MotionDatabase m;
  m.skeleton = db.skeleton;
  m.profile = db.profile;
  m.fps = db.fps;
  m.num_bones = db.num_bones;
  m.contact_bones = db.contact_bones;
  m.phases.channels = db.phases.channels;
  m.phases.window_s = db.phases.window_s;
  return m;
}

bool same_floats(const void* a, const void* b, size_t n) { return std::memcmp(a, b, n) == 0; }

// What makes `part` unfit to follow `layout` in one file ("" when nothing).
std::string layout_difference(const MotionDatabase& layout, const MotionDatabase& part) {
  const Skeleton& a = layout.skeleton;
  const Skeleton& b = part.skeleton;
  if (part.num_bones != layout.num_bones || b.num_bones() != a.num_bones()) {
    return fmt::format("it has {} bones, the file's layout {}", part.num_bones, layout.num_bones);
  }
  for (int j = 0; j < a.num_bones(); ++j) {
    if (a.names[j] != b.names[j]) {
      return fmt::format("bone {} is '{}', the layout's is '{}'", j, shorten(b.names[j]), shorten(a.names[j]));
    }
  }
  if (a.parents != b.parents) return "its bone parents differ from the layout's";
  if (a.offsets.size() != b.offsets.size() || !same_floats(a.offsets.data(), b.offsets.data(), a.offsets.size() * sizeof(Vec3))) {
    return "its bone rest offsets differ from the layout's";
  }
  const SkeletonRoles& ra = a.roles;
  const SkeletonRoles& rb = b.roles;
  bool roles_same = ra.hips == rb.hips && ra.root_position == rb.root_position && ra.root_direction == rb.root_direction &&
                    ra.left_foot == rb.left_foot && ra.right_foot == rb.right_foot && ra.left_toe == rb.left_toe &&
                    ra.right_toe == rb.right_toe && same_floats(&ra.root_direction_axis, &rb.root_direction_axis, sizeof(Vec3)) &&
                    ra.contacts.size() == rb.contacts.size();
  for (size_t c = 0; roles_same && c < ra.contacts.size(); ++c) {
    roles_same = ra.contacts[c].joint == rb.contacts[c].joint && ra.contacts[c].detect == rb.contacts[c].detect &&
                 same_floats(&ra.contacts[c].height_threshold_m, &rb.contacts[c].height_threshold_m, sizeof(float));
  }
  if (!roles_same) return "its joint roles or contact joints differ from the layout's";
  if (a.mirror != b.mirror || !same_floats(&a.mirror_local_flip, &b.mirror_local_flip, sizeof(Vec3))) {
    return "its mirror map differs from the layout's";
  }
  if (!same_floats(&part.fps, &layout.fps, sizeof(float))) {
    return fmt::format("its frame rate is {:g} Hz, the layout's {:g} Hz", part.fps, layout.fps);
  }
  if (part.contact_bones != layout.contact_bones) return "its contact bones differ from the layout's";
  const PhaseData& pa = layout.phases;
  const PhaseData& pb = part.phases;
  if (pa.channels != pb.channels || (pa.channels > 0 && !same_floats(&pa.window_s, &pb.window_s, sizeof(float)))) {
    auto text = [](const PhaseData& p) {
      return p.channels == 0 ? std::string("no phases") : fmt::format("{} phase channels (window {:g} s)", p.channels, p.window_s);
    };
    return fmt::format("it has {}, the layout {}", text(pb), text(pa));
  }
  return "";
}

// ------------------------------------------------------------ version 4 writer

// Where encoded bytes go: a file being written or a vector.
class ByteSink {
 public:
  virtual ~ByteSink() = default;
  virtual void write(const void* data, size_t size) = 0;
  virtual void write_at(uint64_t offset, const void* data, size_t size) = 0;
};

class MemorySink : public ByteSink {
 public:
  void write(const void* data, size_t size) override {
    const auto* p = static_cast<const uint8_t*>(data);
    bytes.insert(bytes.end(), p, p + size);
  }
  void write_at(uint64_t offset, const void* data, size_t size) override {
    std::memcpy(bytes.data() + offset, data, size);
  }
  std::vector<uint8_t> bytes;
};

class FileSink : public ByteSink {
 public:
  explicit FileSink(AtomicFileWriter& f) : f_(f) {}
  void write(const void* data, size_t size) override { f_.write(data, size); }
  void write_at(uint64_t offset, const void* data, size_t size) override { f_.write_at(offset, data, size); }

 private:
  AtomicFileWriter& f_;
};

// Checks what the header will describe (before any file is created).
void check_layout(const MotionDatabase& layout, int chunk_frames, const std::string& where) {
  if (chunk_frames < 1 || chunk_frames > kTadbMaxChunkFrames) {
    fail("{}: a chunk of {} frames is outside 1 to {}", where, chunk_frames, kTadbMaxChunkFrames);
  }
  try {
    metadata_of(layout).validate();
  } catch (const Error& e) {
    fail("{}: the database layout is invalid: {}", where, e.what());
  }
  if (layout.num_bones > kMaxBones) fail("{}: {} bones, a .tadb holds at most {}", where, layout.num_bones, kMaxBones);
  for (const std::string& n : layout.skeleton.names) {
    if (n.size() > kMaxNameBytes) fail("{}: bone name '{}' is longer than {} bytes", where, shorten(n), kMaxNameBytes);
  }
  if (layout.profile.size() > (1u << 20)) fail("{}: the profile name is longer than 1 MiB", where);
}

// The version-4 stream: header on construction, chunks as frames arrive,
// trailer and header patch in finish().
class TadbEncoder {
 public:
  TadbEncoder(ByteSink& sink, const MotionDatabase& layout, int chunk_frames, std::string where)
      : sink_(sink),
        where_(std::move(where)),
        layout_(metadata_of(layout)),
        chunk_frames_(chunk_frames),
        chunk_(static_cast<size_t>(layout.num_bones), layout.contact_bones.size(),
               static_cast<size_t>(layout.phases.channels)) {
    check_layout(layout, chunk_frames, where_);
    BinaryWriter w;
    w.put_bytes(kMagic, 4);
    w.put<uint32_t>(kTadbVersion);
    w.put<uint64_t>(0);  // payload size, set below
    w.put<uint64_t>(kUnfinishedFrames);  // frame count, patched by finish()
    w.put<uint32_t>(static_cast<uint32_t>(chunk_frames_));
    w.put_string(layout_.profile);
    w.put<float>(layout_.fps);
    w.put<int32_t>(layout_.num_bones);
    put_skeleton(w, layout_.skeleton);
    put_contact_bones(w, layout_.contact_bones);
    w.put<uint32_t>(static_cast<uint32_t>(layout_.phases.channels));
    w.put<float>(layout_.phases.channels > 0 ? layout_.phases.window_s : 0.0f);
    header_ = std::move(w.bytes());
    const uint64_t payload = header_.size() - kSegmentHead;
    std::memcpy(header_.data() + 8, &payload, 8);
    const uint32_t crc = crc32(header_.data(), header_.size());
    header_.resize(header_.size() + kCrcBytes);
    std::memcpy(header_.data() + header_.size() - kCrcBytes, &crc, kCrcBytes);
    sink_.write(header_.data(), header_.size());
  }

  // `whole`: the part is the whole database (save_tadb), for the messages.
  void append(const MotionDatabase& part, bool whole = false) {
    require_usable("append");
    const std::string name = part.ranges.empty() ? std::string() : " ('" + shorten(part.ranges[0].source) + "')";
    const std::string diff = layout_difference(layout_, part);
    if (!diff.empty()) fail("{}: cannot append the part at frame {}{}: {}", where_, frames_, name, diff);
    try {
      part.validate();
    } catch (const Error& e) {
      if (whole) fail("{}: the database is invalid: {}", where_, e.what());
      fail("{}: the part appended at frame {}{} is invalid: {}", where_, frames_, name, e.what());
    }
    if (static_cast<int64_t>(part.num_frames) > INT_MAX - frames_) {
      fail("{}: {} + {} frames exceed the {} a database holds", where_, frames_, part.num_frames, INT_MAX);
    }
    for (const ClipRange& r : part.ranges) {
      if (r.source.size() > kMaxNameBytes) {
        fail("{}: range source '{}' is longer than {} bytes", where_, shorten(r.source), kMaxNameBytes);
      }
    }
    broken_ = true;  // until the part is in: a failed write leaves a writer that refuses more
    for (ClipRange r : part.ranges) {
      r.start += static_cast<int>(frames_);
      r.stop += static_cast<int>(frames_);
      ranges_.push_back(std::move(r));
    }
    int f = 0;
    while (f < part.num_frames) {
      const int take = std::min(chunk_frames_ - staged_frames_, part.num_frames - f);
      stage(part, f, take);
      f += take;
      if (staged_frames_ == chunk_frames_) flush_chunk();
    }
    frames_ += part.num_frames;
    broken_ = false;
  }

  void finish(const FeatureNormalisation& features) {
    require_usable("commit");
    MotionDatabase probe = metadata_of(layout_);
    probe.features = features;
    try {
      probe.validate();
    } catch (const Error& e) {
      fail("{}: {}", where_, e.what());
    }
    if (!features.empty() && (features.blocks.size() > kMaxFeatureBlocks ||
                              features.trajectory_offsets.size() > kMaxTrajectoryOffsets ||
                              features.offset.size() > kMaxFeatureDims)) {
      fail("{}: feature normalisation of {} blocks, {} trajectory offsets, {} dimensions exceeds the caps {}, {}, {}",
           where_, features.blocks.size(), features.trajectory_offsets.size(), features.offset.size(),
           kMaxFeatureBlocks, kMaxTrajectoryOffsets, kMaxFeatureDims);
    }
    int64_t expect = 0;  // each part's ranges tile it, so these tile the file; checked all the same
    for (const ClipRange& r : ranges_) {
      if (r.start != expect || r.stop <= r.start) fail("{}: range '{}' is [{}, {}), expected to start at {}", where_, shorten(r.source), r.start, r.stop, expect);
      expect = r.stop;
    }
    if (expect != frames_) fail("{}: ranges cover {} frames of {}", where_, expect, frames_);
    broken_ = true;
    flush_chunk();
    BinaryWriter t;
    t.put_bytes(kTrailerTag, 4);
    t.put<uint32_t>(chunks_);
    t.put<uint64_t>(0);
    t.put<uint64_t>(static_cast<uint64_t>(frames_));
    put_ranges(t, ranges_);
    put_features(t, features);
    std::vector<uint8_t>& trailer = t.bytes();
    const uint64_t payload = trailer.size() - kSegmentHead;
    std::memcpy(trailer.data() + 8, &payload, 8);
    t.put<uint32_t>(crc32(trailer.data(), trailer.size()));
    sink_.write(trailer.data(), trailer.size());
    // The header's frame count and CRC, now that they are known.
    const uint64_t frames = static_cast<uint64_t>(frames_);
    std::memcpy(header_.data() + kFrameCountOffset, &frames, 8);
    const uint32_t crc = crc32(header_.data(), header_.size() - kCrcBytes);
    sink_.write_at(kFrameCountOffset, &frames, 8);
    sink_.write_at(header_.size() - kCrcBytes, &crc, kCrcBytes);
    finished_ = true;
    broken_ = false;
  }

  int frames() const { return static_cast<int>(frames_); }

 private:
  void require_usable(const char* what) const {
    if (finished_) fail("{}: {} after the file was committed", where_, what);
    if (broken_) fail("{}: {} after a failed write", where_, what);
  }

  template <typename T>
  void put_raw(Section s, const std::vector<T>& v, size_t first, size_t count) {
    // Plain values: bytes, floats, Vec3 (three packed floats, asserted above).
    static_assert(std::is_standard_layout_v<T>);
    if (count == 0) return;
    std::vector<uint8_t>& out = staged_[s];
    const auto* p = reinterpret_cast<const uint8_t*>(v.data() + first);
    out.insert(out.end(), p, p + count * sizeof(T));
  }

  // Frames [first, first + count) of `part` into the staged sections.
  void stage(const MotionDatabase& part, int first, int count) {
    // Room for the chunk, grown geometrically up to one chunk (a huge chunk
    // size costs memory only as frames arrive).
    for (int s = 0; s < kNumSections; ++s) {
      std::vector<uint8_t>& v = staged_[s];
      const size_t need = static_cast<size_t>(staged_frames_ + count) * chunk_.frame_bytes_of[s];
      const size_t full = static_cast<size_t>(chunk_frames_) * chunk_.frame_bytes_of[s];
      if (v.capacity() < need) v.reserve(std::min(full, std::max(need, 2 * v.capacity())));
    }
    const size_t nb = static_cast<size_t>(layout_.num_bones);
    const size_t i0 = static_cast<size_t>(first) * nb, n = static_cast<size_t>(count) * nb;
    put_raw(kPositions, part.bone_positions, i0, n);
    std::vector<uint8_t>& rot = staged_[kRotations];
    const size_t at = rot.size();
    rot.resize(at + n * 16);
    for (size_t i = 0; i < n; ++i) {
      const Quat& q = part.bone_rotations[i0 + i];
      const float wxyz[4] = {q.w(), q.x(), q.y(), q.z()};
      std::memcpy(rot.data() + at + 16 * i, wxyz, 16);
    }
    put_raw(kVelocities, part.bone_velocities, i0, n);
    put_raw(kAngularVelocities, part.bone_angular_velocities, i0, n);
    const size_t nc = layout_.contact_bones.size();
    put_raw(kContacts, part.contacts, static_cast<size_t>(first) * nc, static_cast<size_t>(count) * nc);
    put_raw(kGaitSpeed, part.gait_speed, static_cast<size_t>(first), static_cast<size_t>(count));
    put_raw(kGaitDirection, part.gait_direction, static_cast<size_t>(first), static_cast<size_t>(count));
    const size_t np = static_cast<size_t>(layout_.phases.channels);
    if (np > 0) {
      const PhaseData& ph = part.phases;
      const size_t p0 = static_cast<size_t>(first) * np, pn = static_cast<size_t>(count) * np;
      put_raw(kPhase, ph.phase, p0, pn);
      put_raw(kFrequency, ph.frequency, p0, pn);
      put_raw(kAmplitude, ph.amplitude, p0, pn);
      put_raw(kPhaseOffset, ph.offset, p0, pn);
      put_raw(kManifold, ph.manifold, 2 * p0, 2 * pn);
    }
    staged_frames_ += count;
  }

  void flush_chunk() {
    if (staged_frames_ == 0) return;
    const size_t n = static_cast<size_t>(staged_frames_);
    uint8_t head[kSegmentHead];
    std::memcpy(head, kChunkTag, 4);
    std::memcpy(head + 4, &chunks_, 4);
    const uint64_t payload = n * chunk_.frame_bytes;
    std::memcpy(head + 8, &payload, 8);
    uint32_t crc = crc32(head, sizeof(head));
    sink_.write(head, sizeof(head));
    for (int s = 0; s < kNumSections; ++s) {
      std::vector<uint8_t>& v = staged_[s];
      if (v.size() != n * chunk_.frame_bytes_of[s]) {
        fail("{}: internal error: chunk {} section {} holds {} bytes, expected {}", where_, chunks_, kSectionNames[s],
             v.size(), n * chunk_.frame_bytes_of[s]);
      }
      if (v.empty()) continue;
      crc = crc32(v.data(), v.size(), crc);
      sink_.write(v.data(), v.size());
      v.clear();
    }
    sink_.write(&crc, kCrcBytes);
    ++chunks_;
    staged_frames_ = 0;
  }

  ByteSink& sink_;
  std::string where_;
  MotionDatabase layout_;  // metadata only
  int chunk_frames_;
  ChunkLayout chunk_;
  std::vector<uint8_t> header_;  // the whole header segment, patched by finish()
  std::array<std::vector<uint8_t>, kNumSections> staged_;
  int staged_frames_ = 0;
  int64_t frames_ = 0;
  uint32_t chunks_ = 0;
  std::vector<ClipRange> ranges_;
  bool finished_ = false, broken_ = false;
};

// ------------------------------------------------------------ version 4 reader

// Sequential bytes from memory or a file, with the truncation message.
class ByteSource {
 public:
  ByteSource(std::string name, uint64_t size) : name_(std::move(name)), size_(size) {}
  virtual ~ByteSource() = default;
  const std::string& name() const { return name_; }
  uint64_t size() const { return size_; }
  uint64_t pos() const { return pos_; }
  uint64_t remaining() const { return size_ - pos_; }
  // Exactly `n` bytes at the current position into `dst`.
  void read(void* dst, uint64_t n, const std::string& what) {
    if (n > remaining()) {
      fail("{}: truncated: {} needs {} bytes at offset {}, only {} remain", name_, what, n, pos_, remaining());
    }
    if (n > 0) do_read(dst, static_cast<size_t>(n));
    pos_ += n;
  }

 protected:
  virtual void do_read(void* dst, size_t n) = 0;
  std::string name_;
  uint64_t size_;
  uint64_t pos_ = 0;
};

class MemorySource : public ByteSource {
 public:
  MemorySource(const uint8_t* data, size_t size, std::string name) : ByteSource(std::move(name), size), data_(data) {}

 private:
  void do_read(void* dst, size_t n) override { std::memcpy(dst, data_ + pos_, n); }
  const uint8_t* data_;
};

class FileSource : public ByteSource {
 public:
  FileSource(const std::string& path, int fd, uint64_t size) : ByteSource(path, size), fd_(fd) {}

 private:
  void do_read(void* dst, size_t n) override {
    auto* p = static_cast<uint8_t*>(dst);
    uint64_t at = pos_;
    while (n > 0) {
      const ssize_t got = ::read(fd_, p, std::min(n, size_t{1} << 30));
      if (got < 0) {
        if (errno == EINTR) continue;
        fail("{}: read error at offset {}: {}", name_, at, std::strerror(errno));
      }
      if (got == 0) fail("{}: truncated: the file ended at offset {} while being read (did it shrink?)", name_, at);
      p += got;
      at += static_cast<uint64_t>(got);
      n -= static_cast<size_t>(got);
    }
  }
  int fd_;
};

// Reads a chunk section straight into `dst`, continuing `crc` over it, in
// pieces that are still in cache when the CRC runs over them.
void read_section(ByteSource& in, void* dst, size_t bytes, uint32_t& crc, const std::string& what) {
  constexpr size_t kPiece = size_t{256} << 10;
  auto* p = static_cast<uint8_t*>(dst);
  for (size_t done = 0; done < bytes;) {
    const size_t n = std::min(kPiece, bytes - done);
    in.read(p + done, n, what);
    crc = crc32(p + done, n, crc);
    done += n;
  }
}

void check_crc(uint32_t actual, const uint8_t* stored_at, const std::string& source, const std::string& what) {
  uint32_t stored;
  std::memcpy(&stored, stored_at, kCrcBytes);
  if (stored != actual) {
    fail("{}: corrupt: {}: CRC-32 {:08x} does not match the stored {:08x}", source, what, actual, stored);
  }
}

// A version-4 file from its first byte.
MotionDatabase decode_v4(ByteSource& in) {
  const std::string& src = in.name();
  // Header segment.
  std::vector<uint8_t> header(kSegmentHead);
  in.read(header.data(), kSegmentHead, "the .tadb header");
  uint64_t hpayload;
  std::memcpy(&hpayload, header.data() + 8, 8);
  if (hpayload > kMaxHeaderPayload) {
    fail("{}: corrupt: the header says its payload is {} bytes, more than the cap of {}", src, hpayload, kMaxHeaderPayload);
  }
  if (hpayload + kCrcBytes > in.remaining()) {
    fail("{}: truncated: the header needs {} bytes at offset {} (payload and CRC), only {} remain", src,
         hpayload + kCrcBytes, in.pos(), in.remaining());
  }
  header.resize(kSegmentHead + hpayload + kCrcBytes);
  in.read(header.data() + kSegmentHead, hpayload + kCrcBytes, "the .tadb header");
  check_crc(crc32(header.data(), header.size() - kCrcBytes), header.data() + header.size() - kCrcBytes, src,
            fmt::format("the header (offset 0, {} bytes)", header.size()));

  BinaryReader r(header.data() + kSegmentHead, static_cast<size_t>(hpayload), src);
  MotionDatabase db;
  const uint64_t frames = r.get<uint64_t>("frame count");
  const uint32_t chunk_frames = r.get<uint32_t>("chunk size");
  db.profile = r.get_string("profile name");
  db.fps = r.get<float>("fps");
  db.num_bones = r.get<int32_t>("bone count");
  if (frames == kUnfinishedFrames) {
    fail("{}: truncated: the header's frame count was never written (a write that did not commit, killed part-way?)",
         src);
  }
  if (frames > static_cast<uint64_t>(INT_MAX) || db.num_bones <= 0 || db.num_bones > kMaxBones) {
    fail("{}: corrupt: the header says {} frames, {} bones (at most {} and {})", src, frames, db.num_bones, INT_MAX, kMaxBones);
  }
  if (chunk_frames == 0 || chunk_frames > static_cast<uint32_t>(kTadbMaxChunkFrames)) {
    fail("{}: corrupt: the header says chunks of {} frames (1 to {})", src, chunk_frames, kTadbMaxChunkFrames);
  }
  db.num_frames = static_cast<int>(frames);
  const size_t nb = static_cast<size_t>(db.num_bones);
  get_skeleton(r, nb, db.skeleton, src);
  get_contact_bones(r, nb, db.contact_bones, src);
  const uint32_t channels = r.get<uint32_t>("phase channel count");
  const float window_s = r.get<float>("phase window");
  if (channels > 256) fail("{}: corrupt: {} phase channels (at most 256)", src, channels);
  if (r.remaining() != 0) fail("{}: corrupt: {} unexpected bytes at the end of the header", src, r.remaining());

  // Every size is known now: the file must hold them before anything is reserved.
  const size_t nc = db.contact_bones.size(), np = channels;
  const ChunkLayout chunk(nb, nc, np);
  const uint64_t nchunks = chunk_count(frames, chunk_frames);
  const uint64_t data_end = in.pos() + nchunks * (kSegmentHead + kCrcBytes) + frames * chunk.frame_bytes;
  if (data_end + kSegmentHead + kMinTrailerPayload + kCrcBytes > in.size()) {
    fail("{}: truncated: the header promises {} frames of {} bytes in {} chunks, ending at offset {}, and a trailer; "
         "the file holds {} bytes",
         src, frames, chunk.frame_bytes, nchunks, data_end, in.size());
  }
  const size_t n = static_cast<size_t>(frames) * nb;
  db.bone_positions.resize(n);
  db.bone_rotations.resize(n);
  db.bone_velocities.resize(n);
  db.bone_angular_velocities.resize(n);
  db.contacts.resize(static_cast<size_t>(frames) * nc);
  db.gait_speed.resize(static_cast<size_t>(frames));
  db.gait_direction.resize(static_cast<size_t>(frames));
  PhaseData& ph = db.phases;
  if (channels > 0) {
    ph.channels = static_cast<int>(channels);
    ph.window_s = window_s;
    const size_t m = static_cast<size_t>(frames) * np;
    for (std::vector<float>* v : {&ph.phase, &ph.frequency, &ph.amplitude, &ph.offset}) v->resize(m);
    ph.manifold.resize(2 * m);
  }

  // Chunks, straight into the arrays.
  for (uint64_t k = 0; k < nchunks; ++k) {
    const uint64_t first = k * chunk_frames;
    const size_t count = static_cast<size_t>(std::min<uint64_t>(chunk_frames, frames - first));
    const uint64_t at = in.pos();
    const std::string where = fmt::format("chunk {} of {} (frames {} to {}) at offset {}", k, nchunks, first,
                                          first + count - 1, at);
    uint8_t head[kSegmentHead];
    in.read(head, kSegmentHead, where);
    uint32_t index;
    uint64_t payload;
    std::memcpy(&index, head + 4, 4);
    std::memcpy(&payload, head + 8, 8);
    const uint64_t expect = count * chunk.frame_bytes;
    if (std::memcmp(head, kChunkTag, 4) != 0 || index != k || payload != expect) {
      fail("{}: corrupt: {}: expected tag 'CHNK', index {} and {} payload bytes, found '{}', {} and {}", src, where, k,
           expect, tag_text(head), index, payload);
    }
    uint32_t crc = crc32(head, kSegmentHead);
    const size_t f0 = static_cast<size_t>(first);
    const size_t i0 = f0 * nb, bn = count * nb;
    read_section(in, db.bone_positions.data() + i0, bn * 12, crc, where);
    Quat* q = db.bone_rotations.data() + i0;
    read_section(in, q, bn * 16, crc, where);
    for (size_t i = 0; i < bn; ++i) {  // w, x, y, z in the file; x, y, z, w in Eigen
      float wxyz[4];
      std::memcpy(wxyz, &q[i], 16);
      q[i] = Quat(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    }
    read_section(in, db.bone_velocities.data() + i0, bn * 12, crc, where);
    read_section(in, db.bone_angular_velocities.data() + i0, bn * 12, crc, where);
    read_section(in, db.contacts.data() + f0 * nc, count * nc, crc, where);
    read_section(in, db.gait_speed.data() + f0, count, crc, where);
    read_section(in, db.gait_direction.data() + f0, count, crc, where);
    if (np > 0) {
      const size_t p0 = f0 * np, pn = count * np;
      for (std::vector<float>* v : {&ph.phase, &ph.frequency, &ph.amplitude, &ph.offset}) {
        read_section(in, v->data() + p0, pn * 4, crc, where);
      }
      read_section(in, ph.manifold.data() + 2 * p0, pn * 8, crc, where);
    }
    uint8_t stored[kCrcBytes];
    in.read(stored, kCrcBytes, where);
    check_crc(crc, stored, src, where);
  }

  // Trailer.
  const uint64_t at = in.pos();
  const std::string where = fmt::format("the trailer at offset {}", at);
  std::vector<uint8_t> trailer(kSegmentHead);
  in.read(trailer.data(), kSegmentHead, where);
  uint32_t count;
  uint64_t tpayload;
  std::memcpy(&count, trailer.data() + 4, 4);
  std::memcpy(&tpayload, trailer.data() + 8, 8);
  if (std::memcmp(trailer.data(), kTrailerTag, 4) != 0 || count != nchunks) {
    fail("{}: corrupt: {}: expected tag 'TEND' and chunk count {}, found '{}' and {}", src, where, nchunks,
         tag_text(trailer.data()), count);
  }
  if (tpayload > in.remaining() || in.remaining() - tpayload < kCrcBytes) {
    fail("{}: truncated or corrupt: {} says {} payload bytes and its CRC follow, only {} remain", src, where, tpayload,
         in.remaining());
  }
  if (in.remaining() - tpayload > kCrcBytes) {
    fail("{}: corrupt or padded: {} unexpected bytes after {} ({} payload bytes)", src,
         in.remaining() - tpayload - kCrcBytes, where, tpayload);
  }
  trailer.resize(kSegmentHead + tpayload + kCrcBytes);
  in.read(trailer.data() + kSegmentHead, tpayload + kCrcBytes, where);
  check_crc(crc32(trailer.data(), trailer.size() - kCrcBytes), trailer.data() + trailer.size() - kCrcBytes, src, where);
  BinaryReader t(trailer.data() + kSegmentHead, static_cast<size_t>(tpayload), src);
  const uint64_t tframes = t.get<uint64_t>("trailer frame count");
  if (tframes != frames) fail("{}: corrupt: {} counts {} frames, the header {}", src, where, tframes, frames);
  get_ranges(t, frames, db.ranges, src);
  get_features(t, db.features, src);
  if (t.remaining() != 0) fail("{}: corrupt: {} unexpected bytes at the end of {}", src, t.remaining(), where);
  try {
    db.validate();
  } catch (const Error& e) {
    fail("{}: invalid content: {}", src, e.what());
  }
  return db;
}

bool is_v4(const uint8_t* head, size_t size) {
  uint32_t version = 0;
  if (size < 8 || std::memcmp(head, kMagic, 4) != 0) return false;
  std::memcpy(&version, head + 4, 4);
  return version == 4;
}

FrameSpec tadb_spec() {
  FrameSpec spec;
  spec.magic = kMagic;
  spec.what = ".tadb";
  spec.min_version = 1;
  spec.max_version = kTadbVersion;
  spec.version_fix = "re-import the source";
  return spec;
}
}  // namespace

std::vector<uint8_t> serialize_tadb_v3(const MotionDatabase& db) {
  db.validate();
  BinaryWriter w;
  begin_frame(w, kMagic, 3);
  w.put_string(db.profile);
  w.put<float>(db.fps);
  w.put<int32_t>(db.num_frames);
  w.put<int32_t>(db.num_bones);
  put_skeleton(w, db.skeleton);
  put_vec3s(w, db.bone_positions);
  put_quats_wxyz(w, db.bone_rotations);
  put_vec3s(w, db.bone_velocities);
  put_vec3s(w, db.bone_angular_velocities);
  put_contact_bones(w, db.contact_bones);
  w.put_array(db.contacts);
  for (GaitSpeed g : db.gait_speed) w.put<uint8_t>(static_cast<uint8_t>(g));
  for (GaitDirection g : db.gait_direction) w.put<uint8_t>(static_cast<uint8_t>(g));
  put_ranges(w, db.ranges);
  put_features(w, db.features);
  const PhaseData& ph = db.phases;
  w.put<uint8_t>(ph.empty() ? 0 : 1);
  if (!ph.empty()) {
    w.put<uint32_t>(static_cast<uint32_t>(ph.channels));
    w.put<float>(ph.window_s);
    for (const std::vector<float>* v : {&ph.phase, &ph.frequency, &ph.amplitude, &ph.offset, &ph.manifold}) {
      w.put_array(*v);
    }
  }
  end_frame(w);
  return std::move(w.bytes());
}

std::vector<uint8_t> serialize_tadb(const MotionDatabase& db, int chunk_frames) {
  MemorySink sink;
  TadbEncoder enc(sink, db, chunk_frames, "serialize_tadb");
  enc.append(db, true);
  enc.finish(db.features);
  return std::move(sink.bytes);
}

MotionDatabase deserialize_tadb(const uint8_t* data, size_t size, const std::string& source) {
  if (size >= kFrameHeaderBytes + kCrcBytes && is_v4(data, size)) {
    MemorySource in(data, size, source);
    return decode_v4(in);
  }
  // Refusals of the prefix (empty, short, magic, version) and versions 1 to 3.
  return decode_v1_to_v3(unframe(data, size, source, tadb_spec()), source);
}

struct TadbWriter::Impl {
  Impl(const std::string& path, const MotionDatabase& layout, int chunk_frames)
      : checked((check_layout(layout, chunk_frames, path), true)),
        file(path),
        sink(file),
        encoder(sink, layout, chunk_frames, path) {}
  bool checked;  // before the temporary is created
  AtomicFileWriter file;
  FileSink sink;
  TadbEncoder encoder;
};

TadbWriter::TadbWriter(const std::string& path, const MotionDatabase& layout, int chunk_frames)
    : impl_(std::make_unique<Impl>(path, layout, chunk_frames)) {}

TadbWriter::~TadbWriter() = default;

void TadbWriter::append(const MotionDatabase& part) { impl_->encoder.append(part); }

int TadbWriter::frames() const { return impl_->encoder.frames(); }

const std::string& TadbWriter::path() const { return impl_->file.path(); }

void TadbWriter::commit(const FeatureNormalisation& features, const std::vector<AtomicFileWriter*>& companions) {
  impl_->encoder.finish(features);
  std::vector<AtomicFileWriter*> files{&impl_->file};
  files.insert(files.end(), companions.begin(), companions.end());
  AtomicFileWriter::commit_together(files);
}

void save_tadb(const std::string& path, const MotionDatabase& db, int chunk_frames) {
  // A TadbWriter's steps, with the messages of a whole database.
  AtomicFileWriter file((check_layout(db, chunk_frames, path), path));
  FileSink sink(file);
  TadbEncoder encoder(sink, db, chunk_frames, path);
  encoder.append(db, true);
  encoder.finish(db.features);
  file.commit();
}

MotionDatabase load_tadb(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail("{}: cannot open for reading: {}", path, std::strerror(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) fail("{}: cannot determine the file size: {}", path, std::strerror(errno));
  if (S_ISDIR(st.st_mode)) fail("{}: is a directory, expected a file", path);
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  uint8_t head[8] = {};
  if (size >= kFrameHeaderBytes + kCrcBytes && ::pread(fd, head, sizeof(head), 0) == static_cast<ssize_t>(sizeof(head)) &&
      is_v4(head, sizeof(head))) {
#ifdef POSIX_FADV_SEQUENTIAL
    ::posix_fadvise(fd, 0, 0, POSIX_FADV_SEQUENTIAL);
#endif
    FileSource in(path, fd, size);
    return decode_v4(in);
  }
  // Versions 1 to 3 and the refusals of a broken prefix: one framed body, read whole.
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxWholeFile);
  return deserialize_tadb(bytes.data(), bytes.size(), path);
}

bool is_tadb_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char m[4] = {0, 0, 0, 0};
  in.read(m, 4);
  return in.gcount() == 4 && std::memcmp(m, kMagic, 4) == 0;
}

}  // namespace trajaug
