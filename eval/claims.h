#pragma once
// The paper's claims (its Table 1 and §5), judged on one reproduction
// (a Table1: one source, its seeds). Each claim compares two training
// datasets on one controller, metric and test set ("TrajAug lowers MANN
// strafe foot skating against Original"), or orders the datasets' coverage.
//
// A comparison is paired by training seed: the effect is the relative change
// mean(A) / mean(B) - 1 over the seeds both have, and its 95% confidence
// interval comes from a bootstrap over seeds (resampling the seeds with
// replacement, 10 000 times, a fixed seed: the same table gives the same
// interval). The verdict:
//   "lower" claims:   reproduced when the interval lies below 0, not
//                     reproduced when it lies above 0, else inconclusive;
//   "similar" claims: reproduced when the interval lies inside ±`similar_band`
//                     (15%), not reproduced when it lies wholly outside it,
//                     else inconclusive.
// A claim whose runs did not all follow the stick (eval/follow.h), or that has
// fewer than 2 seeds with scores, is "not comparable" / inconclusive: its
// numbers are kept, but it is not judged. With 3 seeds a bootstrap interval is
// coarse (10 distinct resamples); it says whether the seeds agree, not more.
// Coverage has no training seed: its claim holds or not.

#include <string>
#include <vector>

#include "eval/table1.h"

namespace trajaug {

struct Claim {
  std::string id;           // e.g. "mann-fs-strafe-trajaug-original"
  std::string text;         // the paper's wording, short
  std::string controller;   // mann, lmm; empty: coverage
  std::string metric;       // fs, r, coverage
  std::string test_set;     // walk, strafe
  std::string a, b;         // datasets: the claim is about A against B
  bool similar = false;     // "A is similar to B" instead of "A is lower than B"
  double paper_a = 0.0, paper_b = 0.0;  // the paper's Table 1 numbers (0: none)
};

// The claims of the paper, in its order.
const std::vector<Claim>& paper_claims();

struct ClaimVerdict {
  Claim claim;
  std::string verdict;      // reproduced, not reproduced, inconclusive, not comparable, not measured
  int seeds = 0;            // paired seeds used
  double mean_a = 0.0, mean_b = 0.0;
  double effect = 0.0;      // mean_a / mean_b - 1
  double ci_low = 0.0, ci_high = 0.0;  // 95% bootstrap interval of `effect`
  std::string note;         // why a claim was not judged
};

// Judges every claim on `t` (claims whose controller, test set or datasets
// the table lacks are "not measured").
std::vector<ClaimVerdict> judge_claims(const Table1& t, double similar_band = 0.15);

// The markdown table of the verdicts (one row per claim).
std::string claims_markdown(const std::vector<ClaimVerdict>& verdicts);
// A JSON array of the verdicts.
std::string claims_json(const std::vector<ClaimVerdict>& verdicts);

}  // namespace trajaug
