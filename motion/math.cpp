#include "motion/math.h"

#include <cmath>

#include "motion/error.h"

namespace trajaug {

EulerOrder EulerOrder::parse(const std::string& text) {
  EulerOrder order;
  if (text.size() != 3) fail("Euler order '{}': expected three axis letters like ZYX", text);
  bool seen[3] = {false, false, false};
  for (int i = 0; i < 3; ++i) {
    const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
    if (c < 'X' || c > 'Z') fail("Euler order '{}': '{}' is not X, Y or Z", text, text[i]);
    const int axis = c - 'X';
    if (seen[axis]) fail("Euler order '{}': axis {} repeats", text, c);
    seen[axis] = true;
    order.axes[i] = axis;
  }
  return order;
}

std::string EulerOrder::name() const {
  std::string s;
  for (int a : axes) s += static_cast<char>('X' + a);
  return s;
}

Quat quat_from_euler(const Vec3& angles_rad, const EulerOrder& order) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (int i = 0; i < 3; ++i) {
    q = q * Eigen::Quaterniond(
                Eigen::AngleAxisd(angles_rad[i], Eigen::Vector3d::Unit(order.axes[i])));
  }
  return q.normalized().cast<float>();
}

Vec3 quat_to_euler(const Quat& q, const EulerOrder& order) {
  // R = R_a(t0) R_b(t1) R_c(t2) with (a, b, c) a permutation of the axes. The
  // closed form uses the permutation's parity (Shoemake's Euler angle decomposition).
  const Eigen::Matrix3d m = q.cast<double>().normalized().toRotationMatrix();
  const int a = order.axes[0], b = order.axes[1], c = order.axes[2];
  const double sign = ((b - a + 3) % 3 == 1) ? 1.0 : -1.0;  // +1 for cyclic (XYZ, YZX, ZXY)
  const double s1 = std::clamp(sign * m(a, c), -1.0, 1.0);
  const double t1 = std::asin(s1);
  double t0, t2;
  if (std::abs(s1) < 0.9999999) {
    t0 = std::atan2(-sign * m(b, c), m(c, c));
    t2 = std::atan2(-sign * m(a, b), m(a, a));
  } else {
    // Gimbal lock: only t0 + t2 (or t0 - t2) is defined; put it all in t0.
    t2 = 0.0;
    t0 = std::atan2(sign * m(c, b), m(b, b));
  }
  return Vec3(static_cast<float>(t0), static_cast<float>(t1), static_cast<float>(t2));
}

Mat32 quat_to_6d(const Quat& q) { return q.toRotationMatrix().leftCols<2>(); }

Quat quat_from_6d(const Mat32& m) {
  Vec3 c0 = m.col(0).normalized();
  Vec3 c1 = (m.col(1) - c0 * c0.dot(m.col(1))).normalized();
  Mat3 r;
  r.col(0) = c0;
  r.col(1) = c1;
  r.col(2) = c0.cross(c1);
  return Quat(r).normalized();
}

Vec3 quat_to_scaled_angle_axis(const Quat& q_in) {
  const Quat q = quat_abs(q_in);
  const Vec3 v = q.vec();
  const float len = v.norm();
  if (len < 1e-8f) return 2.0f * v;  // small-angle limit
  const float angle = 2.0f * std::atan2(len, q.w());
  return v * (angle / len);
}

Quat quat_from_scaled_angle_axis(const Vec3& v) {
  const float angle = v.norm();
  if (angle < 1e-8f) return Quat(1.0f, 0.5f * v.x(), 0.5f * v.y(), 0.5f * v.z()).normalized();
  return Quat(Eigen::AngleAxisf(angle, v / angle));
}

Quat quat_abs(const Quat& q) { return q.w() < 0.0f ? Quat(-q.w(), -q.x(), -q.y(), -q.z()) : q; }

Quat quat_slerp(const Quat& a, const Quat& b_in, float t) {
  Quat b = b_in;
  if (a.dot(b) < 0.0f) b = Quat(-b.w(), -b.x(), -b.y(), -b.z());
  return a.slerp(t, b).normalized();
}

Quat quat_between(const Vec3& from, const Vec3& to) {
  return Quat::FromTwoVectors(from, to).normalized();
}

Quat quat_yaw(float angle_rad) { return Quat(Eigen::AngleAxisf(angle_rad, Vec3::UnitY())); }

float yaw_of(const Vec3& dir) { return std::atan2(dir.x(), dir.z()); }

namespace {
Mat3 frame_of(const Vec3& axis, const Vec3& hint) {
  const Vec3 x = axis.normalized();
  Vec3 y = hint - x * x.dot(hint);
  if (y.squaredNorm() < 1e-12f) {
    // Hint parallel to the axis: any perpendicular will do, pick a stable one.
    y = x.unitOrthogonal();
  }
  y.normalize();
  Mat3 f;
  f.col(0) = x;
  f.col(1) = y;
  f.col(2) = x.cross(y);
  return f;
}
}  // namespace

Quat quat_from_axes(const Vec3& local_axis, const Vec3& local_hint, const Vec3& world_axis,
                    const Vec3& world_hint) {
  const Mat3 w = frame_of(world_axis, world_hint);
  const Mat3 l = frame_of(local_axis, local_hint);
  return Quat(w * l.transpose()).normalized();
}

void forward_kinematics(const std::vector<int>& parents, const Vec3* local_pos,
                        const Quat* local_rot, Vec3* world_pos, Quat* world_rot) {
  for (size_t j = 0; j < parents.size(); ++j) {
    const int p = parents[j];
    if (p < 0) {
      world_pos[j] = local_pos[j];
      world_rot[j] = local_rot[j];
    } else {
      world_pos[j] = world_pos[p] + world_rot[p] * local_pos[j];
      world_rot[j] = world_rot[p] * local_rot[j];
    }
  }
}

void forward_kinematics_velocity(const std::vector<int>& parents, const Vec3* local_pos,
                                 const Quat* local_rot, const Vec3* local_vel,
                                 const Vec3* local_angvel, Vec3* world_pos, Quat* world_rot,
                                 Vec3* world_vel, Vec3* world_angvel) {
  for (size_t j = 0; j < parents.size(); ++j) {
    const int p = parents[j];
    if (p < 0) {
      world_pos[j] = local_pos[j];
      world_rot[j] = local_rot[j];
      world_vel[j] = local_vel[j];
      world_angvel[j] = local_angvel[j];
    } else {
      const Vec3 offset = world_rot[p] * local_pos[j];
      world_pos[j] = world_pos[p] + offset;
      world_rot[j] = world_rot[p] * local_rot[j];
      world_vel[j] = world_vel[p] + world_angvel[p].cross(offset) + world_rot[p] * local_vel[j];
      world_angvel[j] = world_angvel[p] + world_rot[p] * local_angvel[j];
    }
  }
}

void inverse_kinematics(const std::vector<int>& parents, const Vec3* world_pos,
                        const Quat* world_rot, Vec3* local_pos, Quat* local_rot) {
  for (size_t j = 0; j < parents.size(); ++j) {
    const int p = parents[j];
    if (p < 0) {
      local_pos[j] = world_pos[j];
      local_rot[j] = world_rot[j];
    } else {
      const Quat inv = world_rot[p].conjugate();
      local_pos[j] = inv * (world_pos[j] - world_pos[p]);
      local_rot[j] = (inv * world_rot[j]).normalized();
    }
  }
}

}  // namespace trajaug
