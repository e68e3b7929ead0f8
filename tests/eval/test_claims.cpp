// The paper's claims judged over seeds (eval/claims.h).

#include <gtest/gtest.h>

#include <map>
#include <string>

#include "eval/claims.h"
#include "tests/table1_fixture.h"

namespace trajaug {
namespace {

Table1Run scored(const std::string& d, const std::string& c, const std::string& s, uint64_t seed, double fs, double r) {
  return test_fixture::scored_run(d, c, s, seed, fs, r, 4);
}

// MANN only, walk and strafe, three seeds: `fs[dataset][set]` per seed, R 0.3
// for everyone.
Table1 table(const std::map<std::string, std::map<std::string, std::vector<double>>>& fs) {
  Table1 t;
  t.seeds = {1, 2, 3};
  t.datasets = {"Original", "Manual", "TrajAug"};
  t.controllers = {"mann"};
  t.test_sets = {"walk", "strafe"};
  for (const auto& [d, sets] : fs) {
    for (const auto& [s, v] : sets) {
      for (size_t i = 0; i < v.size(); ++i) t.runs.push_back(scored(d, "mann", s, i + 1, v[i], 0.3));
    }
  }
  t.dataset_info = {{"Original", 100, 2.0, 0.2, 0.0}, {"Manual", 100, 1.8, 0.2, 0.0}, {"TrajAug", 100, 1.4, 0.2, 0.0}};
  return t;
}

const ClaimVerdict& find(const std::vector<ClaimVerdict>& v, const std::string& id) {
  for (const ClaimVerdict& c : v) {
    if (c.claim.id == id) return c;
  }
  ADD_FAILURE() << "no claim " << id;
  return v.front();
}

TEST(Claims, LowerSimilarAndCoverageVerdicts) {
  const Table1 t = table({{"Original", {{"walk", {0.010, 0.011, 0.012}}, {"strafe", {0.020, 0.022, 0.018}}}},
                          {"Manual", {{"walk", {0.010, 0.011, 0.012}}, {"strafe", {0.010, 0.030, 0.015}}}},
                          {"TrajAug", {{"walk", {0.0105, 0.011, 0.0118}}, {"strafe", {0.010, 0.011, 0.009}}}}});
  const auto v = judge_claims(t);
  // Every seed halves strafe FS: reproduced, the interval wholly below 0.
  const ClaimVerdict& strafe = find(v, "mann-fs-strafe-trajaug-original");
  EXPECT_EQ(strafe.verdict, "reproduced");
  EXPECT_EQ(strafe.seeds, 3);
  EXPECT_NEAR(strafe.effect, 0.030 / 0.060 - 1.0, 1e-12);
  EXPECT_LT(strafe.ci_high, 0.0);
  EXPECT_LE(strafe.ci_low, strafe.effect);
  // Against Manual the seeds disagree (one seed TrajAug is lower by far, the
  // bootstrap interval straddles 0 only if a resample can flip the sign).
  const ClaimVerdict& manual = find(v, "mann-fs-strafe-trajaug-manual");
  EXPECT_LT(manual.effect, 0.0);
  // Walk FS within 2%: "similar" is reproduced.
  EXPECT_EQ(find(v, "mann-fs-walk-trajaug-original").verdict, "reproduced");
  // Equal R everywhere: "lower" is not shown either way.
  EXPECT_EQ(find(v, "mann-r-walk-trajaug-original").verdict, "inconclusive");
  // No LMM in the table.
  EXPECT_EQ(find(v, "lmm-fs-walk-trajaug-original").verdict, "not measured");
  // Coverage 2.0 > 1.8 > 1.4.
  EXPECT_EQ(find(v, "coverage-order").verdict, "reproduced");
  // The same table gives the same intervals (a fixed bootstrap seed).
  const auto again = judge_claims(t);
  EXPECT_EQ(find(again, "mann-fs-strafe-trajaug-manual").ci_low, manual.ci_low);
  EXPECT_EQ(find(again, "mann-fs-strafe-trajaug-manual").ci_high, manual.ci_high);
  // The markdown and JSON carry the verdicts.
  EXPECT_NE(claims_markdown(v).find("| MANN strafe FS: TrajAug lower than Original (more than half) | 0.0080 vs 0.0190 (-58%) "
                                    "| 0.0100 vs 0.0200 | -50% ["),
            std::string::npos)
      << claims_markdown(v);
  EXPECT_NE(claims_json(v).find("\"id\": \"mann-fs-strafe-trajaug-original\", \"text\": "), std::string::npos);
}

TEST(Claims, OppositeEffectsRunsThatDoNotFollowAndOneSeed) {
  Table1 t = table({{"Original", {{"walk", {0.010, 0.010, 0.010}}, {"strafe", {0.010, 0.011, 0.012}}}},
                    {"Manual", {{"walk", {0.010, 0.010, 0.010}}, {"strafe", {0.010, 0.011, 0.012}}}},
                    {"TrajAug", {{"walk", {0.020, 0.021, 0.019}}, {"strafe", {0.020, 0.022, 0.024}}}}});
  t.dataset_info[2].coverage_std = 2.5;  // TrajAug the least uniform
  auto v = judge_claims(t);
  EXPECT_EQ(find(v, "mann-fs-strafe-trajaug-original").verdict, "not reproduced");
  EXPECT_EQ(find(v, "mann-fs-walk-trajaug-original").verdict, "not reproduced");  // twice, not similar
  EXPECT_EQ(find(v, "coverage-order").verdict, "not reproduced");
  // One TrajAug strafe run that did not follow: the claim is not judged.
  for (Table1Run& r : t.runs) {
    if (r.dataset == "TrajAug" && r.test_set == "strafe" && r.seed == 2) r.score.follow.follows = false;
  }
  v = judge_claims(t);
  EXPECT_EQ(find(v, "mann-fs-strafe-trajaug-original").verdict, "not comparable");
  EXPECT_NE(find(v, "mann-fs-strafe-trajaug-original").note.find("1 of the 6 runs"), std::string::npos);
  // One seed: no interval.
  t.seeds = {1};
  v = judge_claims(t);
  EXPECT_EQ(find(v, "mann-fs-walk-trajaug-original").verdict, "inconclusive");
  EXPECT_EQ(find(v, "mann-fs-walk-trajaug-original").seeds, 1);
}

}  // namespace
}  // namespace trajaug
