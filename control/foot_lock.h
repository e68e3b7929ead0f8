#pragma once
// Foot locking: a post-process on a controller's output pose. When a contact
// bone (a toe) touches down its world position is locked; while the contact
// lasts, two-bone IK on its leg (hip, knee, ankle) keeps it there; when the
// contact ends (or the animation drifts more than an unlock radius away) the
// correction fades out with a critically damped spring, so nothing pops. It
// removes the sliding that blending between clips adds (inertialization slides
// planted feet). The ankle's world rotation is kept, so the foot does not tilt.

#include <vector>

#include "control/controller.h"
#include "motion/skeleton.h"

namespace trajaug {

class YamlMap;

struct FootLockOptions {
  bool enabled = true;  // false is the paper's setting (no IK); docs/AUGMENTATION.md has both
  float unlock_radius_m = 0.2f;  // a locked toe farther than this from its animation lets go
  float halflife_s = 0.1f;       // fade of the correction after unlocking

  static FootLockOptions from_yaml(const YamlMap& section, FootLockOptions defaults);
};

// Rotates the world rotations of joints a (hip) and b (knee) so that c (ankle)
// reaches `target` as closely as the bone lengths allow, keeping the knee in its
// current bending plane (`fallback_axis` when the leg is straight). Works on
// world positions and rotations; returns the new world rotations of a and b.
void two_bone_ik(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& target, const Quat& a_rot, const Quat& b_rot,
                 const Vec3& fallback_axis, Quat* a_rot_out, Quat* b_rot_out);

class FootLocker {
 public:
  // One chain per contact bone: the bone, its parent (ankle), grandparent (knee)
  // and great-grandparent (hip). Throws Error if a contact bone has no such chain.
  FootLocker(const Skeleton& skeleton, const std::vector<int>& contact_bones);
  void reset();
  // Adjusts the local rotations of each leg in `pose` in place.
  void apply(Pose& pose, const FootLockOptions& options, float dt);

 private:
  struct Chain {
    int toe, ankle, knee, hip;
    bool locked = false;
    Vec3 lock = Vec3::Zero(), offset = Vec3::Zero(), offset_rate = Vec3::Zero();
  };
  std::vector<int> parents_;
  std::vector<Chain> chains_;
  std::vector<Vec3> world_pos_;
  std::vector<Quat> world_rot_;
};

}  // namespace trajaug
