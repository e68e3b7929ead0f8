#include "eval/foot_skating.h"

#include "motion/error.h"

namespace trajaug {

namespace {

// Sum over frames of Eq. (5)'s inner sum, for one contiguous run of frames.
double skating_sum(const Skeleton& s, const std::vector<Vec3>& wp, int first, int frames, float fps) {
  const int nb = s.num_bones();
  double sum = 0.0;
  if (frames < 2) return 0.0;
  auto at = [&](int f, int j) -> const Vec3& { return wp[static_cast<size_t>(first + f) * nb + j]; };
  for (int f = 0; f < frames; ++f) {
    const int a = f > 0 ? f - 1 : f, b = f + 1 < frames ? f + 1 : f;
    const double dt = (b - a) / static_cast<double>(fps);
    for (const ContactJoint& c : s.roles.contacts) {
      if (at(f, c.joint).y() >= c.height_threshold_m) continue;  // I[pos_j,y < h_j]
      sum += (at(b, c.joint) - at(a, c.joint)).norm() / dt;      // |v_j|
    }
  }
  return sum;
}

FootSkating finish(double sum, int frames) {
  FootSkating out;
  out.frames = frames;
  out.metres_per_second = frames > 0 ? sum / frames : 0.0;  // Eq. (5): (1/T) sum_t
  out.metres_per_frame_30hz = out.metres_per_second / 30.0;
  return out;
}

}  // namespace

FootSkating foot_skating(const Skeleton& skeleton, const std::vector<Vec3>& world_positions, int frames, float fps) {
  if (world_positions.size() != static_cast<size_t>(frames) * skeleton.num_bones()) {
    fail("foot skating: {} positions for {} frames of {} bones", world_positions.size(), frames, skeleton.num_bones());
  }
  if (skeleton.roles.contacts.empty()) fail("foot skating: the skeleton has no contact joints (apply a profile)");
  if (!(fps > 0.0f)) fail("foot skating: frame rate {} is not positive", fps);
  return finish(skating_sum(skeleton, world_positions, 0, frames, fps), frames);
}

FootSkating foot_skating(const MotionDatabase& db) {
  if (db.skeleton.roles.contacts.empty()) fail("foot skating: the database skeleton has no contact joints");
  std::vector<Vec3> wp(static_cast<size_t>(db.num_frames) * db.num_bones), v(db.num_bones), av(db.num_bones);
  std::vector<Quat> r(db.num_bones);
  for (int f = 0; f < db.num_frames; ++f) {
    database_world(db, f, &wp[static_cast<size_t>(f) * db.num_bones], r.data(), v.data(), av.data());
  }
  double sum = 0.0;
  for (const ClipRange& range : db.ranges) sum += skating_sum(db.skeleton, wp, range.start, range.length(), db.fps);
  return finish(sum, db.num_frames);
}

std::string contact_thresholds_text(const Skeleton& s) {
  std::string out;
  for (const ContactJoint& c : s.roles.contacts) {
    const std::string name = c.joint >= 0 && c.joint < s.num_bones() ? s.names[c.joint] : "?";
    out += fmt::format("{}{} {:.1f} cm", out.empty() ? "" : ", ", name, 100.0f * c.height_threshold_m);
  }
  return out;
}

}  // namespace trajaug
