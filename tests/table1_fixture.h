#pragma once
// A scored Table 1 run for table and claim tests: the test set, seed, foot
// skating and responsiveness given; 4 turns, `completed` of them completed;
// the run follows the stick.

#include <string>

#include "eval/table1.h"

namespace trajaug::test_fixture {

inline Table1Run scored_run(const std::string& dataset, const std::string& controller, const std::string& test_set,
                            uint64_t seed, double fs, double r, int completed) {
  Table1Run run;
  run.dataset = dataset;
  run.controller = controller;
  run.test_set = test_set;
  run.seed = seed;
  run.ok = true;
  run.score.test_set = test_set;
  run.score.foot_skating.metres_per_frame_30hz = fs;
  run.score.responsiveness.mean_delay_s = r;
  run.score.responsiveness.turns = 4;
  run.score.responsiveness.completed = completed;
  run.score.responsiveness.not_completed = 4 - completed;
  run.score.follow.follows = true;
  return run;
}

}  // namespace trajaug::test_fixture
