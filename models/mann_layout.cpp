#include "models/mann_layout.h"

#include <cmath>

#include "motion/math.h"

namespace trajaug {

namespace {
void put_pose(const MannPose& p, float*& o) {
  for (size_t b = 0; b < p.position.size(); ++b) {
    for (int k = 0; k < 3; ++k) *o++ = p.position[b][k];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 2; ++c) *o++ = p.rotation[b](r, c);
    }
    for (int k = 0; k < 3; ++k) *o++ = p.velocity[b][k];
  }
}
void get_pose(const float*& i, MannPose& p, int n) {
  p.resize(n);
  for (int b = 0; b < n; ++b) {
    for (int k = 0; k < 3; ++k) p.position[b][k] = *i++;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 2; ++c) p.rotation[b](r, c) = *i++;
    }
    for (int k = 0; k < 3; ++k) p.velocity[b][k] = *i++;
  }
}
void put_xz(const Vec3& v, float*& o) {
  *o++ = v.x();
  *o++ = v.z();
}
}  // namespace

void encode_mann_input(const MannLayout& l, const MannInputState& s, float* x, float* g) {
  float* o = x;
  for (int k = 0; k < MannLayout::kSamples; ++k) {
    put_xz(s.traj_pos[k], o);
    put_xz(s.traj_dir[k], o);
    put_xz(s.traj_vel[k], o);
  }
  for (int k = 0; k < MannLayout::kSamples; ++k) {
    for (int c = 0; c < MannLayout::kGaitClasses; ++c) *o++ = s.traj_gait[k] == c ? 1.0f : 0.0f;
  }
  put_pose(s.pose, o);
  std::copy(s.manifold.begin(), s.manifold.begin() + l.g_size(), g);
}

void encode_mann_output(const MannLayout& l, const MannOutputState& s, float* y) {
  float* o = y;
  put_pose(s.pose, o);
  for (int k = 0; k < MannLayout::kPast; ++k) {
    put_xz(s.traj_pos[k], o);
    put_xz(s.traj_dir[k], o);
    put_xz(s.traj_vel[k], o);
  }
  *o++ = s.dx;
  *o++ = s.dz;
  *o++ = s.dyaw;
  for (int i = 0; i < 2 * l.channels; ++i) *o++ = s.manifold[i];
  for (int i = 0; i < l.channels; ++i) *o++ = s.frequency[i];
  for (int i = 0; i < l.contacts; ++i) *o++ = s.contacts[i];
}

void decode_mann_output(const MannLayout& l, const float* y, MannOutputState& s) {
  const float* i = y;
  get_pose(i, s.pose, l.bones - 1);
  for (int k = 0; k < MannLayout::kPast; ++k) {
    s.traj_pos[k] = Vec3(i[0], 0.0f, i[1]);
    s.traj_dir[k] = Vec3(i[2], 0.0f, i[3]);
    s.traj_vel[k] = Vec3(i[4], 0.0f, i[5]);
    i += 6;
  }
  s.dx = *i++;
  s.dz = *i++;
  s.dyaw = *i++;
  s.manifold.assign(i, i + 2 * l.channels);
  i += 2 * l.channels;
  s.frequency.assign(i, i + l.channels);
  i += l.channels;
  s.contacts.assign(i, i + l.contacts);
}

void extrapolate_manifold(const float* phase, const float* frequency, const float* amplitude, int channels,
                          float seconds, float* m) {
  for (int c = 0; c < channels; ++c) {
    const float p = kTwoPiF * (phase[c] + frequency[c] * seconds);
    m[2 * c] = amplitude[c] * std::sin(p);
    m[2 * c + 1] = amplitude[c] * std::cos(p);
  }
}

}  // namespace trajaug
