#include "motion/holden_io.h"

#include <cmath>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/gait_label.h"

namespace trajaug {

namespace {
constexpr int64_t kMaxFile = int64_t{16} << 30;
// The same joint cap as .tadb: it also keeps F * B * 4 far from size_t overflow.
constexpr uint32_t kMaxBones = 4096;

// Reads one `uint32 F, uint32 B, float32[F*B*dims]` block; the first block fixes
// F and B (passed as 0) and every later one must repeat them.
std::vector<float> get_block(BinaryReader& r, uint32_t& frames, uint32_t& bones, int dims, const char* what) {
  const std::string count_what = std::string(what) + " counts";
  const uint32_t f = r.get<uint32_t>(count_what.c_str());
  const uint32_t b = r.get<uint32_t>(count_what.c_str());
  if (frames == 0 && bones == 0) {
    if (f == 0) fail("{}: corrupt: {} block declares 0 frames; expected at least 1", r.source(), what);
    if (b == 0 || b > kMaxBones) fail("{}: corrupt: {} block declares {} bones; expected 1 to {}", r.source(), what, b, kMaxBones);
    frames = f;
    bones = b;
  } else if (f != frames || b != bones) {
    fail("{}: inconsistent counts: {} block is {} frames x {} bones, expected {} x {} (as the positions)", r.source(), what,
         f, b, frames, bones);
  }
  std::vector<float> raw;
  r.get_array(raw, static_cast<size_t>(f) * b * dims, what);
  for (size_t i = 0; i < raw.size(); ++i) {
    if (!std::isfinite(raw[i])) {
      fail("{}: {} of frame {} bone {} is not finite ({})", r.source(), what, i / dims / b, i / dims % b, raw[i]);
    }
  }
  return raw;
}

std::vector<int32_t> get_int_array(BinaryReader& r, uint32_t max_count, const char* what) {
  const std::string count_what = std::string(what) + " count";
  const uint32_t n = r.get<uint32_t>(count_what.c_str());
  if (n > max_count) fail("{}: corrupt: {} count {} exceeds {}", r.source(), what, n, max_count);
  std::vector<int32_t> out;
  r.get_array(out, n, what);
  return out;
}
}  // namespace

void save_holden_database(const std::string& path, const MotionDatabase& db) {
  try {
    db.validate();
  } catch (const Error& e) {
    fail("{}: refusing to write an invalid database: {}", path, e.what());
  }
  const uint32_t nf = static_cast<uint32_t>(db.num_frames);
  const uint32_t nb = static_cast<uint32_t>(db.num_bones);
  BinaryWriter w;
  w.bytes().reserve(static_cast<size_t>(nf) * nb * 13 * sizeof(float) + 1024);
  w.put(nf);
  w.put(nb);
  put_vec3s(w, db.bone_positions);
  w.put(nf);
  w.put(nb);
  put_vec3s(w, db.bone_velocities);
  w.put(nf);
  w.put(nb);
  put_quats_wxyz(w, db.bone_rotations);
  w.put(nf);
  w.put(nb);
  put_vec3s(w, db.bone_angular_velocities);
  w.put(nb);
  for (int p : db.skeleton.parents) w.put<int32_t>(p);
  const uint32_t nr = static_cast<uint32_t>(db.ranges.size());
  w.put(nr);
  for (const ClipRange& r : db.ranges) w.put<int32_t>(r.start);
  w.put(nr);
  for (const ClipRange& r : db.ranges) w.put<int32_t>(r.stop);
  w.put(nf);
  w.put(static_cast<uint32_t>(db.contact_bones.size()));
  w.put_array(db.contacts);
  write_file_atomic(path, w.bytes().data(), w.bytes().size());
}

MotionDatabase load_holden_database(const std::string& path, const std::vector<std::string>& names,
                                    const SkeletonProfile* profile, float fps) {
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("{}: frame rate {} must be positive", path, fps);
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxFile);
  BinaryReader r(bytes.data(), bytes.size(), path);

  uint32_t nf = 0, nb = 0;
  const std::vector<float> pos = get_block(r, nf, nb, 3, "bone positions");
  const std::vector<float> vel = get_block(r, nf, nb, 3, "bone velocities");
  const std::vector<float> rot = get_block(r, nf, nb, 4, "bone rotations");
  const std::vector<float> angvel = get_block(r, nf, nb, 3, "bone angular velocities");
  const std::vector<int32_t> parents = get_int_array(r, kMaxBones, "bone parents");
  if (parents.size() != nb) fail("{}: inconsistent counts: {} bone parents for {} bones", path, parents.size(), nb);
  const std::vector<int32_t> starts = get_int_array(r, nf, "range starts");
  const std::vector<int32_t> stops = get_int_array(r, nf, "range stops");
  if (starts.size() != stops.size()) {
    fail("{}: inconsistent counts: {} range starts but {} range stops", path, starts.size(), stops.size());
  }
  const uint32_t cf = r.get<uint32_t>("contact counts");
  const uint32_t nc = r.get<uint32_t>("contact counts");
  if (cf != nf) fail("{}: inconsistent counts: contact block has {} frames, expected {}", path, cf, nf);
  if (nc > nb) fail("{}: corrupt: {} contact joints for {} bones", path, nc, nb);
  std::vector<uint8_t> contacts;
  r.get_array(contacts, static_cast<size_t>(nf) * nc, "contact states");
  if (r.remaining() != 0) fail("{}: corrupt: {} unexpected bytes after the contact states", path, r.remaining());

