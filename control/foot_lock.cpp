#include "control/foot_lock.h"

#include <algorithm>
#include <cmath>

#include "control/spring.h"
#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {

FootLockOptions FootLockOptions::from_yaml(const YamlMap& m, FootLockOptions d) {
  m.expect_keys({"enabled", "unlock_radius_m", "halflife_s"});
  d.enabled = m.boolean("enabled", d.enabled);
  d.unlock_radius_m = static_cast<float>(m.number("unlock_radius_m", d.unlock_radius_m, 0.0, 10.0));
  d.halflife_s = static_cast<float>(m.number("halflife_s", d.halflife_s, 0.001, 5.0));
  return d;
}

namespace {
float safe_acos(float x) { return std::acos(std::clamp(x, -1.0f, 1.0f)); }
}  // namespace

void two_bone_ik(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& t, const Quat& a_rot, const Quat& b_rot,
                 const Vec3& fallback_axis, Quat* a_out, Quat* b_out) {
  // Bend: the law of cosines gives the hip and knee angles that put the ankle at
  // the target's distance, about the knee's bending axis. Aim: then one
  // shortest-arc rotation about the hip points the bent chain at the target.
  const float eps = 1e-4f;
  const float lab = (b - a).norm(), lcb = (b - c).norm();
  const float lat = std::clamp((t - a).norm(), eps, lab + lcb - eps);
  const Vec3 ac = (c - a).normalized(), ab = (b - a).normalized(), ba = (a - b).normalized(), bc = (c - b).normalized();
  const float ac_ab_0 = safe_acos(ac.dot(ab));
  const float ba_bc_0 = safe_acos(ba.dot(bc));
  const float ac_ab_1 = safe_acos((lcb * lcb - lab * lab - lat * lat) / (-2.0f * lab * lat));
  const float ba_bc_1 = safe_acos((lat * lat - lab * lab - lcb * lcb) / (-2.0f * lab * lcb));
  Vec3 axis = ac.cross(ab);
  if (axis.norm() < 1e-6f) axis = fallback_axis;
  axis.normalize();
  const Quat r0(Eigen::AngleAxisf(ac_ab_1 - ac_ab_0, a_rot.conjugate() * axis));
  const Quat r1(Eigen::AngleAxisf(ba_bc_1 - ba_bc_0, b_rot.conjugate() * axis));
  const Quat a_bent = (a_rot * r0).normalized();
  const Quat b_bent = (a_bent * (a_rot.conjugate() * b_rot) * r1).normalized();
  const Vec3 knee = a + a_bent * (a_rot.conjugate() * (b - a));
  const Vec3 ankle = knee + b_bent * (b_rot.conjugate() * (c - b));
  const Quat aim = quat_between((ankle - a).normalized(), (t - a).normalized());
  *a_out = (aim * a_bent).normalized();
  *b_out = (aim * b_bent).normalized();
}

FootLocker::FootLocker(const Skeleton& s, const std::vector<int>& contact_bones) : parents_(s.parents) {
  for (int toe : contact_bones) {
    Chain c;
    c.toe = toe;
    c.ankle = toe >= 0 ? s.parents[toe] : -1;
    c.knee = c.ankle >= 0 ? s.parents[c.ankle] : -1;
    c.hip = c.knee >= 0 ? s.parents[c.knee] : -1;
    if (c.hip < 1) fail("foot lock: contact bone '{}' has no hip-knee-ankle chain above it", toe >= 0 ? s.names[toe] : "?");
    chains_.push_back(c);
  }
  world_pos_.resize(s.num_bones());
  world_rot_.resize(s.num_bones());
}

void FootLocker::reset() {
  for (Chain& c : chains_) {
    c.locked = false;
    c.offset = c.offset_rate = Vec3::Zero();
  }
}

void FootLocker::apply(Pose& pose, const FootLockOptions& o, float dt) {
  if (!o.enabled || chains_.empty()) return;
  forward_kinematics(parents_, pose.positions.data(), pose.rotations.data(), world_pos_.data(), world_rot_.data());
  // A straight leg has no bending plane: bend the knee about the body's lateral axis.
  const Vec3 lateral = (pose.rotations[0] * Vec3::UnitZ()).cross(Vec3::UnitY());
  for (size_t k = 0; k < chains_.size(); ++k) {
    Chain& c = chains_[k];
    const Vec3 toe = world_pos_[c.toe];
    const bool contact = k < pose.contacts.size() && pose.contacts[k] != 0;
    if (contact && !c.locked) {
      c.locked = true;
      c.lock = toe + c.offset;  // where the (corrected) toe is now: no pop
    }
    if (c.locked && (!contact || (c.lock - toe).norm() > o.unlock_radius_m)) {
      c.locked = false;  // let go: the offset fades from here
      c.offset_rate = Vec3::Zero();
    }
    if (c.locked) {
      c.offset = c.lock - toe;
      c.offset_rate = Vec3::Zero();
    } else {
      spring_decay(c.offset, c.offset_rate, o.halflife_s, dt);
    }
    if (c.offset.squaredNorm() < 1e-12f) continue;
    // Move the ankle by the toe's correction; the ankle keeps its world rotation.
    const Vec3 target = world_pos_[c.ankle] + c.offset;
    Quat hip_rot, knee_rot;
    two_bone_ik(world_pos_[c.hip], world_pos_[c.knee], world_pos_[c.ankle], target, world_rot_[c.hip],
                world_rot_[c.knee], lateral, &hip_rot, &knee_rot);
    const Quat hip_parent = world_rot_[parents_[c.hip]];
    pose.rotations[c.hip] = (hip_parent.conjugate() * hip_rot).normalized();
    pose.rotations[c.knee] = (hip_rot.conjugate() * knee_rot).normalized();
    pose.rotations[c.ankle] = (knee_rot.conjugate() * world_rot_[c.ankle]).normalized();
  }
}

}  // namespace trajaug
