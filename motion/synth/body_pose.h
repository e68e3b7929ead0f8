#pragma once
// Full-body pose of the procedural actor from its root path and footsteps:
// feet (planted, heel-strike and toe-off roll, swing arcs), pelvis (height kept
// within leg reach, bob, sway, rotation, lean into speed and turns), analytic
// two-bone leg IK onto the ankle targets, spine and shoulder counter-rotation,
// arm swing driven by the opposite foot's stride, a stabilised head, and idle
// weight shifts, breathing and glances. World bone frames are built from
// directions and turned into the skeleton's local rotations.

#include <string>
#include <vector>

#include "motion/clip.h"
#include "motion/skeleton.h"
#include "motion/synth/footsteps.h"
#include "motion/synth/root_path.h"
#include "motion/random.h"

namespace trajaug::synth {

struct BodyTrack {
  Clip clip;                         // LaFAN1 skeleton, metres, at `fps`
  std::vector<uint8_t> toe_contact;  // [frame * 2 + side]
  std::vector<float> step_hz;        // steps per second (0 while standing)
  std::vector<Mode> mode;            // the root segment per frame
};

// `skeleton` must be lafan1_skeleton() (joint order fixed).
BodyTrack animate_body(const Skeleton& skeleton, const RootPath& root, const Footsteps& steps,
                       const FootGeometry& geometry, double fps, Random& rng, const std::string& name);

}  // namespace trajaug::synth
