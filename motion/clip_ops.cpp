#include "motion/clip_ops.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "motion/error.h"

namespace trajaug {

namespace {

Vec3 catmull_rom(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, float t) {
  const float t2 = t * t, t3 = t2 * t;
  return 0.5f * ((2.0f * p1) + (-p0 + p2) * t + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * t2 +
                 (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * t3);
}

Eigen::Vector4f catmull_rom4(const Eigen::Vector4f& p0, const Eigen::Vector4f& p1, const Eigen::Vector4f& p2,
                             const Eigen::Vector4f& p3, float t) {
  const float t2 = t * t, t3 = t2 * t;
  return 0.5f * ((2.0f * p1) + (-p0 + p2) * t + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * t2 +
                 (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * t3);
}

}  // namespace

int resampled_frame_count(const Clip& clip, float target_fps, float time_scale) {
  const double step = static_cast<double>(clip.fps) * time_scale / target_fps;  // source frames per output frame
  if (!std::isfinite(step) || !(step > 0.0)) return 0;
  if (std::abs(step - 1.0) < 1e-9) return clip.num_frames;
  const double m = std::floor((clip.num_frames - 1) / step + 1e-6) + 1.0;
  return m < 5.0e7 ? static_cast<int>(m) : 50'000'000;
}

Clip resample_clip(const Clip& clip, float target_fps, float time_scale, ResampleMethod method) {
  if (!(target_fps > 0.0f) || !(time_scale > 0.0f)) {
    fail("resample '{}': target rate {} and time scale {} must be positive", clip.name, target_fps, time_scale);
  }
  const double step = static_cast<double>(clip.fps) * time_scale / target_fps;  // source frames per output frame
  const double out_frames = (clip.num_frames - 1) / step + 1.0;
  if (!std::isfinite(step) || !(step > 0.0) || !(out_frames < 5.0e7)) {
    fail("resample '{}': {} frames at {} Hz to {} Hz (time scale {}) would give {} frames; expected a rate ratio "
         "that keeps the clip under 50 million frames", clip.name, clip.num_frames, clip.fps, target_fps, time_scale,
         out_frames);
  }
  if (std::abs(step - 1.0) < 1e-9) {
    Clip out = clip;
    out.fps = target_fps;
    return out;
  }
  const int n = clip.num_frames, nb = clip.num_bones;
  const int m = resampled_frame_count(clip, target_fps, time_scale);
  Clip out;
  out.name = clip.name;
  out.mirrored = clip.mirrored;
  out.fps = target_fps;
  out.resize(m, nb);
  // Hemisphere-align rotations along time so component interpolation is valid.
  std::vector<Eigen::Vector4f> q(static_cast<size_t>(n) * nb);
  for (int b = 0; b < nb; ++b) {
    Eigen::Vector4f prev = clip.rot(0, b).coeffs();
    for (int f = 0; f < n; ++f) {
      Eigen::Vector4f c = clip.rot(f, b).coeffs();
      if (c.dot(prev) < 0.0f) c = -c;
      q[static_cast<size_t>(f) * nb + b] = c;
      prev = c;
    }
  }
  auto clampf = [n](int f) { return std::clamp(f, 0, n - 1); };
  for (int k = 0; k < m; ++k) {
    const double u = k * step;
    const int i1 = std::min(static_cast<int>(std::floor(u)), n - 1);
    const float t = static_cast<float>(u - i1);
    const int i0 = clampf(i1 - 1), i2 = clampf(i1 + 1), i3 = clampf(i1 + 2);
    for (int b = 0; b < nb; ++b) {
      if (method == ResampleMethod::kCubic) {
        out.pos(k, b) = catmull_rom(clip.pos(i0, b), clip.pos(i1, b), clip.pos(i2, b), clip.pos(i3, b), t);
        const Eigen::Vector4f c = catmull_rom4(q[static_cast<size_t>(i0) * nb + b], q[static_cast<size_t>(i1) * nb + b],
                                               q[static_cast<size_t>(i2) * nb + b], q[static_cast<size_t>(i3) * nb + b], t);
        Quat r;
        r.coeffs() = c.normalized();
        out.rot(k, b) = r;
      } else {
        out.pos(k, b) = (1.0f - t) * clip.pos(i1, b) + t * clip.pos(i2, b);
        out.rot(k, b) = quat_slerp(clip.rot(i1, b), clip.rot(i2, b), t);
      }
    }
  }
  return out;
}

void clip_world(const Skeleton& skeleton, const Clip& clip, std::vector<Vec3>& world_pos,
                std::vector<Quat>& world_rot) {
  const size_t nb = static_cast<size_t>(clip.num_bones);
  world_pos.resize(clip.positions.size());
  world_rot.resize(clip.rotations.size());
  for (int f = 0; f < clip.num_frames; ++f) {
    forward_kinematics(skeleton.parents, &clip.positions[f * nb], &clip.rotations[f * nb], &world_pos[f * nb],
                       &world_rot[f * nb]);
  }
}

Clip mirror_clip(const Skeleton& skeleton, const Clip& clip) {
  if (skeleton.mirror.size() != static_cast<size_t>(skeleton.num_bones())) {
    fail("mirror '{}': the skeleton has no mirror map (apply a profile first)", clip.name);
  }
  std::vector<Vec3> wp;
  std::vector<Quat> wr;
  clip_world(skeleton, clip, wp, wr);
  const Mat3 M = Vec3(-1, 1, 1).asDiagonal();
  const Mat3 C = skeleton.mirror_local_flip.asDiagonal();
  Clip out = clip;
  out.mirrored = !clip.mirrored;
  const size_t nb = static_cast<size_t>(clip.num_bones);
  std::vector<Vec3> mp(nb);
  std::vector<Quat> mr(nb);
  for (int f = 0; f < clip.num_frames; ++f) {
    for (size_t j = 0; j < nb; ++j) {
      const size_t src = f * nb + skeleton.mirror[j];
      mp[j] = M * wp[src];
      mr[j] = Quat(M * wr[src].toRotationMatrix() * M * C).normalized();
    }
    inverse_kinematics(skeleton.parents, mp.data(), mr.data(), &out.positions[f * nb], &out.rotations[f * nb]);
  }
  return out;
}

int odd_window(float seconds, float fps) {
  int w = static_cast<int>(std::lround(seconds * fps));
  if (w % 2 == 0) ++w;
  return std::max(w, 1);
}

void savgol_smooth(float* data, int count, int dims, int stride, int window, int order) {
  if (window > count) window = (count % 2 == 1) ? count : count - 1;
  if (window < order + 2 || window <= 1) return;
  const int half = window / 2;
  // Least-squares polynomial fit over window offsets -half..half: the smoothing
  // weights to evaluate the fit at offset e are row e of V (V^T V)^-1 V^T.
  Eigen::MatrixXd V(window, order + 1);
  for (int i = 0; i < window; ++i) {
    for (int p = 0; p <= order; ++p) V(i, p) = std::pow(static_cast<double>(i - half), p);
  }
  const Eigen::MatrixXd H = V * (V.transpose() * V).ldlt().solve(V.transpose());  // window x window
  std::vector<double> src(static_cast<size_t>(count));
  for (int d = 0; d < dims; ++d) {
    for (int i = 0; i < count; ++i) src[i] = data[static_cast<size_t>(i) * stride + d];
    for (int i = 0; i < count; ++i) {
      int start, row;
      if (i < half) {
        start = 0;
        row = i;
      } else if (i >= count - half) {
        start = count - window;
        row = i - start;
      } else {
        start = i - half;
        row = half;
      }
      double acc = 0.0;
      for (int k = 0; k < window; ++k) acc += H(row, k) * src[start + k];
      data[static_cast<size_t>(i) * stride + d] = static_cast<float>(acc);
    }
  }
}

}  // namespace trajaug
