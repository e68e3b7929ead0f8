#pragma once
// Raw captures -> MotionDatabase. Per clip: (mirror) -> resample to the database
// rate with the profile's time scale -> simulation root bone -> velocities by
// central differences -> contacts -> gait labels. Clips are independent, so they
// are built in parallel and concatenated in input order (same bytes for any
// thread count).

#include <string>
#include <vector>

#include "motion/clip.h"
#include "motion/clip_ops.h"
#include "motion/database.h"
#include "motion/skeleton.h"
#include "motion/skeleton_profile.h"

namespace trajaug {

class YamlMap;

// A gait label override for a span of a take, in seconds of the source take.
struct GaitLabelSpan {
  std::string take;
  double start_s = 0.0, end_s = 0.0;
  bool has_speed = false, has_direction = false;
  GaitSpeed speed = GaitSpeed::kIdle;
  GaitDirection direction = GaitDirection::kForward;
};

// CSV with header `take,start_s,end_s,gait,direction`; gait idle|walk|run or '-',
// direction forward|sideways|backward or '-' ('-' keeps the inferred label).
std::vector<GaitLabelSpan> read_label_file(const std::string& path);

struct ImportOptions {
  float fps = 60.0f;
  ResampleMethod resample = ResampleMethod::kCubic;
  bool mirror = false;     // add a mirrored copy of every clip
  std::string label_file;  // optional CSV of GaitLabelSpan
  int threads = 1;

  // Reads the `import:` section of a config (keys fps, resample, mirror, label_file).
  static ImportOptions from_yaml(const YamlMap& section, ImportOptions defaults);
};

// One clip of `skeleton` (a BVH skeleton with the profile applied) into a
// one-range database.
MotionDatabase build_clip_database(const Skeleton& skeleton, const SkeletonProfile& profile, const Clip& clip,
                                   const ImportOptions& options, const std::vector<GaitLabelSpan>& labels);

// Many clips of one skeleton; mirrored copies (if asked) follow each original.
MotionDatabase build_database(const Skeleton& skeleton, const SkeletonProfile& profile, const std::vector<Clip>& clips,
                              const ImportOptions& options);

// Reads BVH files (a directory means every *.bvh in it, sorted by name), checks
// they share one hierarchy, and builds the database.
MotionDatabase import_bvh(const std::vector<std::string>& paths, const SkeletonProfile& profile,
                          const ImportOptions& options);

// Velocities and angular velocities (parent frame) of frames [start, start+count)
// by central differences, with the reference's linear extrapolation at both ends.
void compute_velocities(MotionDatabase& db, int start, int count);

// Gait of one frame from root speed and the facing-vs-velocity angle.
void infer_gait(float speed_mps, float angle_deg, const GaitThresholds& t, GaitSpeed* speed, GaitDirection* direction);

// Contacts from speeds: speed < threshold, then a majority vote over a window of
// `filter_frames` (offsets -w/2 .. w-w/2-1; contact when at least ceil(w/2) vote for it).
std::vector<uint8_t> detect_contacts(const std::vector<float>& speeds, float threshold_mps, int filter_frames);

}  // namespace trajaug
