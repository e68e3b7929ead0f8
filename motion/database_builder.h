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
#include "motion/gait_label.h"  // infer_gait, gait_from_velocity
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

// The LaFAN1 takes and source frame ranges [start, stop) (30 Hz frames) of the
// LMM reference's database.bin (orangeduck/Motion-Matching,
// resources/generate_database.py), and its speed-up: it samples 0.9 (2n - 1)
// frames at 60 Hz over a take of n frames at 30 Hz, i.e. plays it 1/0.9 times
// as fast (not 1.1).
struct HoldenTake {
  const char* stem;
  int start, stop;
};
constexpr HoldenTake kHoldenTakes[] = {
    {"pushAndStumble1_subject5", 194, 351}, {"run1_subject5", 90, 7086}, {"walk1_subject5", 80, 7791}};
constexpr float kHoldenTimeScale = 1.0f / 0.9f;

struct ImportOptions {
  float fps = 60.0f;
  ResampleMethod resample = ResampleMethod::kCubic;
  bool mirror = false;     // add a mirrored copy of every clip
  std::string label_file;  // optional CSV of GaitLabelSpan
  // Import as the LMM reference does: each take cropped to its kHoldenTakes
  // range before resampling, played kHoldenTimeScale times as fast (the
  // profile's time_scale must be 1). A take not in kHoldenTakes, or shorter than
  // its range, is refused. Label spans are then in seconds of the cropped take.
  bool holden_compatible = false;
  int threads = 1;

  // Reads the `import:` section of a config (keys fps, resample, mirror,
  // label_file, holden_compatible).
  static ImportOptions from_yaml(const YamlMap& section, ImportOptions defaults);
};

// The fewest frames a clip may have at the database rate (the root smoothing,
// velocities and contact filter need them).
constexpr int kMinClipFrames = 8;

// One clip of `skeleton` (a BVH skeleton with the profile applied) into a
// one-range database.
MotionDatabase build_clip_database(const Skeleton& skeleton, const SkeletonProfile& profile, const Clip& clip,
                                   const ImportOptions& options, const std::vector<GaitLabelSpan>& labels);

// Many clips of one skeleton; mirrored copies (if asked) follow each original.
MotionDatabase build_database(const Skeleton& skeleton, const SkeletonProfile& profile, const std::vector<Clip>& clips,
                              const ImportOptions& options);

// Reads BVH files (a directory means every *.bvh in it, sorted by name), checks
// they share one hierarchy, and builds the database. A file the profile does not
// fit, one too short for kMinClipFrames at the database rate, or one with a
// position beyond kMaxAbsPositionM (motion/plausibility.h) is refused naming it.
MotionDatabase import_bvh(const std::vector<std::string>& paths, const SkeletonProfile& profile,
                          const ImportOptions& options);

// Velocities and angular velocities (parent frame) of frames [start, start+count)
// by central differences, with the reference's linear extrapolation at both ends.
void compute_velocities(MotionDatabase& db, int start, int count);

// Contacts from speeds: speed < threshold, then a majority vote over a window of
// `filter_frames` (offsets -w/2 .. w-w/2-1; contact when at least ceil(w/2) vote for it).
std::vector<uint8_t> detect_contacts(const std::vector<float>& speeds, float threshold_mps, int filter_frames);

// The foot-skating threshold (Eq. 5) of one contact joint and where it came from.
struct ContactThreshold {
  int joint = -1;            // database bone
  std::string name;
  float threshold_m = 0.0f;  // world height below which Eq. (5) counts the joint as in contact
  bool calibrated = false;   // false: the profile's height_m
  float planted_m = 0.0f;    // calibrated: the planted_percentile of its planted heights
  int planted_frames = 0;    // velocity-planted frames measured (the joint and its mirror twin)
  bool has_swing = false;    // enough swinging frames to cap the margin
  float swing_low_m = 0.0f;  // calibrated: the swing_percentile of its swinging heights
  int swing_frames = 0;      // frames faster than swing_speed_mps (the joint and its twin)
};

struct ContactThresholdReport {
  std::string profile;
  bool calibrate = false;  // the profile asked for calibration
  bool has_floor = false;
  float floor_m = 0.0f;    // calibrated: the floor (world Y) the planted heights stand on
  int frames = 0;          // frames measured
  std::vector<ContactThreshold> joints;  // in roles.contacts order

  // One line for the import log and `info`: the floor and every threshold in cm.
  std::string summary() const;
};

// Sets db.skeleton.roles.contacts[].height_threshold_m from `profile`, so every
// later stage (the .tadb, augmentation, the evaluation of controllers on this
// skeleton) scores foot skating with the same values. kProfile: the profile's
// height_m. kCalibrate (SkeletonProfile, ContactCalibration): per joint, pooled
// with its mirror twin over every range, the heights of the velocity-planted
// frames (speed < contact_speed_mps, majority filter) and of the swinging
// frames (speed > swing_speed_mps) give
//   floor     = min over joints of their planted floor_percentile,
//   planted   = the planted_percentile of the planted heights,
//   swing_low = the swing_percentile of the swinging heights,
//   threshold = max(planted + clamp((swing_low - planted) / 2, 0, margin_m), floor)
// (no cap with fewer than min_planted_frames swinging frames);
// a joint with fewer than min_planted_frames planted frames keeps the
// profile's height_m (throws Error naming the profile and the joint when the
// profile gives none). Throws Error when a calibrated threshold falls below
// y = 0 (a floor far below the origin: the metric cannot be stored). The same
// database always gives the same thresholds (they do not depend on the ones
// it holds). build_database calls it and logs summary().
ContactThresholdReport calibrate_contact_thresholds(MotionDatabase& db, const SkeletonProfile& profile);

}  // namespace trajaug
