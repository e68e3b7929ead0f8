#include "models/lmm_pose_layout.h"

#include "motion/error.h"

namespace trajaug {

LmmPoseLayout LmmPoseLayout::from_bones(int bones, int contacts) {
  LmmPoseLayout l;
  l.num_bones = bones;
  l.num_contacts = contacts;
  l.validate();
  return l;
}

LmmPoseLayout LmmPoseLayout::from_size(int size, int contacts) {
  if (contacts < 0) fail("lmm pose layout: {} contacts", contacts);
  const int rest = size - kRoot - contacts;
  if (rest < kPerBone || rest % kPerBone != 0) {
    // The valid sizes around `size` (the smallest is that of 2 bones).
    const int below = rest < kPerBone ? 0 : rest / kPerBone;
    const int above = below + 1;
    const std::string lower = below >= 1 ? fmt::format("{} ({} bones) or ", kPerBone * below + kRoot + contacts, below + 1)
                                         : std::string();
    fail("lmm pose layout: {} values is not the size of an LMM pose vector, which is 15 x (bones - 1) + 6 + {} "
         "contacts (positions, two-column rotations, velocities and angular velocities of bones 1.., root velocity "
         "and angular velocity, contacts); the nearest sizes are {}{} ({} bones)",
         size, contacts, lower, kPerBone * above + kRoot + contacts, above + 1);
  }
  return from_bones(rest / kPerBone + 1, contacts);
}

void LmmPoseLayout::validate() const {
  if (num_bones < 2) {
    fail("lmm pose layout: {} bones; it needs the simulation bone and at least one more", num_bones);
  }
  if (num_contacts < 0) fail("lmm pose layout: {} contacts", num_contacts);
}

}  // namespace trajaug
