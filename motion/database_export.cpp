#include "motion/database_export.h"

#include <cmath>
#include <filesystem>

#include "motion/bvh.h"
#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {
// A range source comes from file stems or synthesis and may hold anything; keep
// the file name inside `dir` and portable.
std::string file_safe(const std::string& s) {
  std::string out;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    out.push_back(ok ? c : '_');
  }
  if (out.empty() || out.find_first_not_of('.') == std::string::npos) out = "range" + out;
  return out;
}
}  // namespace

Skeleton capture_skeleton(const MotionDatabase& db) {
  const int nb = db.skeleton.num_bones();
  if (nb < 2) fail("database export: the skeleton has {} bones; expected the simulation bone and a capture skeleton", nb);
  return drop_root_bone(db.skeleton);
}

Clip range_clip(const MotionDatabase& db, int range) {
  if (range < 0 || range >= static_cast<int>(db.ranges.size())) {
    fail("database export: range {} does not exist; the database has {} ranges", range, db.ranges.size());
  }
  const ClipRange& cr = db.ranges[range];
  const int nb = db.num_bones;
  if (nb < 2) fail("database export: the skeleton has {} bones; expected the simulation bone and a capture skeleton", nb);
  Clip clip;
  clip.name = cr.source;
  clip.fps = db.fps;
  clip.mirrored = cr.mirrored;
  clip.resize(cr.length(), nb - 1);
  for (int f = 0; f < cr.length(); ++f) {
    const size_t o = db.index(cr.start + f, 0);
    const Vec3& sim_pos = db.bone_positions[o];
    const Quat& sim_rot = db.bone_rotations[o];
    for (int j = 1; j < nb; ++j) {
      Vec3 p = db.bone_positions[o + j];
      Quat q = db.bone_rotations[o + j];
      // Undo the builder's root split: the capture root's transform is relative
      // to the simulation bone, so fold that back in to get the world transform.
      if (db.skeleton.parents[j] == 0) {
        p = sim_rot * p + sim_pos;
        q = (sim_rot * q).normalized();
      }
      clip.pos(f, j - 1) = p;
      clip.rot(f, j - 1) = q;
    }
  }
  return clip;
}

std::vector<std::string> export_database_bvh(const MotionDatabase& db, const std::string& dir, float units_to_m) {
  if (!(units_to_m > 0.0f) || !std::isfinite(units_to_m)) {
    fail("{}: BVH export unit {} m must be positive", dir, units_to_m);
  }
  db.validate();
  const Skeleton skeleton = capture_skeleton(db);
  StagedDirectory staged(dir);  // every range appears, or none
  const EulerOrder order = EulerOrder::parse("ZYX");
  for (size_t r = 0; r < db.ranges.size(); ++r) {
    const ClipRange& cr = db.ranges[r];
    const std::string name = file_safe(cr.source) + (cr.mirrored ? "_mirror" : "") + "_r" + std::to_string(r) + ".bvh";
    const Clip clip = range_clip(db, static_cast<int>(r));
    // BVH carries translations only on the root; every other joint's comes from
    // its OFFSET. A mirrored range has the other side's bone lengths (mirroring
    // swaps left and right, and real skeletons are not exactly symmetric), so
    // the skeleton's offsets would bend it by centimetres: take the range's own
    // frame-0 local translations, which are constant over imported clips.
    Skeleton range_skeleton = skeleton;
    for (int j = 0; j < clip.num_bones; ++j) {
      if (range_skeleton.parents[j] >= 0 && clip.num_frames > 0) range_skeleton.offsets[j] = clip.pos(0, j);
    }
    write_bvh(staged.path(name), clip_to_bvh(range_skeleton, clip, units_to_m, order));
  }
  return staged.commit();
}

}  // namespace trajaug
