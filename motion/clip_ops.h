#pragma once
// Operations on clips: resampling to the database rate (with an optional time
// scale), left/right mirroring, world-space evaluation, and the signal helpers
// the database builder uses (Savitzky-Golay smoothing, central differences).

#include <vector>

#include "motion/clip.h"
#include "motion/skeleton.h"

namespace trajaug {

enum class ResampleMethod { kCubic, kLinear };

// The number of frames resample_clip gives (without resampling).
int resampled_frame_count(const Clip& clip, float target_fps, float time_scale);

// Resamples to target_fps. time_scale > 1 plays the clip faster (the LMM
// reference plays LaFAN1 1/0.9 times as fast, kHoldenTimeScale): output frame
// k samples source time k * time_scale / target_fps. kCubic: Catmull-Rom on positions and on
// hemisphere-aligned quaternion components, renormalised (as the reference's
// cubic griddata); kLinear: lerp and slerp. An exact copy when nothing changes.
Clip resample_clip(const Clip& clip, float target_fps, float time_scale, ResampleMethod method);

// Mirrors across the character's sagittal plane (world X -> -X, Left <-> Right).
// World transforms: p'_j = M p_m(j), R'_j = M R_m(j) M C, with M = diag(-1,1,1) and
// C = diag(skeleton.mirror_local_flip), the local correction that keeps the
// mirrored pose consistent with the skeleton's offsets (C o_k = M o_m(k)).
// Mirroring twice gives the clip back.
Clip mirror_clip(const Skeleton& skeleton, const Clip& clip);

// World positions and rotations of every frame: [frame * bones + bone].
void clip_world(const Skeleton& skeleton, const Clip& clip, std::vector<Vec3>& world_pos,
                std::vector<Quat>& world_rot);

// Savitzky-Golay smoothing (polynomial `order`, odd `window`) of a signal of
// `count` samples with `stride` floats between samples, in place over `dims`
// components. Edges fit one polynomial to the first/last window ("interp" mode).
// A window longer than the signal shrinks to fit; below order + 2 it is a no-op.
void savgol_smooth(float* data, int count, int dims, int stride, int window, int order);

// Odd window length of about `seconds` at `fps` (at least 1).
int odd_window(float seconds, float fps);

}  // namespace trajaug
