#pragma once
// Skeleton: joint names, parents, rest offsets (metres, in the parent's frame),
// the joint roles the pipeline needs and the left/right mirror map. Parents
// always precede children (parents[j] < j, the root has -1).

#include <string>
#include <vector>

#include "motion/math.h"

namespace trajaug {

// A joint whose contact with the ground matters. `detect` joints (the toes) get a
// velocity-based contact label in the database; all of them take part in the
// foot-skating metric with their height threshold (Eq. 5).
struct ContactJoint {
  int joint = -1;
  float height_threshold_m = 0.0f;
  bool detect = false;
};

struct SkeletonRoles {
  int hips = -1;
  int root_position = -1;   // its ground projection is the simulation bone's position
  int root_direction = -1;  // its `root_direction_axis`, projected, is the facing
  Vec3 root_direction_axis = Vec3::UnitZ();  // in root_direction's local frame
  int left_foot = -1, right_foot = -1, left_toe = -1, right_toe = -1;
  std::vector<ContactJoint> contacts;
};

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<Vec3> offsets;

  SkeletonRoles roles;              // indices into names; -1 where unknown
  std::vector<int> mirror;          // mirror[j] = joint on the other side (j itself on the midline)
  Vec3 mirror_local_flip = Vec3::Ones();  // diagonal C of the local-frame correction, see mirror_clip in clip_ops.h

  int num_bones() const { return static_cast<int>(names.size()); }
  // Index of a joint by exact name, -1 if absent.
  int find(const std::string& name) const;
  // Index of a joint by name; throws Error naming `context` if absent.
  int require(const std::string& name, const std::string& context) const;
  // Throws Error describing the first structural fault (sizes, parent order,
  // duplicate names, non-finite offsets, out-of-range roles or mirror map).
  void validate() const;
  // Indices of the `detect` contact joints, in profile order.
  std::vector<int> detect_contact_joints() const;
};

// The database skeleton of a capture skeleton: a root bone `name` (zero offset)
// becomes bone 0, every capture index (parents, roles, contacts, mirror map)
// moves up by one and the capture's roots hang under it. Bone 0 is its own
// mirror; a capture without a mirror map gets the identity.
Skeleton add_root_bone(const Skeleton& capture, const std::string& name);
// The inverse: bone 0 dropped, indices down by one, references to bone 0 become
// -1 (a contact on it is dropped), an empty mirror map stays empty.
Skeleton drop_root_bone(const Skeleton& skeleton);

}  // namespace trajaug
