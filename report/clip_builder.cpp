#include "report/clip_builder.h"

#include <limits>

#include "eval/foot_skating.h"
#include "motion/error.h"

namespace trajaug {

double FootSkatingTerms::mean_sum_mps() const {
  double sum = 0.0;
  for (double v : speed_mps) sum += v;
  return frames > 0 ? sum / frames : 0.0;
}

FootSkatingTerms foot_skating_terms(const Skeleton& s, const std::vector<Vec3>& wp, int frames, float fps) {
  foot_skating(s, wp, frames, fps);  // the same refusals (sizes, no contacts, rate)
  const int nb = s.num_bones();
  FootSkatingTerms t;
  t.frames = frames;
  t.contacts = static_cast<int>(s.roles.contacts.size());
  t.below.assign(static_cast<size_t>(frames) * t.contacts, 0);
  t.speed_mps.assign(t.below.size(), 0.0);
  auto at = [&](int f, int j) -> const Vec3& { return wp[static_cast<size_t>(f) * nb + j]; };
  // Eq. (5) as eval/foot_skating.cpp's skating_sum: a clip of one frame has no speed.
  for (int f = 0; f < frames; ++f) {
    const int a = f > 0 ? f - 1 : f, b = f + 1 < frames ? f + 1 : f;
    const double dt = (b - a) / static_cast<double>(fps);
    for (int c = 0; c < t.contacts; ++c) {
      const ContactJoint& cj = s.roles.contacts[c];
      if (at(f, cj.joint).y() >= cj.height_threshold_m) continue;  // I[pos_j,y < h_j]
      const size_t i = static_cast<size_t>(f) * t.contacts + c;
      t.below[i] = 1;
      if (frames >= 2) t.speed_mps[i] = (at(b, cj.joint) - at(a, cj.joint)).norm() / dt;  // |v_j|
    }
  }
  return t;
}

PlayerClip player_clip_from_world(const Skeleton& s, const std::vector<Vec3>& wp, int frames, float fps,
                                  const std::string& label) {
  const FootSkatingTerms terms = foot_skating_terms(s, wp, frames, fps);
  PlayerClip c;
  c.label = label;
  c.fps = fps;
  c.frames = frames;
  c.joint_names = s.names;
  c.parents = s.parents;
  c.root_joint = 0;
  for (const ContactJoint& cj : s.roles.contacts) {
    c.contact_joints.push_back(cj.joint);
    c.contact_thresholds_m.push_back(cj.height_threshold_m);
  }
  c.positions = wp;
  c.below = terms.below;
  c.skate_mps.assign(terms.speed_mps.begin(), terms.speed_mps.end());
  c.fs_m_per_frame_30hz = foot_skating(s, wp, frames, fps).metres_per_frame_30hz;
  c.responsiveness_s = std::numeric_limits<double>::quiet_NaN();
  return c;
}

PlayerClip player_clip_from_database(const MotionDatabase& db, int first, int count, const std::string& label) {
  if (count < 1 || first < 0 || first + count > db.num_frames) {
    fail("player clip '{}': frames {} to {} of a database of {} frames", label, first, first + count, db.num_frames);
  }
  const ClipRange* range = nullptr;
  for (const ClipRange& r : db.ranges) {
    if (first >= r.start && first < r.stop) range = &r;
  }
  if (range == nullptr || first + count > range->stop) {
    fail("player clip '{}': frames {} to {} cross a range boundary (range {} to {}); a clip must lie inside one range",
         label, first, first + count, range ? range->start : -1, range ? range->stop : -1);
  }
  std::vector<Vec3> wp(static_cast<size_t>(count) * db.num_bones), v(db.num_bones), av(db.num_bones);
  std::vector<Quat> rot(db.num_bones);
  for (int f = 0; f < count; ++f) {
    database_world(db, first + f, &wp[static_cast<size_t>(f) * db.num_bones], rot.data(), v.data(), av.data());
  }
  PlayerClip c = player_clip_from_world(db.skeleton, wp, count, db.fps, label);
  c.source = fmt::format("{}, frames {} to {} of the range at {:g} Hz", range->source, first - range->start,
                         first + count - range->start, db.fps);
  return c;
}

PlayerClip player_clip_from_run(const ControllerRecording& run, const Skeleton& skeleton, const TestSet& set,
                                const ControllerScore& score, const std::string& label) {
  if (set.controls.num_frames() != run.frames) {
    fail("player clip '{}': the run has {} frames, test set {} {}", label, run.frames, set.name, set.controls.num_frames());
  }
  PlayerClip c = player_clip_from_world(skeleton, run.world_positions, run.frames, run.fps, label);
  c.group = set.name;
  for (const ControlInput& in : set.controls.inputs) c.stick.push_back(Vec3(in.stick.x(), 0.0f, in.stick.z()));
  c.fs_m_per_frame_30hz = score.foot_skating.metres_per_frame_30hz;
  c.turns = score.responsiveness.turns;
  c.turns_completed = score.responsiveness.completed;
  c.responsiveness_s = score.responsiveness.completed > 0 ? score.responsiveness.mean_delay_s
                                                          : std::numeric_limits<double>::quiet_NaN();
  c.follow = score.follow.verdict;
  return c;
}

}  // namespace trajaug
