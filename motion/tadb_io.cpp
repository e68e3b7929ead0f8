#include "motion/tadb_io.h"

#include <cstring>
#include <fstream>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {
constexpr char kMagic[4] = {'T', 'A', 'D', 'B'};
constexpr int64_t kMaxFile = int64_t{16} << 30;

std::vector<Vec3> get_vec3s(BinaryReader& r, size_t n, const char* what) {
  std::vector<float> raw;
  r.get_array(raw, n * 3, what);
  return vec3s_from_floats(raw);
}
std::vector<Quat> get_quats(BinaryReader& r, size_t n, const char* what) {
  std::vector<float> raw;
  r.get_array(raw, n * 4, what);
  return quats_from_wxyz(raw);
}
}  // namespace

std::vector<uint8_t> serialize_tadb(const MotionDatabase& db) {
  db.validate();
  BinaryWriter w;
  begin_frame(w, kMagic, kTadbVersion);
  w.put_string(db.profile);
  w.put<float>(db.fps);
  w.put<int32_t>(db.num_frames);
  w.put<int32_t>(db.num_bones);
  const Skeleton& s = db.skeleton;
  for (int j = 0; j < db.num_bones; ++j) w.put_string(s.names[j]);
  for (int j = 0; j < db.num_bones; ++j) w.put<int32_t>(s.parents[j]);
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
  put_vec3s(w, db.bone_positions);
  put_quats_wxyz(w, db.bone_rotations);
  put_vec3s(w, db.bone_velocities);
  put_vec3s(w, db.bone_angular_velocities);
  w.put<uint32_t>(static_cast<uint32_t>(db.contact_bones.size()));
  for (int b : db.contact_bones) w.put<int32_t>(b);
  w.put_array(db.contacts);
  for (GaitSpeed g : db.gait_speed) w.put<uint8_t>(static_cast<uint8_t>(g));
  for (GaitDirection g : db.gait_direction) w.put<uint8_t>(static_cast<uint8_t>(g));
  w.put<uint32_t>(static_cast<uint32_t>(db.ranges.size()));
  for (const ClipRange& cr : db.ranges) {
    w.put<int32_t>(cr.start);
    w.put<int32_t>(cr.stop);
    w.put_string(cr.source);
    w.put<uint8_t>(cr.mirrored ? 1 : 0);
  }
  const FeatureNormalisation& fn = db.features;
  w.put<uint8_t>(fn.empty() ? 0 : 1);
  if (!fn.empty()) {
    w.put<uint32_t>(static_cast<uint32_t>(fn.blocks.size()));
    w.put_array(fn.blocks);
    w.put_array(fn.weights);
    w.put<uint32_t>(static_cast<uint32_t>(fn.trajectory_offsets.size()));
    w.put_array(fn.trajectory_offsets);
    w.put<uint32_t>(static_cast<uint32_t>(fn.offset.size()));
    w.put_array(fn.offset);
    w.put_array(fn.scale);
  }
  const PhaseData& ph = db.phases;  // version 3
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

MotionDatabase deserialize_tadb(const uint8_t* data, size_t size, const std::string& source) {
  FrameSpec spec;
  spec.magic = kMagic;
  spec.what = ".tadb";
  spec.min_version = 1;
  spec.max_version = kTadbVersion;
  spec.version_fix = "re-import the source";
  const FramedBody framed = unframe(data, size, source, spec);
  const uint32_t version = framed.version;

  BinaryReader r(framed.data, framed.size, source);
  MotionDatabase db;
  db.profile = r.get_string("profile name");
  db.fps = r.get<float>("fps");
  db.num_frames = r.get<int32_t>("frame count");
  db.num_bones = r.get<int32_t>("bone count");
  if (db.num_frames < 0 || db.num_bones <= 0 || db.num_bones > 4096) {
    fail("{}: corrupt: {} frames, {} bones", source, db.num_frames, db.num_bones);
  }
  const size_t nb = static_cast<size_t>(db.num_bones);
  const size_t n = static_cast<size_t>(db.num_frames) * nb;
  Skeleton& s = db.skeleton;
  for (size_t j = 0; j < nb; ++j) s.names.push_back(r.get_string("bone name", 4096));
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
  db.bone_positions = get_vec3s(r, n, "bone positions");
  db.bone_rotations = get_quats(r, n, "bone rotations");
  db.bone_velocities = get_vec3s(r, n, "bone velocities");
  db.bone_angular_velocities = get_vec3s(r, n, "bone angular velocities");
  const uint32_t ncb = r.get<uint32_t>("contact bone count");
  if (ncb > nb) fail("{}: corrupt: {} contact bones for {} bones", source, ncb, nb);
  for (uint32_t c = 0; c < ncb; ++c) db.contact_bones.push_back(r.get<int32_t>("contact bone"));
  r.get_array(db.contacts, static_cast<size_t>(db.num_frames) * ncb, "contacts");
  std::vector<uint8_t> gs, gd;
  r.get_array(gs, db.num_frames, "gait speed labels");
  r.get_array(gd, db.num_frames, "gait direction labels");
  for (int f = 0; f < db.num_frames; ++f) {
    if (gs[f] >= kNumGaitSpeeds || gd[f] >= kNumGaitDirections) fail("{}: corrupt: frame {} has gait label {}/{}", source, f, gs[f], gd[f]);
    db.gait_speed.push_back(static_cast<GaitSpeed>(gs[f]));
    db.gait_direction.push_back(static_cast<GaitDirection>(gd[f]));
  }
  const uint32_t nranges = r.get<uint32_t>("range count");
  if (nranges > static_cast<uint32_t>(db.num_frames)) fail("{}: corrupt: {} ranges for {} frames", source, nranges, db.num_frames);
  for (uint32_t i = 0; i < nranges; ++i) {
    ClipRange cr;
    cr.start = r.get<int32_t>("range start");
    cr.stop = r.get<int32_t>("range stop");
    cr.source = r.get_string("range source", 4096);
    cr.mirrored = r.get<uint8_t>("range mirror flag") != 0;
    db.ranges.push_back(cr);
  }
  if (version >= 2 && r.get<uint8_t>("feature normalisation flag") != 0) {
    FeatureNormalisation& fn = db.features;
    const uint32_t nblocks = r.get<uint32_t>("feature block count");
    if (nblocks == 0 || nblocks > 64) fail("{}: corrupt: {} feature blocks", source, nblocks);
    r.get_array(fn.blocks, nblocks, "feature blocks");
    r.get_array(fn.weights, nblocks, "feature weights");
    const uint32_t noff = r.get<uint32_t>("trajectory offset count");
    if (noff > 64) fail("{}: corrupt: {} trajectory offsets", source, noff);
    r.get_array(fn.trajectory_offsets, noff, "trajectory offsets");
    const uint32_t dims = r.get<uint32_t>("feature dimension count");
    if (dims == 0 || dims > 4096) fail("{}: corrupt: {} feature dimensions", source, dims);
    r.get_array(fn.offset, dims, "feature offsets");
    r.get_array(fn.scale, dims, "feature scales");
  }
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

void save_tadb(const std::string& path, const MotionDatabase& db) {
  const std::vector<uint8_t> bytes = serialize_tadb(db);
  write_file_atomic(path, bytes.data(), bytes.size());
}

MotionDatabase load_tadb(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxFile);
  return deserialize_tadb(bytes.data(), bytes.size(), path);
}

bool is_tadb_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char m[4] = {0, 0, 0, 0};
  in.read(m, 4);
  return in.gcount() == 4 && std::memcmp(m, kMagic, 4) == 0;
}

}  // namespace trajaug
