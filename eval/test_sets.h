#pragma once
// The test control sets of the paper (§5; DESIGN.md "Test control sets"): what
// every controller is steered with when it is scored. All are deterministic.
//
//  * walk     forward walking: long smooth curves, a five-pointed star (five
//             144° turns) and two 180° reversals.
//  * strafe   forward, sideways and backward walking and running with the facing
//             held on +Z: tight 90° and 180° flicks of the stick and a slow
//             360° sweep.
//  * run      forward running: smooth curves and tight 90°, 135° and 180° turns.
//  * recorded-walk, recorded-run
//             the last third of Holden's recorded human steering
//             (`simulation_walk.bin`, `simulation_run.bin`); the first two
//             thirds feed the Manual dataset, so no controller is tested on the
//             steering it was trained from.
//
// Every set marks its turns. A scripted turn is a smoothstep change of the
// stick's heading over 0.2–0.3 s, marked by construction; a recorded set's
// turns are found in its stick (detect_turns). The marks are windows: the
// responsiveness metric (eval/responsiveness.h) takes the stick's apex inside
// the window.

#include <string>
#include <vector>

#include "control/character_sim.h"
#include "control/control_input.h"
#include "control/recorded_control.h"

namespace trajaug {

// One marked turn: the stick's heading changes inside [start, end) (frames).
struct TestTurn {
  int start = 0, end = 0;
  std::string label;  // "star 144 left", "flick 90 right", ...
};

struct TestSet {
  std::string name;
  ControlTrajectory controls;  // path = the nominal path (stick x the simulation's speeds, springs ignored)
  std::vector<TestTurn> turns;

  // Throws Error naming the set and the fault: invalid controls, a turn
  // outside the frames or empty, turns out of order or overlapping.
  void validate() const;
};

// The scripted sets, in this order.
const std::vector<std::string>& scripted_test_set_names();  // walk, strafe, run
// The recorded sets: recorded-walk, recorded-run.
const std::vector<std::string>& recorded_test_set_names();

// A scripted set at `fps` (60 Hz by default, the databases' rate). `speeds`
// gives the nominal path (the character simulation's desired speeds).
// Throws Error for an unknown name, listing the known ones.
TestSet scripted_test_set(const std::string& name, const SimulationOptions& speeds = {}, float fps = 60.0f);

// recorded-walk / recorded-run: the held-out last third of `recording` (a
// simulation_*.bin), its turns from detect_turns.
TestSet recorded_test_set(const std::string& name, const std::string& recording,
                          const RecordedControlOptions& options = {});

// Turns in a stick signal: where the stick's heading (frames with |stick| >=
// 0.2) changes by at least `min_angle_deg` within `window_s`; overlapping
// detections merge into one window. Used for recorded steering, whose turns
// are not known by construction.
std::vector<TestTurn> detect_turns(const ControlTrajectory& controls, double min_angle_deg = 60.0,
                                   double window_s = 0.5);

// CSV `turn,start,end,label` (atomically), beside a test set's controls CSV.
void write_test_turns_csv(const std::string& path, const TestSet& set);

// Reads that CSV for a set of `frames` frames: the header, then one line per
// turn, `turn` counting up from 0, start/end frames with 0 <= start < end <=
// frames, turns in order and not overlapping; the label is the rest of the
// line (it may be empty). A UTF-8 BOM, CRLF/CR line ends and blank lines are
// fine. Throws Error naming FILE:LINE, what was expected and what was found.
std::vector<TestTurn> read_test_turns_csv(const std::string& path, int frames);

// A user test set (`eval --test-set FILE.csv`, `reproduce.test_sets`): a path
// ending in .csv (any case) rather than a set name.
bool is_test_set_file(const std::string& name_or_path);
// The set's name in tables and file names: the file stem for a path, else the
// name itself.
std::string test_set_display_name(const std::string& name_or_path);
// FILE.csv -> FILE.turns.csv (the turns written beside a set's controls).
std::string test_turns_path(const std::string& csv_path);

// A user test set from a controls CSV, played at `fps` (the database's rate):
//  * the controls: the gamepad CSV of augment/recorded_control.h
//    (frame,stick_x,stick_z,gait,facing_x,facing_z; read_control_csv), or the
//    CSV `trajaug controls` writes (controls_csv in augment/control_generator.h;
//    its path columns are ignored), told apart by the header;
//  * the turns: FILE.turns.csv beside it when present (read_test_turns_csv),
//    else detected from the stick (detect_turns);
//  * the path: the nominal path of the stick (nominal_path), from the origin;
//  * the name: the file stem.
// `file_fps` is the rate the file was recorded at when the caller knows it (0:
// unknown, taken to be `fps`); a different rate is an error, since the set
// would play faster or slower than it was steered. Throws Error naming the
// file (and line) for a missing file, a bad header, a bad cell, turns outside
// the frames, a rate mismatch, and every TestSet::validate() fault.
TestSet user_test_set(const std::string& csv_path, const SimulationOptions& speeds, float fps, float file_fps = 0.0f);

// The nominal path of a stick (TestSet::controls.path): per frame the
// simulation's desired velocity (desired_velocity, springs ignored) under the
// facing the control asks for (strafe: its facing; forward: the stick's
// direction, kept while the stick is released), integrated from the origin.
std::vector<Vec3> nominal_path(const ControlTrajectory& controls, const SimulationOptions& speeds);

}  // namespace trajaug
