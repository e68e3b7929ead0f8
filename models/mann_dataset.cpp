#include "models/mann_dataset.h"

#include <algorithm>
#include <cmath>

#include "control/features.h"
#include "motion/error.h"
#include "motion/math.h"
#include "motion/parallel.h"

namespace trajaug {

float wrap_pi(float a) {
  while (a > kPiF) a -= kTwoPiF;
  while (a < -kPiF) a += kTwoPiF;
  return a;
}

void root_frame_pose(const std::vector<Vec3>& wp, const std::vector<Quat>& wr, const std::vector<Vec3>& wv,
                     MannPose& out) {
  const int J = static_cast<int>(wp.size());
  out.resize(J - 1);
  const Quat inv = wr[0].conjugate();
  for (int j = 1; j < J; ++j) {
    out.position[j - 1] = inv * (wp[j] - wp[0]);
    out.rotation[j - 1] = quat_to_6d(inv * wr[j]);
    out.velocity[j - 1] = inv * wv[j];
  }
}

namespace {

void build_pair(const MotionDatabase& db, const MannLayout& l, const ClipRange& r, int f, float* x, float* g, float* y) {
  const int J = db.num_bones, C = l.channels;
  const PhaseData& ph = db.phases;
  std::vector<Vec3> wp(J), wv(J), wa(J);
  std::vector<Quat> wr(J);
  auto root = [&](int frame, Vec3& p, Quat& q, Vec3& v) {
    p = db.bone_positions[db.index(frame, 0)];
    q = db.bone_rotations[db.index(frame, 0)];
    v = db.bone_velocities[db.index(frame, 0)];
  };
  auto clamp = [&](int frame) { return std::clamp(frame, r.start, r.stop - 1); };
  Vec3 p0, v0, p, v;
  Quat q0, q;
  // Input at f.
  MannInputState in;
  root(f, p0, q0, v0);
  const Quat inv0 = q0.conjugate();
  for (int k = 0; k < MannLayout::kSamples; ++k) {
    const int s = clamp(f + (k - MannLayout::kPast) * MannLayout::kTrajectoryStride);
    root(s, p, q, v);
    in.traj_pos[k] = inv0 * (p - p0);
    in.traj_dir[k] = inv0 * (q * Vec3::UnitZ());
    in.traj_vel[k] = inv0 * v;
    in.traj_gait[k] = database_gait_class(db, s);
  }
  database_world(db, f, wp.data(), wr.data(), wv.data(), wa.data());
  root_frame_pose(wp, wr, wv, in.pose);
  in.manifold.resize(static_cast<size_t>(l.g_size()));
  for (int k = 0; k < MannLayout::kSamples; ++k) {
    const int o = (k - MannLayout::kPast) * MannLayout::kPhaseStride;
    float* m = in.manifold.data() + static_cast<size_t>(k) * 2 * C;
    if (o <= 0) {
      const size_t i = static_cast<size_t>(clamp(f + o)) * C;
      std::copy(ph.manifold.begin() + 2 * i, ph.manifold.begin() + 2 * (i + C), m);
    } else {
      const size_t i = static_cast<size_t>(f) * C;
      extrapolate_manifold(&ph.phase[i], &ph.frequency[i], &ph.amplitude[i], C, o / db.fps, m);
    }
  }
  encode_mann_input(l, in, x, g);
  // Output at f + 1, in its root frame.
  const int n = f + 1;
  MannOutputState out;
  Vec3 p1, v1;
  Quat q1;
  root(n, p1, q1, v1);
  const Quat inv1 = q1.conjugate();
  database_world(db, n, wp.data(), wr.data(), wv.data(), wa.data());
  root_frame_pose(wp, wr, wv, out.pose);
  for (int k = 0; k < MannLayout::kPast; ++k) {
    const int s = clamp(n + (k + 1) * MannLayout::kTrajectoryStride);
    root(s, p, q, v);
    out.traj_pos[k] = inv1 * (p - p1);
    out.traj_dir[k] = inv1 * (q * Vec3::UnitZ());
    out.traj_vel[k] = inv1 * v;
  }
  const Vec3 d = inv0 * (p1 - p0);
  out.dx = d.x();
  out.dz = d.z();
  out.dyaw = wrap_pi(yaw_of(q1 * Vec3::UnitZ()) - yaw_of(q0 * Vec3::UnitZ()));
  const size_t i = static_cast<size_t>(n) * C;
  out.manifold.assign(ph.manifold.begin() + 2 * i, ph.manifold.begin() + 2 * (i + C));
  out.frequency.assign(ph.frequency.begin() + i, ph.frequency.begin() + i + C);
  for (int c = 0; c < l.contacts; ++c) out.contacts.push_back(db.contact(n, c) ? 1.0f : 0.0f);
  encode_mann_output(l, out, y);
}

}  // namespace

std::vector<float> mann_gait_amplitudes(const MotionDatabase& db) {
  if (db.phases.empty()) fail("mann: the database has no phases; run `trajaug phases` first");
  const int C = db.phases.channels, K = MannLayout::kGaitClasses;
  std::vector<double> sum(static_cast<size_t>(K) * C, 0.0);
  std::vector<int> count(K, 0);
  for (int f = 0; f < db.num_frames; ++f) {
    const int k = database_gait_class(db, f);
    if (k < 0 || k >= K) continue;
    ++count[k];
    for (int c = 0; c < C; ++c) sum[static_cast<size_t>(k) * C + c] += db.phases.amplitude[static_cast<size_t>(f) * C + c];
  }
  std::vector<float> out(sum.size(), 0.0f);
  for (int k = 0; k < K; ++k) {
    for (int c = 0; c < C && count[k] > 0; ++c) out[static_cast<size_t>(k) * C + c] = static_cast<float>(sum[static_cast<size_t>(k) * C + c] / count[k]);
  }
  return out;
}

MannDataset build_mann_dataset(const MotionDatabase& db, int threads) {
  if (db.phases.empty()) fail("mann: the database has no phases; run `trajaug phases` first");
  db.validate();
  MannDataset d;
  d.layout.bones = db.num_bones;
  d.layout.channels = db.phases.channels;
  d.layout.contacts = db.num_contacts();
  std::vector<const ClipRange*> range_of;
  for (const ClipRange& r : db.ranges) {
    for (int f = r.start; f + 1 < r.stop; ++f) {
      d.frames.push_back(f);
      range_of.push_back(&r);
    }
  }
  if (d.frames.empty()) fail("mann: no range has two frames");
  const MannLayout& l = d.layout;
  const size_t n = d.frames.size();
  d.x.resize(n * l.x_size());
  d.g.resize(n * l.g_size());
  d.y.resize(n * l.y_size());
  // Pairs are independent (each writes its own rows): the same bytes for any thread count.
  parallel_for(n, std::min(threads, 64), [&](size_t i) {
    try {
      build_pair(db, l, *range_of[i], d.frames[i], &d.x[i * l.x_size()], &d.g[i * l.g_size()], &d.y[i * l.y_size()]);
    } catch (const std::exception& e) {
      fail("mann: {}", e.what());
    }
  });
  return d;
}

}  // namespace trajaug
