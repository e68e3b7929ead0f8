#include "motion/skeleton.h"

#include <set>

#include "motion/error.h"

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
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
    fail("{}: joint '{}' is not in the skeleton (joints: {})", context, name, known);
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
    if (!seen.insert(names[j]).second) fail("skeleton: duplicate joint name '{}'", names[j]);
    if (parents[j] >= static_cast<int>(j) || parents[j] < -1) {
      fail("skeleton: joint '{}' (index {}) has parent {}: parents must precede children",
           names[j], j, parents[j]);
    }
    if (!offsets[j].allFinite()) fail("skeleton: joint '{}' has a non-finite offset", names[j]);
  }
  auto check_role = [&](int idx, const char* role) {
    if (idx < -1 || idx >= static_cast<int>(n)) fail("skeleton: role {} index {} out of range", role, idx);
  };
  check_role(roles.hips, "hips");
  check_role(roles.root_position, "root_position");
  check_role(roles.root_direction, "root_direction");
  for (const auto& c : roles.contacts) check_role(c.joint, "contact");
  if (!mirror.empty()) {
    if (mirror.size() != n) fail("skeleton: mirror map has {} entries for {} joints", mirror.size(), n);
    for (size_t j = 0; j < n; ++j) {
      const int m = mirror[j];
      if (m < 0 || m >= static_cast<int>(n) || mirror[m] != static_cast<int>(j)) {
        fail("skeleton: mirror map is not a symmetric pairing at joint '{}'", names[j]);
      }
    }
  }
}

std::vector<int> Skeleton::detect_contact_joints() const {
  std::vector<int> out;
  for (const auto& c : roles.contacts) {
    if (c.detect) out.push_back(c.joint);
  }
  return out;
}

}  // namespace trajaug
