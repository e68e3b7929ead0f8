#pragma once
// MotionDatabase: the unit every stage reads and writes. Flat per-frame, per-bone
// arrays at one rate (60 Hz default); bone 0 is the "simulation" root bone (the
// smoothed ground projection of the chest, facing the hips' forward), so every
// other bone's local transform is relative to it, as in the LMM reference.
// Frames are grouped into ranges, one per imported (or synthesized) clip.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/math.h"
#include "motion/skeleton.h"

namespace trajaug {

enum class GaitSpeed : uint8_t { kIdle = 0, kWalk = 1, kRun = 2 };
enum class GaitDirection : uint8_t { kForward = 0, kSideways = 1, kBackward = 2 };
constexpr int kNumGaitSpeeds = 3;
constexpr int kNumGaitDirections = 3;
const char* gait_speed_name(GaitSpeed g);
const char* gait_direction_name(GaitDirection d);
GaitSpeed parse_gait_speed(const std::string& s, const std::string& context);
GaitDirection parse_gait_direction(const std::string& s, const std::string& context);

struct ClipRange {
  int start = 0;  // first frame
  int stop = 0;   // one past the last frame
  std::string source;  // take name (file stem)
  bool mirrored = false;
  int length() const { return stop - start; }
};

// The motion-matching feature normalisation a database was searched with
// (augment/features.h compiles the schema; this is its stored form): block ids
// and weights, trajectory frame offsets, and per-column offset and scale.
struct FeatureNormalisation {
  std::vector<uint8_t> blocks;
  std::vector<float> weights;
  std::vector<int32_t> trajectory_offsets;
  std::vector<float> offset, scale;
  bool empty() const { return offset.empty(); }
};

// DeepPhase phases of every frame (`trajaug phases`), per channel c of
// `channels`: [frame * channels + c]; the manifold [(frame * channels + c) * 2
// + {0, 1}] = (A sin 2 pi phi, A cos 2 pi phi).
struct PhaseData {
  int channels = 0;
  float window_s = 0.0f;         // the periodic autoencoder's window
  std::vector<float> phase;      // in [0, 1)
  std::vector<float> frequency;  // Hz
  std::vector<float> amplitude;  // >= 0
  std::vector<float> offset;
  std::vector<float> manifold;
  bool empty() const { return channels == 0; }
  // Sets the manifold from phase and amplitude.
  void compute_manifold();
};

struct MotionDatabase {
  Skeleton skeleton;  // bone 0 = "Simulation"; roles/contacts/mirror index this skeleton
  std::string profile;  // the skeleton profile it was imported with
  float fps = 60.0f;
  int num_frames = 0;
  int num_bones = 0;
  // [frame * num_bones + bone], local to the parent (bone 0: world).
  std::vector<Vec3> bone_positions;           // m
  std::vector<Quat> bone_rotations;           // unit
  std::vector<Vec3> bone_velocities;          // m/s, parent frame
  std::vector<Vec3> bone_angular_velocities;  // rad/s, parent frame
  std::vector<int> contact_bones;             // the `detect` contact joints
  std::vector<uint8_t> contacts;              // [frame * contact_bones.size() + c], 0/1
  std::vector<GaitSpeed> gait_speed;          // per frame
  std::vector<GaitDirection> gait_direction;  // per frame (idle frames: kForward)
  std::vector<ClipRange> ranges;
  FeatureNormalisation features;  // empty until a stage computes it (import, augment)
  PhaseData phases;               // empty until `trajaug phases`; cleared by append()

  size_t index(int frame, int bone) const { return static_cast<size_t>(frame) * num_bones + bone; }
  int num_contacts() const { return static_cast<int>(contact_bones.size()); }
  bool contact(int frame, int c) const { return contacts[static_cast<size_t>(frame) * contact_bones.size() + c] != 0; }
  float duration_s() const { return num_frames / fps; }

  // Throws Error naming the first fault: array sizes, ranges that do not tile
  // the frames, non-finite values, non-unit rotations, labels out of range.
  void validate() const;
  // Appends another database of the same skeleton and rate (ranges shifted).
  void append(const MotionDatabase& other);
  // Reserves room for `frames` frames so a sequence of appends copies once.
  void reserve_frames(int frames, int bones, int contacts);
};

// World positions, rotations, velocities and angular velocities of one frame.
void database_world(const MotionDatabase& db, int frame, Vec3* pos, Quat* rot, Vec3* vel, Vec3* angvel);

}  // namespace trajaug
