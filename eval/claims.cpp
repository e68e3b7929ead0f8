#include "eval/claims.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "motion/random.h"

namespace trajaug {

namespace {

constexpr int kResamples = 10000;
constexpr uint64_t kBootstrapSeed = 20230613;

Claim lower(std::string id, std::string text, std::string controller, std::string metric, std::string test_set,
            std::string a, std::string b, double pa, double pb) {
  return Claim{std::move(id), std::move(text), std::move(controller), std::move(metric), std::move(test_set),
               std::move(a), std::move(b), false, pa, pb};
}

// Per seed, the value of (dataset, controller, test set, metric) at the full
// budget, and whether that run followed the stick; absent when not scored.
struct SeedValue {
  double value = 0.0;
  bool follows = false;
};

std::map<uint64_t, SeedValue> values_of(const Table1& t, const std::string& dataset, const std::string& controller,
                                        const std::string& test_set, const std::string& metric) {
  std::map<uint64_t, SeedValue> out;
  for (const Table1Run* r : t.cell(dataset, controller, test_set)) {
    if (!r->ok) continue;
    const double v = metric == "fs" ? r->score.foot_skating.metres_per_frame_30hz : r->score.responsiveness.mean_delay_s;
    if (metric == "r" && r->score.responsiveness.completed == 0) continue;
    if (!std::isfinite(v)) continue;
    out[r->seed] = {v, r->score.follow.follows};
  }
  return out;
}

bool has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

double mean_of(const std::vector<double>& v, const std::vector<int>& pick) {
  double s = 0.0;
  for (int i : pick) s += v[static_cast<size_t>(i)];
  return s / static_cast<double>(pick.size());
}

// The statistic on all seeds and its 95% percentile interval over bootstrap
// resamples of the seed indices [0, n).
void bootstrap(int n, const std::function<double(const std::vector<int>&)>& stat, double& value, double& lo, double& hi) {
  std::vector<int> all(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
  value = stat(all);
  Random rng(kBootstrapSeed);
  std::vector<double> draws;
  draws.reserve(kResamples);
  std::vector<int> pick(static_cast<size_t>(n));
  for (int k = 0; k < kResamples; ++k) {
    for (int& p : pick) p = rng.index(n);
    const double d = stat(pick);
    if (std::isfinite(d)) draws.push_back(d);
  }
  std::sort(draws.begin(), draws.end());
  if (draws.empty()) {
    lo = hi = value;
    return;
  }
  auto at = [&](double q) { return draws[std::min(draws.size() - 1, static_cast<size_t>(q * (draws.size() - 1) + 0.5))]; };
  lo = at(0.025);
  hi = at(0.975);
}

ClaimVerdict judge_coverage(const Table1& t, const Claim& c) {
  ClaimVerdict v;
  v.claim = c;
  std::map<std::string, double> std_of;
  for (const Table1Dataset& d : t.dataset_info) std_of[d.name] = d.coverage_std;
  if (!std_of.count("Original") || !std_of.count("Manual") || !std_of.count("TrajAug")) {
    v.verdict = "not measured";
    return v;
  }
  const double o = std_of["Original"], m = std_of["Manual"], a = std_of["TrajAug"];
  v.mean_a = a;
  v.mean_b = o;
  v.effect = o > 0.0 ? a / o - 1.0 : 0.0;
  v.ci_low = v.ci_high = v.effect;
  v.verdict = o > m && m > a ? "reproduced" : "not reproduced";
  v.note = fmt::format("coverage std {:.3f} / {:.3f} / {:.3f} (Original / Manual / TrajAug); no training seed", o, m, a);
  return v;
}

}  // namespace

const std::vector<Claim>& paper_claims() {
  static const std::vector<Claim> claims = [] {
    std::vector<Claim> c;
    c.push_back({"coverage-order", "coverage std: Original > Manual > TrajAug (§5.1)", "", "coverage", "", "TrajAug",
                 "Original", false, 0.154, 0.171});
    Claim similar = lower("mann-fs-walk-trajaug-original", "MANN walk FS: TrajAug similar to Original", "mann", "fs",
                          "walk", "TrajAug", "Original", 0.0113, 0.0109);
    similar.similar = true;
    c.push_back(similar);
    c.push_back(lower("mann-fs-strafe-trajaug-original", "MANN strafe FS: TrajAug lower than Original (more than half)",
                      "mann", "fs", "strafe", "TrajAug", "Original", 0.008, 0.019));
    c.push_back(lower("mann-fs-strafe-trajaug-manual", "MANN strafe FS: TrajAug lower than Manual", "mann", "fs",
                      "strafe", "TrajAug", "Manual", 0.008, 0.012));
    c.push_back(lower("mann-r-walk-trajaug-original", "MANN walk R: TrajAug lower than Original", "mann", "r", "walk",
                      "TrajAug", "Original", 0.424, 0.530));
    c.push_back(lower("mann-r-walk-manual-trajaug", "MANN walk R: Manual slightly lower than TrajAug", "mann", "r",
                      "walk", "Manual", "TrajAug", 0.406, 0.424));
    c.push_back(lower("mann-r-strafe-trajaug-original", "MANN strafe R: TrajAug lower than Original", "mann", "r",
                      "strafe", "TrajAug", "Original", 0.252, 0.346));
    c.push_back(lower("mann-r-strafe-trajaug-manual", "MANN strafe R: TrajAug lower than Manual", "mann", "r", "strafe",
                      "TrajAug", "Manual", 0.252, 0.274));
    const struct {
      const char* metric;
      const char* set;
      double o, m, a;
    } lmm[] = {{"fs", "walk", 0.0051, 0.0043, 0.0039},
               {"fs", "strafe", 0.0076, 0.0055, 0.0049},
               {"r", "walk", 1.121, 1.091, 0.988},
               {"r", "strafe", 1.009, 0.909, 0.881}};
    for (const auto& l : lmm) {
      const std::string m = l.metric, s = l.set, name = m == "fs" ? "FS" : "R";
      c.push_back(lower("lmm-" + m + "-" + s + "-trajaug-original", "LMM " + s + " " + name + ": TrajAug lower than Original",
                        "lmm", m, s, "TrajAug", "Original", l.a, l.o));
      c.push_back(lower("lmm-" + m + "-" + s + "-trajaug-manual", "LMM " + s + " " + name + ": TrajAug lower than Manual",
                        "lmm", m, s, "TrajAug", "Manual", l.a, l.m));
    }
    return c;
  }();
  return claims;
}

std::vector<ClaimVerdict> judge_claims(const Table1& t, double band) {
  std::vector<ClaimVerdict> out;
  for (const Claim& c : paper_claims()) {
    if (c.metric == "coverage") {
      out.push_back(judge_coverage(t, c));
      continue;
    }
    ClaimVerdict v;
    v.claim = c;
    if (!has(t.controllers, c.controller) || !has(t.test_sets, c.test_set) || !has(t.datasets, c.a) ||
        !has(t.datasets, c.b)) {
      v.verdict = "not measured";
      out.push_back(v);
      continue;
    }
    const auto va = values_of(t, c.a, c.controller, c.test_set, c.metric);
    const auto vb = values_of(t, c.b, c.controller, c.test_set, c.metric);
    std::vector<double> xa, xb;
    int not_following = 0;
    for (const auto& [seed, a] : va) {
      const auto b = vb.find(seed);
      if (b == vb.end()) continue;
      xa.push_back(a.value);
      xb.push_back(b->second.value);
      not_following += (a.follows ? 0 : 1) + (b->second.follows ? 0 : 1);
    }
    v.seeds = static_cast<int>(xa.size());
    if (v.seeds == 0) {
      v.verdict = "not measured";
      v.note = "no seed with a score on both";
      out.push_back(v);
      continue;
    }
    std::vector<int> all(xa.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    v.mean_a = mean_of(xa, all);
    v.mean_b = mean_of(xb, all);
    bootstrap(
        v.seeds, [&](const std::vector<int>& pick) { return mean_of(xa, pick) / mean_of(xb, pick) - 1.0; }, v.effect,
        v.ci_low, v.ci_high);
    if (not_following > 0) {
      v.verdict = "not comparable";
      v.note = fmt::format("{} of the {} runs did not follow the stick", not_following, 2 * v.seeds);
    } else if (v.seeds < 2) {
      v.verdict = "inconclusive";
      v.note = "one seed: no interval";
    } else if (c.similar) {
      v.verdict = v.ci_low >= -band && v.ci_high <= band ? "reproduced"
                  : v.ci_high < -band || v.ci_low > band ? "not reproduced"
                                                         : "inconclusive";
    } else {
      v.verdict = v.ci_high < 0.0 ? "reproduced" : v.ci_low > 0.0 ? "not reproduced" : "inconclusive";
    }
    out.push_back(v);
  }
  return out;
}

std::string claims_markdown(const std::vector<ClaimVerdict>& verdicts) {
  std::ostringstream o;
  o << "| claim | paper (A vs B) | here (A vs B, mean over seeds) | effect A/B − 1 [95% CI over seeds] | seeds | "
       "verdict |\n|---|---|---|---|---|---|\n";
  for (const ClaimVerdict& v : verdicts) {
    const Claim& c = v.claim;
    const bool fs = c.metric == "fs";
    auto num = [&](double x) { return fmt::format(fs ? "{:.4f}" : "{:.3f}", x); };
    const std::string paper = c.paper_b > 0.0 ? fmt::format("{} vs {} ({:+.0f}%)", num(c.paper_a), num(c.paper_b),
                                                            100.0 * (c.paper_a / c.paper_b - 1.0))
                                              : "—";
    const bool measured = v.verdict != "not measured";
    const std::string here = measured ? fmt::format("{} vs {}", num(v.mean_a), num(v.mean_b)) : "—";
    const std::string effect =
        measured ? fmt::format("{:+.0f}% [{:+.0f}%, {:+.0f}%]", 100.0 * v.effect, 100.0 * v.ci_low, 100.0 * v.ci_high)
                 : "—";
    o << "| " << c.text << " | " << paper << " | " << here << " | " << effect << " | " << v.seeds << " | **"
      << v.verdict << "**" << (v.note.empty() ? "" : " (" + v.note + ")") << " |\n";
  }
  return o.str();
}

std::string claims_json(const std::vector<ClaimVerdict>& verdicts) {
  std::ostringstream o;
  o << "[";
  for (size_t i = 0; i < verdicts.size(); ++i) {
    const ClaimVerdict& v = verdicts[i];
    auto num = [](double x) { return json_number(x); };
    auto str = [](const std::string& t) { return json_string(t); };
    o << (i ? ",\n    " : "\n    ") << "{\"id\": " << str(v.claim.id) << ", \"text\": " << str(v.claim.text)
      << ", \"verdict\": " << str(v.verdict) << ", \"seeds\": " << v.seeds << ", \"mean_a\": " << num(v.mean_a)
      << ", \"mean_b\": " << num(v.mean_b) << ", \"effect\": " << num(v.effect) << ", \"ci_low\": " << num(v.ci_low)
      << ", \"ci_high\": " << num(v.ci_high) << ", \"paper_a\": " << num(v.claim.paper_a)
      << ", \"paper_b\": " << num(v.claim.paper_b) << ", \"note\": " << str(v.note) << "}";
  }
  o << (verdicts.empty() ? "]" : "\n  ]");
  return o.str();
}

}  // namespace trajaug
