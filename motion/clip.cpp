#include "motion/clip.h"

#include <cmath>

#include "motion/error.h"
#include "motion/skeleton.h"

namespace trajaug {

void Clip::resize(int frames, int bones) {
  num_frames = frames;
  num_bones = bones;
  positions.assign(static_cast<size_t>(frames) * bones, Vec3::Zero());
  rotations.assign(static_cast<size_t>(frames) * bones, Quat::Identity());
}

void Clip::validate(const Skeleton& skeleton) const {
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("clip '{}': frame rate {} is not positive", name, fps);
  if (num_bones != skeleton.num_bones()) {
    fail("clip '{}': {} bones but the skeleton has {}", name, num_bones, skeleton.num_bones());
  }
  const size_t n = static_cast<size_t>(num_frames) * num_bones;
  if (num_frames <= 0 || positions.size() != n || rotations.size() != n) {
    fail("clip '{}': {} frames x {} bones does not match {} positions / {} rotations", name,
         num_frames, num_bones, positions.size(), rotations.size());
  }
  for (int f = 0; f < num_frames; ++f) {
    for (int b = 0; b < num_bones; ++b) {
      const Quat& q = rot(f, b);
      if (!pos(f, b).allFinite() || !q.coeffs().allFinite() || std::abs(q.norm() - 1.0f) > 1e-3f) {
        fail("clip '{}': frame {} joint '{}' has a non-finite or non-unit transform", name, f,
             skeleton.names[b]);
      }
    }
  }
}

}  // namespace trajaug
