#include "control/features.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "motion/error.h"
#include "motion/gait_label.h"
#include "motion/yaml_config.h"

namespace trajaug {

const char* feature_block_name(FeatureBlock b) {
  switch (b) {
    case FeatureBlock::kFootPositions: return "foot_positions";
    case FeatureBlock::kFootVelocities: return "foot_velocities";
    case FeatureBlock::kHipVelocity: return "hip_velocity";
    case FeatureBlock::kTrajectoryPositions: return "trajectory_positions";
    case FeatureBlock::kTrajectoryDirections: return "trajectory_directions";
    case FeatureBlock::kGait: return "gait";
  }
  return "?";
}

FeatureSchema FeatureSchema::defaults() {
  FeatureSchema s;
  s.blocks = {{FeatureBlock::kFootPositions, 0.75f},
              {FeatureBlock::kFootVelocities, 1.0f},
              {FeatureBlock::kHipVelocity, 1.0f},
              {FeatureBlock::kTrajectoryPositions, 1.0f},
              {FeatureBlock::kTrajectoryDirections, 1.5f}};
  return s;
}

FeatureSchema FeatureSchema::from_yaml(const YamlMap& m) {
  m.expect_keys({"foot_positions", "foot_velocities", "hip_velocity", "trajectory_positions", "trajectory_directions",
                 "gait", "trajectory_frames"});
  FeatureSchema s;
  const FeatureSchema d = defaults();
  const FeatureBlock all[] = {FeatureBlock::kFootPositions, FeatureBlock::kFootVelocities, FeatureBlock::kHipVelocity,
                              FeatureBlock::kTrajectoryPositions, FeatureBlock::kTrajectoryDirections, FeatureBlock::kGait};
  for (FeatureBlock b : all) {
    float fallback = 0.0f;
    for (const auto& spec : d.blocks) {
      if (spec.block == b) fallback = spec.weight;
    }
    const float w = static_cast<float>(m.number(feature_block_name(b), fallback, 0.0, 100.0));
    if (w > 0.0f) s.blocks.push_back({b, w});
  }
  if (s.blocks.empty()) fail("{}: every feature block has weight 0; at least one is needed", m.source());
  if (m.has("trajectory_frames")) {
    const auto v = m.numbers("trajectory_frames", 3);
    s.trajectory_offsets.clear();
    for (double x : v) {
      if (x < 1 || x > 600 || x != std::floor(x)) fail("{}: entries must be whole frames in [1, 600]", m.where("trajectory_frames"));
      s.trajectory_offsets.push_back(static_cast<int>(x));
    }
  }
  return s;
}

int FeatureSchema::block_size(FeatureBlock b) const {
  const int t = static_cast<int>(trajectory_offsets.size());
  switch (b) {
    case FeatureBlock::kFootPositions:
    case FeatureBlock::kFootVelocities: return 6;
    case FeatureBlock::kHipVelocity: return 3;
    case FeatureBlock::kTrajectoryPositions:
    case FeatureBlock::kTrajectoryDirections: return 2 * t;
    case FeatureBlock::kGait: return kNumControlClasses;
  }
  return 0;
}

int FeatureSchema::dims() const {
  int n = 0;
  for (const auto& b : blocks) n += block_size(b.block);
  return n;
}

int FeatureSchema::column(FeatureBlock b) const {
  int c = 0;
  for (const auto& spec : blocks) {
    if (spec.block == b) return c;
    c += block_size(spec.block);
  }
  return -1;
}

void FeatureMatrix::normalise(const float* raw, float* out) const {
  for (int c = 0; c < dims; ++c) out[c] = (raw[c] - offset[c]) / scale[c];
}

void FeatureMatrix::validate() const {
  if (dims != schema.dims() || values.size() != static_cast<size_t>(frames) * dims || offset.size() != static_cast<size_t>(dims) ||
      scale.size() != static_cast<size_t>(dims)) {
    fail("features: sizes do not match {} frames x {} dims", frames, dims);
  }
  for (int c = 0; c < dims; ++c) {
    if (!std::isfinite(offset[c]) || !std::isfinite(scale[c]) || !(scale[c] > 0.0f)) fail("features: column {} has a bad normalisation", c);
  }
  for (float v : values) {
    if (!std::isfinite(v)) fail("features: a non-finite value");
  }
}

FeatureStatistics::FeatureStatistics(FeatureSchema schema) : schema_(std::move(schema)) {
  sum_.assign(static_cast<size_t>(schema_.dims()), 0.0);
  sum_sq_.assign(sum_.size(), 0.0);
}

void FeatureStatistics::add(const MotionDatabase& part) {
  if (part.num_frames == 0) return;
  const std::vector<float> raw = compute_raw_features(part, schema_);
  add_raw(raw.data(), part.num_frames);
}

void FeatureStatistics::add_raw(const float* raw, int frames) {
  const size_t dims = sum_.size();
  for (int f = 0; f < frames; ++f) {
    const float* row = raw + static_cast<size_t>(f) * dims;
    for (size_t c = 0; c < dims; ++c) {
      const double x = row[c];
      sum_[c] += x;
      sum_sq_[c] += x * x;
    }
  }
  frames_ += frames;
}

FeatureNormalisation FeatureStatistics::normalisation() const {
  if (frames_ == 0) fail("features: no frames to compute the normalisation from");
  FeatureNormalisation n;
  for (const auto& b : schema_.blocks) {
    n.blocks.push_back(static_cast<uint8_t>(b.block));
    n.weights.push_back(b.weight);
  }
  n.trajectory_offsets.assign(schema_.trajectory_offsets.begin(), schema_.trajectory_offsets.end());
  const size_t dims = sum_.size();
  n.offset.resize(dims);
  n.scale.resize(dims);
  const double count = static_cast<double>(frames_);
  int col = 0;
  for (const auto& spec : schema_.blocks) {
    const int w = schema_.block_size(spec.block);
    double std_sum = 0.0;
    for (int c = col; c < col + w; ++c) {
      const double mean = sum_[static_cast<size_t>(c)] / count;
      std_sum += std::sqrt(std::max(0.0, sum_sq_[static_cast<size_t>(c)] / count - mean * mean));
    }
    const double block_std = std_sum / w;
    if (!(block_std > 1e-8)) {
      fail("features: block '{}' has zero variance over the {} frames of the database; drop it (weight 0) or use "
           "more varied data", feature_block_name(spec.block), frames_);
    }
    for (int c = col; c < col + w; ++c) {
      n.offset[static_cast<size_t>(c)] = static_cast<float>(sum_[static_cast<size_t>(c)] / count);
      n.scale[static_cast<size_t>(c)] = static_cast<float>(block_std / spec.weight);
    }
    col += w;
  }
  return n;
}

FeatureNormalisation feature_normalisation(const FeatureMatrix& m) {
  FeatureNormalisation n;
  for (const auto& b : m.schema.blocks) {
    n.blocks.push_back(static_cast<uint8_t>(b.block));
    n.weights.push_back(b.weight);
  }
  n.trajectory_offsets.assign(m.schema.trajectory_offsets.begin(), m.schema.trajectory_offsets.end());
  n.offset = m.offset;
  n.scale = m.scale;
  return n;
}

bool normalisation_matches(const FeatureNormalisation& n, const FeatureSchema& schema) {
  if (n.empty() || n.blocks.size() != schema.blocks.size()) return false;
  for (size_t i = 0; i < n.blocks.size(); ++i) {
    if (n.blocks[i] != static_cast<uint8_t>(schema.blocks[i].block) || n.weights[i] != schema.blocks[i].weight) return false;
  }
  return std::equal(n.trajectory_offsets.begin(), n.trajectory_offsets.end(), schema.trajectory_offsets.begin(),
                    schema.trajectory_offsets.end());
}

void store_feature_normalisation(MotionDatabase& db, const FeatureSchema& schema) {
  if (db.num_frames < 2) fail("features: the database has {} frames; at least 2 are needed", db.num_frames);
  FeatureStatistics stats(schema);
  stats.add(db);
  db.features = stats.normalisation();
}

int database_gait_class(const MotionDatabase& db, int frame) {
  const int speed = static_cast<int>(db.gait_speed[frame]);
  const int strafe = db.gait_direction[frame] == GaitDirection::kForward ? 0 : 1;
  return speed * 2 + strafe;
}

int control_gait_class_as_labelled(const ControlInput& in, float forward_within_deg) {
  if (in.gait == ControlGait::kIdle) return 0;
  int strafe = 0;
  if (in.style == ControlStyle::kStrafe && in.stick.norm() > 1e-6f) {
    // The importer's direction rule, with the stick as the velocity.
    GaitThresholds t;
    t.forward_within_deg = forward_within_deg;
    strafe = gait_direction_from_angle(facing_to_velocity_deg(in.facing, in.stick), t) == GaitDirection::kForward ? 0 : 1;
  }
  return static_cast<int>(in.gait) * 2 + strafe;
}

std::vector<float> compute_raw_features(const MotionDatabase& db, const FeatureSchema& schema) {
  const int dims = schema.dims();
  const int nb = db.num_bones;
  const SkeletonRoles& roles = db.skeleton.roles;
  if (roles.left_foot < 0 || roles.right_foot < 0 || roles.hips < 0) {
    fail("features: the database skeleton lacks foot or hip roles (profile '{}')", db.profile);
  }
  std::vector<float> raw(static_cast<size_t>(db.num_frames) * dims);
  std::vector<Vec3> p(nb), v(nb), av(nb);
  std::vector<Quat> r(nb);
  for (const ClipRange& range : db.ranges) {
    for (int f = range.start; f < range.stop; ++f) {
      database_world(db, f, p.data(), r.data(), v.data(), av.data());
      const Vec3 root_pos = p[0];
      const Quat root_inv = r[0].conjugate();
      float* out = raw.data() + static_cast<size_t>(f) * dims;
      for (const auto& spec : schema.blocks) {
        switch (spec.block) {
          case FeatureBlock::kFootPositions:
            for (int side = 0; side < 2; ++side) {
              const Vec3 x = root_inv * (p[side == 0 ? roles.left_foot : roles.right_foot] - root_pos);
              *out++ = x.x(), *out++ = x.y(), *out++ = x.z();
            }
            break;
          case FeatureBlock::kFootVelocities:
            for (int side = 0; side < 2; ++side) {
              const Vec3 x = root_inv * v[side == 0 ? roles.left_foot : roles.right_foot];
              *out++ = x.x(), *out++ = x.y(), *out++ = x.z();
            }
            break;
          case FeatureBlock::kHipVelocity: {
            const Vec3 x = root_inv * v[roles.hips];
            *out++ = x.x(), *out++ = x.y(), *out++ = x.z();
            break;
          }
          case FeatureBlock::kTrajectoryPositions:
            for (int off : schema.trajectory_offsets) {
              const int g = std::min(f + off, range.stop - 1);
              const Vec3 x = root_inv * (db.bone_positions[db.index(g, 0)] - root_pos);
              *out++ = x.x(), *out++ = x.z();
            }
            break;
          case FeatureBlock::kTrajectoryDirections:
            for (int off : schema.trajectory_offsets) {
              const int g = std::min(f + off, range.stop - 1);
              const Vec3 x = root_inv * (db.bone_rotations[db.index(g, 0)] * Vec3::UnitZ());
              *out++ = x.x(), *out++ = x.z();
            }
            break;
          case FeatureBlock::kGait: {
            const int cls = database_gait_class(db, f);
            for (int k = 0; k < kNumControlClasses; ++k) *out++ = k == cls ? 1.0f : 0.0f;
            break;
          }
        }
      }
    }
  }
  return raw;
}

FeatureMatrix build_features(const MotionDatabase& db, const FeatureSchema& schema) {
  FeatureMatrix m;
  m.schema = schema;
  m.frames = db.num_frames;
  m.dims = schema.dims();
  if (db.num_frames < 2) fail("features: the database has {} frames; at least 2 are needed", db.num_frames);
  m.values = compute_raw_features(db, schema);
  m.offset.assign(m.dims, 0.0f);
  m.scale.assign(m.dims, 1.0f);
  if (normalisation_matches(db.features, schema) && db.features.offset.size() == static_cast<size_t>(m.dims)) {
    m.offset = db.features.offset;
    m.scale = db.features.scale;
    for (int f = 0; f < m.frames; ++f) {
      float* row = m.values.data() + static_cast<size_t>(f) * m.dims;
      for (int c = 0; c < m.dims; ++c) row[c] = (row[c] - m.offset[c]) / m.scale[c];
    }
    return m;
  }
  FeatureStatistics stats(schema);
  stats.add_raw(m.values.data(), m.frames);
  const FeatureNormalisation n = stats.normalisation();
  m.offset = n.offset;
  m.scale = n.scale;
  for (int f = 0; f < m.frames; ++f) {
    float* row = m.values.data() + static_cast<size_t>(f) * m.dims;
    for (int c = 0; c < m.dims; ++c) row[c] = (row[c] - m.offset[c]) / m.scale[c];
  }
  return m;
}

}  // namespace trajaug
