#include "motion/skeleton.h"

#include <cmath>
#include <set>

#include "motion/error.h"
#include "motion/plausibility.h"

namespace trajaug {

int Skeleton::find(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int Skeleton::require(const std::string& name, const std::string& context) const {
  const int j = find(name);
  if (j < 0) {
    // The list is bounded: names are cut and at most 40 are shown.
    constexpr size_t kListed = 40;
    std::string known;
    for (size_t i = 0; i < names.size() && i < kListed; ++i) known += (known.empty() ? "" : ", ") + shorten(names[i]);
    if (names.size() > kListed) known += fmt::format(", ... ({} more)", names.size() - kListed);
    fail("{}: joint '{}' is not in the skeleton (joints: {})", context, shorten(name), known);
  }
  return j;
}

void Skeleton::validate() const {
  const size_t n = names.size();
  if (n == 0) fail("skeleton: no joints");
  if (parents.size() != n || offsets.size() != n) {
    fail("skeleton: {} names but {} parents and {} offsets", n, parents.size(), offsets.size());
  }
  std::set<std::string> seen;
  for (size_t j = 0; j < n; ++j) {
    if (!seen.insert(names[j]).second) fail("skeleton: duplicate joint name '{}'", shorten(names[j]));
    if (parents[j] >= static_cast<int>(j) || parents[j] < -1) {
      fail("skeleton: joint '{}' (index {}) has parent {}: parents must precede children",
           shorten(names[j]), j, parents[j]);
    }
    if (!offsets[j].allFinite()) fail("skeleton: joint '{}' has a non-finite offset", shorten(names[j]));
    if (!(offsets[j].cwiseAbs().maxCoeff() <= kMaxAbsPositionM)) {
      fail("skeleton: joint '{}' has offset ({:g}, {:g}, {:g}) m, beyond the plausible +-{:g} m", shorten(names[j]),
           offsets[j].x(), offsets[j].y(), offsets[j].z(), kMaxAbsPositionM);
    }
  }
  auto check_role = [&](int idx, const char* role) {
    if (idx < -1 || idx >= static_cast<int>(n)) fail("skeleton: role {} index {} out of range", role, idx);
  };
  check_role(roles.hips, "hips");
  check_role(roles.root_position, "root_position");
  check_role(roles.root_direction, "root_direction");
  check_role(roles.left_foot, "left_foot");
  check_role(roles.right_foot, "right_foot");
  check_role(roles.left_toe, "left_toe");
  check_role(roles.right_toe, "right_toe");
  if (!roles.root_direction_axis.allFinite() || roles.root_direction_axis.norm() < 1e-6f) {
    fail("skeleton: root direction axis must be a finite non-zero vector");
  }
  for (const auto& c : roles.contacts) {
    check_role(c.joint, "contact");
    if (c.joint < 0) fail("skeleton: a contact joint has no joint");
    if (!std::isfinite(c.height_threshold_m) || c.height_threshold_m < 0.0f ||
        c.height_threshold_m > kMaxAbsPositionM) {
      fail("skeleton: contact joint '{}' has height threshold {}, expected a value in [0, {:g}] m",
           shorten(names[c.joint]), c.height_threshold_m, kMaxAbsPositionM);
    }
  }
  const Vec3& flip = mirror_local_flip;
  for (int a = 0; a < 3; ++a) {
    if (flip[a] != 1.0f && flip[a] != -1.0f) fail("skeleton: mirror local flip entries must be 1 or -1");
  }
  if (flip.x() * flip.y() * flip.z() != 1.0f) fail("skeleton: mirror local flip must be a rotation (even number of -1)");
  if (!mirror.empty()) {
    if (mirror.size() != n) fail("skeleton: mirror map has {} entries for {} joints", mirror.size(), n);
    for (size_t j = 0; j < n; ++j) {
      const int m = mirror[j];
      if (m < 0 || m >= static_cast<int>(n) || mirror[m] != static_cast<int>(j)) {
        fail("skeleton: mirror map is not a symmetric pairing at joint '{}'", shorten(names[j]));
      }
    }
  }
}

namespace {
// Every joint index a skeleton's roles hold, for shifting them together.
std::vector<int*> role_indices(SkeletonRoles& r) {
  return {&r.hips, &r.root_position, &r.root_direction, &r.left_foot, &r.right_foot, &r.left_toe, &r.right_toe};
}
}  // namespace

Skeleton add_root_bone(const Skeleton& c, const std::string& name) {
  auto up = [](int j) { return j < 0 ? -1 : j + 1; };
  Skeleton s;
  s.names.push_back(name);
  s.parents.push_back(-1);
  s.offsets.push_back(Vec3::Zero());
  for (int j = 0; j < c.num_bones(); ++j) {
    s.names.push_back(c.names[j]);
    s.parents.push_back(c.parents[j] < 0 ? 0 : c.parents[j] + 1);
    s.offsets.push_back(c.offsets[j]);
  }
  s.roles = c.roles;
  for (int* idx : role_indices(s.roles)) *idx = up(*idx);
  for (auto& ct : s.roles.contacts) ct.joint = up(ct.joint);
  s.mirror.push_back(0);
  for (int j = 0; j < c.num_bones(); ++j) s.mirror.push_back(c.mirror.empty() ? j + 1 : c.mirror[j] + 1);
  s.mirror_local_flip = c.mirror_local_flip;
  return s;
}

Skeleton drop_root_bone(const Skeleton& d) {
  auto down = [](int j) { return j <= 0 ? -1 : j - 1; };
  Skeleton s;
  for (int j = 1; j < d.num_bones(); ++j) {
    s.names.push_back(d.names[j]);
    s.parents.push_back(down(d.parents[j]));
    s.offsets.push_back(d.offsets[j]);
  }
  s.roles = d.roles;
  for (int* idx : role_indices(s.roles)) *idx = down(*idx);
  s.roles.contacts.clear();
  for (ContactJoint c : d.roles.contacts) {
    if (c.joint <= 0) continue;  // the root bone has no place in the capture skeleton
    c.joint -= 1;
    s.roles.contacts.push_back(c);
  }
  if (!d.mirror.empty()) {
    for (int j = 1; j < d.num_bones(); ++j) s.mirror.push_back(down(d.mirror[j]));
  }
  s.mirror_local_flip = d.mirror_local_flip;
  return s;
}

std::vector<int> Skeleton::detect_contact_joints() const {
  std::vector<int> out;
  for (const auto& c : roles.contacts) {
    if (c.detect) out.push_back(c.joint);
  }
  return out;
}

}  // namespace trajaug
