#pragma once
// Motion-matching features (DESIGN.md "Motion matching"): per database frame a
// vector of blocks, each normalised by its block's standard deviation and
// weighted. Default 27-D: left/right foot positions and velocities (in the
// simulation bone's frame), hip velocity, future root positions (x, z) and facing
// directions (x, z) at +20/+40/+60 frames. An optional gait block (one-hot of
// {idle, walk, run} x {forward, strafe}) lets the search respect the gait.
//
// The schema comes from the config and is compiled once into column ranges;
// the matrix is flat row-major floats [frames x dims], searched over directly.

#include <string>
#include <vector>

#include "control/control_input.h"
#include "motion/database.h"

namespace trajaug {

class YamlMap;

enum class FeatureBlock { kFootPositions, kFootVelocities, kHipVelocity, kTrajectoryPositions, kTrajectoryDirections, kGait };

struct FeatureBlockSpec {
  FeatureBlock block = FeatureBlock::kFootPositions;
  float weight = 1.0f;
};

struct FeatureSchema {
  std::vector<FeatureBlockSpec> blocks;  // in vector order
  std::vector<int> trajectory_offsets = {20, 40, 60};  // frames at the database rate

  static FeatureSchema defaults();  // the 27-D schema with weights 0.75, 1, 1, 1, 1.5
  // Section `features:` with keys foot_positions, foot_velocities, hip_velocity,
  // trajectory_positions, trajectory_directions, gait (each a weight; 0 drops the
  // block) and trajectory_frames (a list of three offsets).
  static FeatureSchema from_yaml(const YamlMap& section);
  int block_size(FeatureBlock b) const;
  int dims() const;
  // First column of a block, -1 if absent.
  int column(FeatureBlock b) const;
};

const char* feature_block_name(FeatureBlock b);

struct FeatureMatrix {
  FeatureSchema schema;
  int frames = 0;
  int dims = 0;
  std::vector<float> values;  // normalised and weighted: (raw - offset) / scale, [frames * dims]
  std::vector<float> offset;  // per column: the mean
  std::vector<float> scale;   // per column: the block's std / the block's weight

  const float* row(int frame) const { return values.data() + static_cast<size_t>(frame) * dims; }
  void normalise(const float* raw, float* out) const;  // one raw vector -> search space
  void validate() const;
};

// Raw (un-normalised) features of every frame of `db`; the trajectory samples
// clamp at the end of each range, as the reference does.
std::vector<float> compute_raw_features(const MotionDatabase& db, const FeatureSchema& schema);

// Raw features, then per-block normalisation. When the database stores a
// normalisation for this very schema (db.features), that one is used, so a
// database is always searched with the statistics it was written with;
// otherwise they are computed. A block whose standard deviation is zero is an
// error naming the block (never a silent epsilon).
FeatureMatrix build_features(const MotionDatabase& db, const FeatureSchema& schema);

// The stored form of a matrix's normalisation, and whether a stored one belongs
// to `schema`.
FeatureNormalisation feature_normalisation(const FeatureMatrix& features);
bool normalisation_matches(const FeatureNormalisation& stored, const FeatureSchema& schema);
// The normalisation statistics, gathered a database (or a part of one: whole
// ranges) at a time, so a database written in pieces gets the statistics of
// the whole: per column the mean; per block one scale, the mean of its
// columns' standard deviations divided by the block's weight (the reference's
// normalisation). Sums run in double in frame order, so the same frames in any
// split of parts give the same bits.
class FeatureStatistics {
 public:
  explicit FeatureStatistics(FeatureSchema schema);
  void add(const MotionDatabase& part);                 // its raw features, every frame
  void add_raw(const float* raw, int frames);           // rows of schema.dims() raw values
  int64_t frames() const { return frames_; }
  // Throws Error naming a block whose standard deviation is zero, or when no frame was added.
  FeatureNormalisation normalisation() const;

 private:
  FeatureSchema schema_;
  int64_t frames_ = 0;
  std::vector<double> sum_, sum_sq_;
};

// Computes the features of `db` under `schema` (ignoring any stored statistics)
// and stores their normalisation in db.features.
void store_feature_normalisation(MotionDatabase& db, const FeatureSchema& schema);

// The gait class of a database frame as a control would name it:
// gait speed x (forward | strafe = sideways or backward).
int database_gait_class(const MotionDatabase& db, int frame);

// The class database_gait_class would give the motion `input` asks for, so a
// learned controller is fed labels that mean what its training labels meant:
// the speed from the control's gait; "strafe" only when the stick points more
// than `forward_within_deg` away from the held facing (a strafe-style stick
// straight ahead moves forward, and the data labels that forward); idle is
// always class 0 (the data labels standing forward).
int control_gait_class_as_labelled(const ControlInput& input, float forward_within_deg = 45.0f);

}  // namespace trajaug
