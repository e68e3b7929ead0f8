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

struct SkeletonProfile {
  struct Contact {
    std::string joint;
    float height_m = 0.0f;
    bool detect = false;
  };

  std::string name;
  std::string source;         // file or "embedded:NAME", for messages
  float units_to_m = 0.01f;   // BVH length unit in metres (LaFAN1: cm)
  float time_scale = 1.0f;    // >1 plays the capture faster on import (LMM reference: 1.1)
  std::string hips, root_position, root_direction;
  Vec3 root_direction_axis = Vec3::UnitZ();
  std::string left_foot, right_foot, left_toe, right_toe;
  std::vector<Contact> contacts;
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

  // Fills roles, contacts and the mirror map of `skeleton` by joint name; throws
  // Error naming the profile and the missing joint.
  void apply(Skeleton& skeleton) const;
};

}  // namespace trajaug
