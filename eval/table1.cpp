#include "eval/table1.h"

#include "eval/claims.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "motion/error.h"
#include "motion/file_io.h"

namespace trajaug {

namespace {

struct Stat {
  int n = 0;
  double mean = 0.0, std = 0.0;
};

Stat stat_of(const std::vector<double>& v) {
  Stat s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= v.size();
  for (double x : v) s.std += (x - s.mean) * (x - s.mean);
  s.std = v.size() > 1 ? std::sqrt(s.std / (v.size() - 1)) : 0.0;  // sample std over seeds
  return s;
}

struct CellStats {
  Stat fs, r, not_completed, travelled, nominal, deviation, p95_deviation, facing_deviation;
  int turns = 0, runs = 0, failed = 0;
  int following = 0, diverged = 0;  // of the runs with a score
  bool flagged() const { return runs > 0 && following < runs; }  // some run failed or did not follow
};

CellStats cell_stats(const std::vector<const Table1Run*>& runs) {
  std::vector<double> fs, r, nc, tr, nom, dev, p95, facing;
  CellStats c;
  for (const Table1Run* run : runs) {
    ++c.runs;
    if (!run->ok) {
      ++c.failed;
      continue;
    }
    fs.push_back(run->score.foot_skating.metres_per_frame_30hz);
    const Responsiveness& resp = run->score.responsiveness;
    if (resp.completed > 0) r.push_back(resp.mean_delay_s);
    nc.push_back(resp.not_completed);
    tr.push_back(run->score.travelled_m);
    const FollowScore& f = run->score.follow;
    nom.push_back(f.nominal_m);
    dev.push_back(f.mean_deviation_m);
    p95.push_back(f.p95_deviation_m);
    if (f.strafe_frames > 0) facing.push_back(f.mean_facing_deviation_deg);
    c.following += f.follows ? 1 : 0;
    c.diverged += f.diverged ? 1 : 0;
    c.turns = resp.turns;
  }
  c.nominal = stat_of(nom);
  c.deviation = stat_of(dev);
  c.p95_deviation = stat_of(p95);
  c.facing_deviation = stat_of(facing);
  c.fs = stat_of(fs);
  c.r = stat_of(r);
  c.not_completed = stat_of(nc);
  c.travelled = stat_of(tr);
  return c;
}

std::string fmt_stat(const Stat& s, int decimals) {
  if (s.n == 0) return "—";
  if (s.n < 2) return fmt::format("{:.{}f}", s.mean, decimals);  // one run (one seed, or motion matching)
  return fmt::format("{:.{}f} ± {:.{}f}", s.mean, decimals, s.std, decimals);
}

// A Table 1 number, marked when a run of the cell did not follow its stick
// (or has no score): "0.0123 ✗ 2/3" says two of the three runs did not follow,
// so the number is not comparable with an unmarked one.
std::string flagged_stat(const CellStats& cs, bool foot_skating) {
  const std::string v = foot_skating ? fmt_stat(cs.fs, 4) : fmt_stat(cs.r, 3);
  if (!cs.flagged()) return v;
  return fmt::format("{} ✗ {}/{}", v, cs.runs - cs.following, cs.runs);
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char ch : s) out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

}  // namespace

std::vector<const Table1Run*> Table1::cell(const std::string& dataset, const std::string& controller,
                                           const std::string& test_set, double budget) const {
  std::vector<const Table1Run*> out;
  for (uint64_t seed : seeds) {
    for (const Table1Run& r : runs) {
      if (r.dataset == dataset && r.controller == controller && r.test_set == test_set && r.seed == seed &&
          r.budget == budget) {
        out.push_back(&r);
      }
    }
  }
  return out;
}

bool Table1::complete() const {
  for (const auto& d : datasets) {
    for (const auto& c : controllers) {
      for (const auto& s : test_sets) {
        const auto runs_of = cell(d, c, s);
        if (runs_of.empty()) return false;
        for (const Table1Run* r : runs_of) {
          if (!r->ok || r->score.responsiveness.completed == 0) return false;
          if (!std::isfinite(r->score.foot_skating.metres_per_frame_30hz) || !std::isfinite(r->score.responsiveness.mean_delay_s)) return false;
        }
      }
    }
  }
  return !datasets.empty() && !controllers.empty() && !test_sets.empty();
}

std::string controller_title(const std::string& c) {
  if (c == "mann") return "Phase-based controller (MANN)";
  if (c == "lmm") return "Learned motion matching";
  if (c == "mm") return "Motion matching";
  return c;
}

namespace {

// The learning curve of one (dataset, controller) at one budget fraction:
// the mean over the test sets of each set's mean over seeds, and the runs
// that follow.
struct CurvePoint {
  Stat fs, r;
  int runs = 0, following = 0;
};

CurvePoint curve_point(const Table1& t, const std::string& d, const std::string& c, double budget) {
  std::vector<double> fs, r;
  CurvePoint p;
  for (const std::string& s : t.test_sets) {
    const CellStats cs = cell_stats(t.cell(d, c, s, budget));
    if (cs.fs.n) fs.push_back(cs.fs.mean);
    if (cs.r.n) r.push_back(cs.r.mean);
    p.runs += cs.runs;
    p.following += cs.following;
  }
  p.fs = stat_of(fs);
  p.r = stat_of(r);
  return p;
}

bool trained(const std::string& controller) { return controller != "mm"; }

}  // namespace

std::string table1_markdown(const Table1& t) {
  const bool several = t.seeds.size() > 1;
  std::ostringstream o;
  o << "# Table 1\n\n";
  o << fmt::format("Config `{}` (hash `{}`), trajaug {}, seeds {}, wall time {:.0f} s.\n\n", t.preset, t.config_hash,
                   t.version, fmt::join(t.seeds, ", "), t.wall_s);
  o << "Foot skating (FS, Eq. 5) in **metres per frame at 30 Hz**; responsiveness (R, Eq. 6) in **seconds**, "
       "the mean over the turns the character completed (turns never completed are listed below). Lower is better.";
  if (several) o << " Cells are mean ± std over the seeds.";
  o << " A number marked ✗ k/n comes from n runs of which k did not follow the stick (travelled more than ±20% off "
       "the character simulation's path length, stayed more than 1 m from its root on average, or diverged; see "
       "\"Following the stick\" below) or had no score: it is kept, but it is not comparable with an unmarked one.";
  o << "\n\n";
  for (const std::string& c : t.controllers) {
    o << "## " << controller_title(c) << "\n\n| Dataset |";
    for (const auto& s : t.test_sets) o << " FS " << s << " |";
    for (const auto& s : t.test_sets) o << " R " << s << " |";
    o << "\n|---|";
    for (size_t k = 0; k < 2 * t.test_sets.size(); ++k) o << "---|";
    o << "\n";
    for (const std::string& d : t.datasets) {
      o << "| " << d << " |";
      for (const auto& s : t.test_sets) o << ' ' << flagged_stat(cell_stats(t.cell(d, c, s)), true) << " |";
      for (const auto& s : t.test_sets) o << ' ' << flagged_stat(cell_stats(t.cell(d, c, s)), false) << " |";
      o << "\n";
    }
    o << "\n";
  }
  // One row per (controller, dataset), one column per test set.
  auto per_cell_table = [&](const std::string& heading, auto cell_text) {
    o << heading << "\n\n| Controller | Dataset |";
    for (const auto& s : t.test_sets) o << ' ' << s << " |";
    o << "\n|---|---|";
    for (size_t k = 0; k < t.test_sets.size(); ++k) o << "---|";
    o << "\n";
    for (const std::string& c : t.controllers) {
      for (const std::string& d : t.datasets) {
        o << "| " << c << " | " << d << " |";
        for (const auto& s : t.test_sets) o << ' ' << cell_text(cell_stats(t.cell(d, c, s))) << " |";
        o << "\n";
      }
    }
  };
  per_cell_table("## Following the stick (runs that follow / runs; then the mean distance from the character "
                 "simulation's root, m, and while strafing the mean angle from its facing, degrees; means over seeds)",
                 [](const CellStats& cs) {
                   if (cs.runs == 0) return std::string("—");
                   std::string text = fmt::format("{}/{}", cs.following, cs.runs);
                   if (cs.deviation.n) text += fmt::format(", {:.2f} m", cs.deviation.mean);
                   if (cs.facing_deviation.n) text += fmt::format(", {:.0f}° facing", cs.facing_deviation.mean);
                   if (cs.diverged) text += fmt::format(", {} diverged", cs.diverged);
                   if (cs.failed) text += fmt::format(", {} no score", cs.failed);
                   return text;
                 });
  per_cell_table("\n## Turns not completed (of the set's marked turns; mean over seeds)", [](const CellStats& cs) {
    return cs.not_completed.n ? fmt::format("{:.3g} / {}", cs.not_completed.mean, cs.turns) : std::string("—");
  });
  per_cell_table("\n## Distance travelled (m, mean over seeds, of the simulation's nominal m): a controller that "
                 "barely moves skates little",
                 [](const CellStats& cs) {
                   return cs.travelled.n ? fmt::format("{:.0f} of {:.0f}", cs.travelled.mean, cs.nominal.mean)
                                         : std::string("—");
                 });
  o << "\n## Datasets\n\n| Dataset | frames | coverage std | coverage std (max-normalised) | FS of the data (m/frame at 30 Hz) |\n"
       "|---|---|---|---|---|\n";
  for (const Table1Dataset& d : t.dataset_info) {
    o << fmt::format("| {} | {} | {:.3f} | {:.3f} | {:.4f} |\n", d.name, d.frames, d.coverage_std,
                     d.coverage_std_max_normalised, d.foot_skating_m_per_frame_30hz);
  }
  if (t.budget_fractions.size() > 1) {
    o << "\n## Learning curves (after each fraction of the training budget: FS m/frame at 30 Hz / R s, the mean over "
         "the test sets of the means over seeds; then the runs that follow)\n\n| Controller | Dataset |";
    for (double b : t.budget_fractions) o << fmt::format(" {:g}% |", b * 100.0);
    o << "\n|---|---|";
    for (size_t k = 0; k < t.budget_fractions.size(); ++k) o << "---|";
    o << "\n";
    for (const std::string& c : t.controllers) {
      if (!trained(c)) continue;
      for (const std::string& d : t.datasets) {
        o << "| " << c << " | " << d << " |";
        for (double b : t.budget_fractions) {
          const CurvePoint p = curve_point(t, d, c, b);
          if (p.runs == 0) {
            o << " — |";
            continue;
          }
          o << fmt::format(" {} / {}, {}/{} |", p.fs.n ? fmt::format("{:.4f}", p.fs.mean) : "—",
                           p.r.n ? fmt::format("{:.3f}", p.r.mean) : "—", p.following, p.runs);
        }
        o << "\n";
      }
    }
  }
  o << "\n## The paper's claims (Table 1, §5), judged over the seeds (eval/claims.h: paired by seed, bootstrap "
       "interval; a claim whose runs did not all follow is not judged)\n\n"
    << claims_markdown(judge_claims(t));
  if (!t.training.empty()) {
    o << "\n## Training (iterations, epochs over the dataset, first → final loss)\n\n"
         "| Dataset | network | seed | budget | iterations | epochs | loss |\n|---|---|---|---|---|---|---|\n";
    std::vector<std::string> kernels;  // distinct, in order of first appearance
    for (const Table1Training& r : t.training) {
      o << fmt::format("| {} | {} | {} | {:g}% | {} | {:.3g} | {:.4g} → {:.4g} |\n", r.dataset, r.network, r.seed,
                       r.budget * 100.0, r.iterations, r.epochs, r.first_loss, r.final_loss);
      const std::string k = r.kernels.empty() ? "not recorded" : r.kernels;
      if (std::find(kernels.begin(), kernels.end(), k) == kernels.end()) kernels.push_back(k);
    }
    o << (kernels.size() == 1 ? "\nTrained on: " + kernels[0] + "\n"
                              : "\nTrained on several machines or kernel settings (training bytes differ between "
                                "them; table1.json names each stage's):\n\n");
    if (kernels.size() > 1) {
      for (const std::string& k : kernels) o << "- " << k << "\n";
    }
  }
  bool failures = false;
  for (const Table1Run& r : t.runs) {
    if (r.ok) continue;
    if (!failures) o << "\n## Runs without a score\n\n";
    failures = true;
    o << fmt::format("- {} / {} / {} / seed {}{}: {}\n", r.dataset, r.controller, r.test_set, r.seed,
                     r.budget == 1.0 ? std::string() : fmt::format(" / {:g}% budget", r.budget * 100.0), r.error);
  }
  if (!t.notes.empty()) {
    o << "\n## Notes\n\n";
    for (const std::string& n : t.notes) o << "- " << n << "\n";
  }
  return o.str();
}

std::string table1_csv(const Table1& t) {
  std::ostringstream o;
  o << "dataset,controller,test_set,seeds,runs_failed,foot_skating_m_per_frame_30hz_mean,foot_skating_std,"
       "responsiveness_s_mean,responsiveness_std,turns,turns_not_completed_mean,runs_following,runs_diverged,"
       "nominal_m,travelled_m_mean,mean_deviation_m_mean,p95_deviation_m_mean,mean_facing_deviation_deg_mean\n";
  for (const std::string& c : t.controllers) {
    for (const std::string& d : t.datasets) {
      for (const std::string& s : t.test_sets) {
        const CellStats cs = cell_stats(t.cell(d, c, s));
        auto num = [](const Stat& st, bool sd) { return st.n ? fmt::format("{}", sd ? st.std : st.mean) : std::string(); };
        o << csv_cell(d) << ',' << c << ',' << s << ',' << cs.runs << ',' << cs.failed << ',' << num(cs.fs, false) << ','
          << num(cs.fs, true) << ',' << num(cs.r, false) << ',' << num(cs.r, true) << ',' << cs.turns << ','
          << num(cs.not_completed, false) << ',' << cs.following << ',' << cs.diverged << ',' << num(cs.nominal, false)
          << ',' << num(cs.travelled, false) << ',' << num(cs.deviation, false) << ',' << num(cs.p95_deviation, false)
          << ',' << num(cs.facing_deviation, false) << '\n';
      }
    }
  }
  return o.str();
}

std::string table1_json(const Table1& t) {
  std::ostringstream o;
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + json_string(v[i]);
    return "[" + s + "]";
  };
  o << "{\n  \"format\": \"trajaug-table1\", \"format_version\": 3,\n";
  o << "  \"preset\": " << json_string(t.preset) << ", \"config_hash\": " << json_string(t.config_hash)
    << ", \"version\": " << json_string(t.version) << ",\n";
  o << "  \"seeds\": [" << fmt::format("{}", fmt::join(t.seeds, ", ")) << "], \"wall_s\": " << json_number(t.wall_s) << ",\n";
  o << "  \"units\": {\"foot_skating\": \"metres per frame at 30 Hz (Eq. 5)\", \"responsiveness\": \"seconds (Eq. 6)\"},\n";
  o << "  \"datasets\": " << list(t.datasets) << ", \"controllers\": " << list(t.controllers)
    << ", \"test_sets\": " << list(t.test_sets) << ",\n  \"dataset_info\": [";
  for (size_t i = 0; i < t.dataset_info.size(); ++i) {
    const Table1Dataset& d = t.dataset_info[i];
    o << (i ? ", " : "") << "{\"name\": " << json_string(d.name) << ", \"frames\": " << d.frames
      << ", \"coverage_std\": " << json_number(d.coverage_std)
      << ", \"coverage_std_max_normalised\": " << json_number(d.coverage_std_max_normalised)
      << ", \"foot_skating_m_per_frame_30hz\": " << json_number(d.foot_skating_m_per_frame_30hz) << "}";
  }
  o << "],\n  \"cells\": [\n";
  bool first = true;
  for (const std::string& c : t.controllers) {
    for (const std::string& d : t.datasets) {
      for (const std::string& s : t.test_sets) {
        const CellStats cs = cell_stats(t.cell(d, c, s));
        o << (first ? "" : ",\n") << "    {\"dataset\": " << json_string(d) << ", \"controller\": " << json_string(c)
          << ", \"test_set\": " << json_string(s) << ", \"runs\": " << cs.runs << ", \"runs_failed\": " << cs.failed
          << ", \"foot_skating\": {\"mean\": " << (cs.fs.n ? json_number(cs.fs.mean) : "null")
          << ", \"std\": " << (cs.fs.n ? json_number(cs.fs.std) : "null") << "}, \"responsiveness\": {\"mean\": "
          << (cs.r.n ? json_number(cs.r.mean) : "null") << ", \"std\": " << (cs.r.n ? json_number(cs.r.std) : "null")
          << "}, \"turns\": " << cs.turns << ", \"turns_not_completed_mean\": "
          << (cs.not_completed.n ? json_number(cs.not_completed.mean) : "null") << ", \"runs_following\": " << cs.following
          << ", \"runs_diverged\": " << cs.diverged << ", \"comparable\": " << (cs.flagged() ? "false" : "true")
          << ", \"nominal_m\": " << (cs.nominal.n ? json_number(cs.nominal.mean) : "null")
          << ", \"travelled_m_mean\": " << (cs.travelled.n ? json_number(cs.travelled.mean) : "null")
          << ", \"mean_deviation_m_mean\": " << (cs.deviation.n ? json_number(cs.deviation.mean) : "null")
          << ", \"p95_deviation_m_mean\": " << (cs.p95_deviation.n ? json_number(cs.p95_deviation.mean) : "null")
          << ", \"mean_facing_deviation_deg_mean\": "
          << (cs.facing_deviation.n ? json_number(cs.facing_deviation.mean) : "null") << "}";
        first = false;
      }
    }
  }
  o << "\n  ],\n  \"runs\": [\n";
  for (size_t i = 0; i < t.runs.size(); ++i) {
    const Table1Run& r = t.runs[i];
    o << (i ? ",\n" : "") << "    {\"dataset\": " << json_string(r.dataset) << ", \"controller\": " << json_string(r.controller)
      << ", \"seed\": " << r.seed << ", \"budget\": " << json_number(r.budget) << ", \"ok\": " << (r.ok ? "true" : "false");
    if (r.ok) {
      o << ", \"score\": " << score_json(r.score);
    } else {
      o << ", \"test_set\": " << json_string(r.test_set) << ", \"error\": " << json_string(r.error);
    }
    o << "}";
  }
  o << "\n  ],\n  \"budget_fractions\": [";
  for (size_t i = 0; i < t.budget_fractions.size(); ++i) o << (i ? ", " : "") << json_number(t.budget_fractions[i]);
  o << "],\n  \"curves\": [";
  first = true;
  for (const std::string& c : t.controllers) {
    if (!trained(c)) continue;
    for (const std::string& d : t.datasets) {
      for (double b : t.budget_fractions) {
        for (const std::string& s : t.test_sets) {
          const CellStats cs = cell_stats(t.cell(d, c, s, b));
          o << (first ? "\n" : ",\n") << "    {\"dataset\": " << json_string(d) << ", \"controller\": " << json_string(c)
            << ", \"test_set\": " << json_string(s) << ", \"budget\": " << json_number(b) << ", \"runs\": " << cs.runs
            << ", \"runs_following\": " << cs.following << ", \"foot_skating\": {\"mean\": "
            << (cs.fs.n ? json_number(cs.fs.mean) : "null") << ", \"std\": " << (cs.fs.n ? json_number(cs.fs.std) : "null")
            << "}, \"responsiveness\": {\"mean\": " << (cs.r.n ? json_number(cs.r.mean) : "null")
            << ", \"std\": " << (cs.r.n ? json_number(cs.r.std) : "null") << "}}";
          first = false;
        }
      }
    }
  }
  o << (first ? "" : "\n  ") << "],\n  \"training\": [";
  for (size_t i = 0; i < t.training.size(); ++i) {
    const Table1Training& r = t.training[i];
    o << (i ? ",\n" : "\n") << "    {\"dataset\": " << json_string(r.dataset) << ", \"network\": " << json_string(r.network)
      << ", \"seed\": " << r.seed << ", \"budget\": " << json_number(r.budget) << ", \"iterations\": " << r.iterations
      << ", \"epochs\": " << json_number(r.epochs) << ", \"first_loss\": " << json_number(r.first_loss)
      << ", \"final_loss\": " << json_number(r.final_loss)
      << ", \"kernels\": " << (r.kernels.empty() ? std::string("null") : json_string(r.kernels)) << "}";
  }
 o << (t.training.empty() ? "" : "\n  ") << "],\n  \"claims\": " << claims_json(judge_claims(t)) << ",\n  \"notes\": " << list(t.notes) << "\n}\n";
  return o.str();
}

void write_table1(const std::string& dir, const Table1& t) {
  const std::string md = table1_markdown(t), csv = table1_csv(t), json = table1_json(t);
  write_file_atomic(dir + "/table1.md", md);
  write_file_atomic(dir + "/table1.csv", csv);
  write_file_atomic(dir + "/table1.json", json);
}

}  // namespace trajaug
