#pragma once
// Clip: frames of local joint transforms of one skeleton at one rate. Positions
// are in metres in the parent's frame (the root's in world space), rotations are
// local unit quaternions. Frame-major flat storage: index = frame * bones + bone.

#include <string>
#include <vector>

#include "motion/math.h"

namespace trajaug {

struct Skeleton;

struct Clip {
  std::string name;  // the take it came from (file stem)
  float fps = 0.0f;
  int num_frames = 0;
  int num_bones = 0;
  bool mirrored = false;
  std::vector<Vec3> positions;
  std::vector<Quat> rotations;

  Vec3& pos(int frame, int bone) { return positions[static_cast<size_t>(frame) * num_bones + bone]; }
  const Vec3& pos(int frame, int bone) const { return positions[static_cast<size_t>(frame) * num_bones + bone]; }
  Quat& rot(int frame, int bone) { return rotations[static_cast<size_t>(frame) * num_bones + bone]; }
  const Quat& rot(int frame, int bone) const { return rotations[static_cast<size_t>(frame) * num_bones + bone]; }

  void resize(int frames, int bones);
  // Throws Error on size mismatch with `skeleton`, a non-positive rate, or a
  // non-finite / non-unit value (naming the frame and joint).
  void validate(const Skeleton& skeleton) const;
};

}  // namespace trajaug
