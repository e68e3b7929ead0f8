#pragma once
// Rotation and transform math on Eigen. Conventions (DESIGN.md): metres, radians,
// Y up, right-handed, the character faces +Z in its local frame. Quaternions are
// unit Eigen::Quaternionf; Eigen stores them x,y,z,w but every file format of
// ours writes w,x,y,z.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace trajaug {

using Vec3 = Eigen::Vector3f;
using Quat = Eigen::Quaternionf;
using Mat3 = Eigen::Matrix3f;
using Mat32 = Eigen::Matrix<float, 3, 2>;

// Angle constants, defined here once. The float forms are the doubles rounded
// to float (bit-identical to the float literals they replaced, e.g.
// 57.29577951308232f and 6.2831853f); use them in float arithmetic so an
// expression is not silently promoted to double.
inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 2.0 * kPi;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;
inline constexpr float kPiF = static_cast<float>(kPi);
inline constexpr float kTwoPiF = static_cast<float>(kTwoPi);
inline constexpr float kDegToRadF = static_cast<float>(kDegToRad);
inline constexpr float kRadToDegF = static_cast<float>(kRadToDeg);

// An Euler order names the axes in the order their angles are listed, with the
// BVH meaning: "ZYX" is R = Rz(a0) * Ry(a1) * Rx(a2) (intrinsic, the first axis
// outermost). Every one of the six Tait-Bryan orders is supported.
struct EulerOrder {
  std::array<int, 3> axes{2, 1, 0};  // 0 = X, 1 = Y, 2 = Z
  static EulerOrder parse(const std::string& text);  // "ZYX" etc; throws Error
  std::string name() const;
  bool operator==(const EulerOrder& o) const { return axes == o.axes; }
};

// angles_rad[i] is the angle about order.axes[i].
Quat quat_from_euler(const Vec3& angles_rad, const EulerOrder& order);
// Inverse of quat_from_euler; the middle angle lies in [-pi/2, pi/2].
Vec3 quat_to_euler(const Quat& q, const EulerOrder& order);

// Two-column (6-D) rotation: the first two columns of the rotation matrix.
Mat32 quat_to_6d(const Quat& q);
// Gram-Schmidt back to a rotation; tolerates non-orthonormal network outputs.
Quat quat_from_6d(const Mat32& m);

// Scaled angle-axis: axis * angle (radians), the log map times two.
Vec3 quat_to_scaled_angle_axis(const Quat& q);
Quat quat_from_scaled_angle_axis(const Vec3& v);

// q or -q, whichever has w >= 0 (the shorter rotation).
Quat quat_abs(const Quat& q);
// Shortest-path slerp (flips b to a's hemisphere first).
Quat quat_slerp(const Quat& a, const Quat& b, float t);
// The shortest-arc rotation taking unit vector from onto unit vector to.
Quat quat_between(const Vec3& from, const Vec3& to);
// The rotation about +Y by angle_rad.
Quat quat_yaw(float angle_rad);
// Yaw angle of a ground-plane direction: atan2(x, z) (0 = facing +Z).
float yaw_of(const Vec3& dir);

// The rotation R with R * local_axis = world_axis exactly and R * local_hint as
// close as possible to world_hint (both hints orthogonalised against their axis).
// Builds bone frames from directions without depending on Euler angles.
Quat quat_from_axes(const Vec3& local_axis, const Vec3& local_hint, const Vec3& world_axis,
                    const Vec3& world_hint);

// Forward kinematics over a hierarchy whose parents precede children
// (parents[j] < j, root -1). Inputs are per-bone local transforms of one frame.
void forward_kinematics(const std::vector<int>& parents, const Vec3* local_pos,
                        const Quat* local_rot, Vec3* world_pos, Quat* world_rot);

// Forward kinematics with velocities: local velocities (m/s) and angular
// velocities (rad/s, scaled angle-axis rate) are expressed in the parent's frame.
// world_vel[j] = vel[p] + angvel[p] x (rot[p] * local_pos[j]) + rot[p] * local_vel[j].
void forward_kinematics_velocity(const std::vector<int>& parents, const Vec3* local_pos,
                                 const Quat* local_rot, const Vec3* local_vel,
                                 const Vec3* local_angvel, Vec3* world_pos, Quat* world_rot,
                                 Vec3* world_vel, Vec3* world_angvel);

// Inverse of forward_kinematics: local transforms from world ones.
void inverse_kinematics(const std::vector<int>& parents, const Vec3* world_pos,
                        const Quat* world_rot, Vec3* local_pos, Quat* local_rot);

}  // namespace trajaug