  // Bone 0 is the simulation bone (world space) and every other bone hangs below
  // it, so its transforms are relative to it: the database's convention.
  for (uint32_t j = 0; j < nb; ++j) {
    const int p = parents[j];
    if (j == 0 ? p != -1 : (p < 0 || p >= static_cast<int>(j))) {
      fail("{}: corrupt: bone {} has parent {}; expected {}", path, j, p,
           j == 0 ? "-1 (bone 0 is the simulation bone)" : "a bone before it (0 to " + std::to_string(j - 1) + ")");
    }
  }
  int expect = 0;
  for (size_t i = 0; i < starts.size(); ++i) {
    if (starts[i] != expect || stops[i] <= starts[i]) {
      fail("{}: corrupt: range {} is [{}, {}); expected it to start at {} and be non-empty (ranges tile the frames in order)",
           path, i, starts[i], stops[i], expect);
    }
    expect = stops[i];
  }
  if (expect != static_cast<int>(nf)) fail("{}: corrupt: the ranges cover {} frames of {}", path, expect, nf);
  for (size_t i = 0; i < contacts.size(); ++i) {
    if (contacts[i] > 1) fail("{}: corrupt: contact state {} at frame {} is not 0 or 1", path, contacts[i], i / nc);
  }
  if (!names.empty() && names.size() != nb) {
    fail("{}: {} bone names given for a file of {} bones", path, names.size(), nb);
  }

  MotionDatabase db;
  db.profile = profile ? profile->name : "";
  db.fps = fps;
  db.num_frames = static_cast<int>(nf);
  db.num_bones = static_cast<int>(nb);
  db.bone_positions = vec3s_from_floats(pos);
  db.bone_velocities = vec3s_from_floats(vel);
  db.bone_rotations = quats_from_wxyz(rot);
  db.bone_angular_velocities = vec3s_from_floats(angvel);
  db.contacts = std::move(contacts);

  // The file has no rest pose: frame 0's local positions are the best offsets
  // it offers (exact for joints without translation channels).
  Skeleton& s = db.skeleton;
  for (uint32_t j = 0; j < nb; ++j) {
    s.names.push_back(names.empty() ? "bone" + std::to_string(j) : names[j]);
    s.parents.push_back(parents[j]);
    s.offsets.push_back(j == 0 ? Vec3::Zero() : db.bone_positions[j]);
  }

  if (profile) {
    // The profile names capture joints, so apply it to the capture skeleton
    // (bone 0 dropped) and shift its indices up, as build_clip_database does.
    Skeleton cap = drop_root_bone(s);
    try {
      profile->apply(cap);
    } catch (const Error& e) {
      fail("{}: {}", path, e.what());
    }
    s = add_root_bone(cap, s.names[0]);
    db.contact_bones = s.detect_contact_joints();
    if (db.contact_bones.size() != nc) {
      fail("{}: the file holds contact states of {} joints but profile '{}' has {} detect contacts", path, nc,
           profile->name, db.contact_bones.size());
    }
  } else if (nc > 0) {
    // Which joints the contact columns belong to is only known through a profile.
    fail("{}: the file holds contact states of {} joints but no skeleton profile was given to say which joints they are; "
         "pass the profile the database was built with",
         path, nc);
  }

  // The format has no labels: re-infer them as the importer does, from the
  // simulation bone's speed and its velocity-vs-facing angle.
  const GaitThresholds thresholds = profile ? profile->gait : GaitThresholds{};
  db.gait_speed.resize(nf);
  db.gait_direction.resize(nf);
  for (uint32_t f = 0; f < nf; ++f) {
    const size_t i = static_cast<size_t>(f) * nb;
    const GaitLabel g = gait_from_velocity(db.bone_velocities[i], db.bone_rotations[i] * Vec3::UnitZ(), thresholds);
    db.gait_speed[f] = g.speed;
    db.gait_direction[f] = g.direction;
  }

  const std::string stem = std::filesystem::path(path).stem().string();
  for (size_t i = 0; i < starts.size(); ++i) db.ranges.push_back({starts[i], stops[i], stem + "_r" + std::to_string(i), false});

  // The format has no foot-skating thresholds: set them as an import does (a
  // calibrating profile measures them from this motion, so a database exported
  // and loaded back gets the same values).
  if (profile) {
    try {
      spdlog::info("import: {}", calibrate_contact_thresholds(db, *profile).summary());
    } catch (const Error& e) {
      fail("{}: {}", path, e.what());
    }
  }

  try {
    db.validate();
  } catch (const Error& e) {
    fail("{}: invalid content: {}", path, e.what());
  }
  return db;
}

}  // namespace trajaug
