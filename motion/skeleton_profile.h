#pragma once
// A skeleton profile (YAML, configs/profiles/NAME.yaml, embedded in the binary)
// tells the importer how to read one family of captures: units, joint roles,
// contact joints and thresholds, the mirror map, root-bone smoothing and gait
// label thresholds. `lafan1` and `cmu` ship; users can pass a file path.

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "motion/skeleton.h"

namespace trajaug {

class YamlMap;

struct GaitThresholds {
  float idle_below_mps = 0.3f;      // root speed below: idle
  float run_above_mps = 2.6f;       // root speed above: run
  float forward_within_deg = 45.0f; // |facing vs velocity| below: forward
  float backward_beyond_deg = 135.0f;  // above: backward; between: sideways
};

// Where the foot-skating thresholds (Eq. 5) of the contact joints come from.
//  * kProfile: the profile's `height_m` per contact joint, as written (LaFAN1:
//    the paper's 2.2 cm toes / 8.7 cm heels).
//  * kCalibrate: measured from the imported source itself at import
//    (calibrate_contact_thresholds in motion/database_builder.h); `height_m`
//    is then optional and only a fallback for a joint with too few planted
//    frames to measure.
enum class ContactThresholdSource { kProfile, kCalibrate };

// The calibration rule (docs/DECISIONS.md "Foot-skating thresholds that fit
// the skeleton"). Heights are world Y in metres; "planted" frames are the
// velocity-detected contacts (speed < contact_speed_mps, majority filter of
// contact_filter_frames), each joint pooled with its mirror twin.
// "Swinging" frames are those where the joint moves faster than swing_speed_mps.
//  floor      = min over joints of the floor_percentile of the planted heights
//  planted    = the planted_percentile of the joint's planted heights
//  swing_low  = the swing_percentile of the joint's swinging heights
//  threshold  = planted + min(margin_m, (swing_low - planted) / 2), clamped to
//               [planted, ...] and at least the floor: just above the planted
//               foot, but at most halfway to where the swinging foot skims the
//               ground (a foot in mid-swing is not in contact, however low).
struct ContactCalibration {
  float floor_percentile = 5.0f;     // robust lowest planted level (a few frames through the floor)
  float planted_percentile = 95.0f;  // a high percentile of the planted heights
  float margin_m = 0.01f;            // room for touch-down / lift-off frames the speed test misses
  float swing_speed_mps = 1.0f;      // faster: the foot is swinging, not in contact
  float swing_percentile = 5.0f;     // the swinging foot's robust lowest height
  int min_planted_frames = 30;       // fewer (per joint pair): fall back to height_m; fewer swinging: no cap
};

struct SkeletonProfile {
  struct Contact {
    std::string joint;
    float height_m = 0.0f;
    bool has_height = false;  // height_m given in the profile
    bool detect = false;
  };

  std::string name;
  std::string source;         // file or "embedded:NAME", for messages
  float units_to_m = 0.01f;   // BVH length unit in metres (LaFAN1: cm)
  float time_scale = 1.0f;    // >1 plays the capture faster on import (LMM reference: 1/0.9)
  std::string hips, root_position, root_direction;
  Vec3 root_direction_axis = Vec3::UnitZ();
  std::string left_foot, right_foot, left_toe, right_toe;
  std::vector<Contact> contacts;
  ContactThresholdSource contact_thresholds = ContactThresholdSource::kProfile;  // YAML: profile | calibrate
  ContactCalibration contact_calibration;  // YAML `contact_calibration:` (only with calibrate)
  std::vector<std::pair<std::string, std::string>> mirror_prefixes;  // (left, right) name prefixes
  std::vector<std::pair<std::string, std::string>> mirror_pairs;     // explicit pairs
  std::optional<Vec3> mirror_local_flip;  // else fitted from the offsets
  float contact_speed_mps = 0.15f;
  int contact_filter_frames = 6;
  float root_position_smoothing_s = 0.5f;
  float root_direction_smoothing_s = 1.0f;
  GaitThresholds gait;

  static SkeletonProfile from_yaml(const YamlMap& map);
  // A name of an embedded profile ("lafan1", "cmu") or a path to a YAML file.
  static SkeletonProfile load(const std::string& name_or_path);
  static std::vector<std::string> embedded_names();
  // The YAML text of an embedded profile ("" when `name` is not one): what a
  // cache key hashes, so a changed built-in profile invalidates its stages.
  static std::string embedded_text(const std::string& name);

  // Fills roles, contacts and the mirror map of `skeleton` by joint name; throws
  // Error naming the profile and the missing joint. Contact thresholds are the
  // profile's height_m (0 where a calibrate profile gives none: the importer
  // measures them, see calibrate_contact_thresholds).
  void apply(Skeleton& skeleton) const;
};

}  // namespace trajaug
