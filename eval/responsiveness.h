#pragma once
// Responsiveness, Eq. (6) of the paper (DESIGN.md "Metrics"): for each marked
// turn i of a test set, R_i = T_i^M - T_i^J, the seconds between the apex of
// the stick's turn (T^J: the frame of peak angular rate of the stick's
// direction inside the turn's window) and the apex of the character's turn
// (T^M: the frame of peak angular rate of its root's direction of travel,
// searched after T^J); R = the mean over turns.
//
// Definitions used here (the paper states only Eq. 6):
//  * The direction of travel at frame f is that of the root's ground-plane
//    displacement from f - k to f + k, k = round(travel_window_s / 2 * fps)
//    (0.2 s: a central difference that steps and inertialization blends do not
//    turn into spikes). Frames moving slower than min_speed_mps have none.
//  * Angular rates (stick and travel) at a frame are the heading change since
//    the last frame with a direction, over the time between them (at most
//    max_gap_s), so a reversal through a near-stop still has its apex.
//  * The search for T^M runs from T^J to the earlier of the next turn's start
//    and T^J + max_delay_s.
//  * The character completes the turn when, inside that search, its direction
//    of travel comes within complete_within_deg of the stick's direction at the
//    end of the turn's window. T^M is the frame of peak angular rate between
//    T^J and apex_after_completion_s after that first frame within the
//    tolerance (a smooth 90° turn is within 30° before its apex is past).
//    A turn never completed has no R_i: it is counted in `not_completed` and
//    left out of the mean, never hidden.

#include <vector>

#include "control/control_input.h"
#include "eval/test_sets.h"
#include "motion/math.h"

namespace trajaug {

struct ResponsivenessOptions {
  double travel_window_s = 0.2;
  double min_speed_mps = 0.2;
  double max_delay_s = 3.0;
  double complete_within_deg = 30.0;
  double apex_after_completion_s = 0.25;
  double max_gap_s = 1.0;  // an angular rate spans at most this many seconds without a direction

  void validate() const;
};

struct TurnResponse {
  int stick_apex = -1;   // T^J (frame)
  int motion_apex = -1;  // T^M (frame), -1 when not completed
  int completed_at = -1; // first frame within the tolerance, -1 when never
  double delay_s = 0.0;  // R_i (0 when not completed)
  bool completed = false;
};

struct Responsiveness {
  double mean_delay_s = 0.0;  // R over the completed turns (0 when none)
  int turns = 0, completed = 0, not_completed = 0;
  std::vector<TurnResponse> per_turn;
};

// `root_positions`: the character's root per frame at the controls' rate, one
// per control frame. Throws Error when the sizes differ, a position is not
// finite, or the options are out of range.
Responsiveness responsiveness(const ControlTrajectory& controls, const std::vector<TestTurn>& turns,
                              const std::vector<Vec3>& root_positions, const ResponsivenessOptions& options = {});

}  // namespace trajaug
