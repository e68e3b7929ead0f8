#include "augment/coverage_target.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <iterator>

#include <fmt/format.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"
#include "motion/yaml_config.h"

namespace trajaug {

namespace {

constexpr const char* kGaitNames[kNumGaitSpeeds] = {"idle", "walk", "run"};

}  // namespace

CoverageTargetOptions CoverageTargetOptions::from_yaml(const YamlMap& m, CoverageTargetOptions d) {
  m.expect_keys({"direction_bins", "gait_shares", "horizon_s", "min_displacement_m"});
  d.direction_bins = m.integer("direction_bins", d.direction_bins, 1, 360);
  if (m.has("gait_shares")) {
    const YamlMap g = m.map("gait_shares");
    g.expect_keys({"idle", "walk", "run"});
    for (int k = 0; k < kNumGaitSpeeds; ++k) d.gait_shares[k] = g.number(kGaitNames[k], d.gait_shares[k], 0.0, 1e6);
  }
  d.horizon_s = m.number("horizon_s", d.horizon_s, 1e-3, 60.0);
  d.min_displacement_m = m.number("min_displacement_m", d.min_displacement_m, 0.0, 100.0);
  try {
    d.validate();
  } catch (const Error& e) {
    fail("{}: {}", m.source(), e.what());
  }
  return d;
}

void CoverageTargetOptions::validate() const {
  if (direction_bins < 1 || direction_bins > 360) {
    fail("augment target: direction_bins: expected 1 .. 360, found {}", direction_bins);
  }
  double sum = 0.0;
  for (int k = 0; k < kNumGaitSpeeds; ++k) {
    if (!std::isfinite(gait_shares[k]) || gait_shares[k] < 0.0) {
      fail("augment target: gait_shares.{}: expected a share >= 0, found {}", kGaitNames[k], gait_shares[k]);
    }
    sum += gait_shares[k];
  }
  if (!(sum > 0.0)) fail("augment target: gait_shares are all zero; give at least one gait a positive share");
  if (!(horizon_s > 0.0) || !std::isfinite(horizon_s)) fail("augment target: horizon_s: expected > 0, found {}", horizon_s);
  if (!(min_displacement_m >= 0.0) || !std::isfinite(min_displacement_m)) {
    fail("augment target: min_displacement_m: expected >= 0, found {}", min_displacement_m);
  }
}

double GaitDirectionHistogram::total() const {
  double t = 0.0;
  for (double c : counts) t += c;
  return t;
}

double GaitDirectionHistogram::gait_total(int gait) const {
  if (gait == 0) return counts.empty() ? 0.0 : counts[0];
  double t = 0.0;
  for (int s = 0; s < bins; ++s) t += counts[static_cast<size_t>(cell(gait, s, bins))];
  return t;
}

double GaitDirectionHistogram::sector_centre_rad(int sector, int bins) { return kTwoPi * sector / bins; }

GaitDirectionHistogram empty_gait_directions(const CoverageTargetOptions& o) {
  GaitDirectionHistogram h;
  h.bins = o.direction_bins;
  h.counts.assign(static_cast<size_t>(h.num_cells()), 0.0);
  return h;
}

GaitDirectionHistogram measure_gait_directions(const MotionDatabase& db, const CoverageTargetOptions& o) {
  GaitDirectionHistogram h = empty_gait_directions(o);
  add_gait_directions(db, o, h);
  if (!(h.total() > 0.0)) {
    fail("augment target: no frame of the {} ranges has {} s of future inside its range", db.ranges.size(), o.horizon_s);
  }
  return h;
}

void add_gait_directions(const MotionDatabase& db, const CoverageTargetOptions& o, GaitDirectionHistogram& h) {
  for (const ClipRange& r : db.ranges) add_gait_directions(db, r, o, h);
}

void add_gait_directions(const MotionDatabase& db, const ClipRange& r, const CoverageTargetOptions& o,
                         GaitDirectionHistogram& h) {
  o.validate();
  if (h.bins != o.direction_bins || static_cast<int>(h.counts.size()) != h.num_cells()) {
    fail("augment target: a histogram of {} sectors, the target has {}", h.bins, o.direction_bins);
  }
  const long horizon = std::lround(o.horizon_s * db.fps);
  if (horizon < 1) fail("augment target: a horizon of {} s at {} Hz is under one frame", o.horizon_s, db.fps);
  const double width = kTwoPi / h.bins;
  {
    for (int f = r.start; f + horizon < r.stop; ++f) {
      const Vec3 p0 = db.bone_positions[db.index(f, 0)];
      Vec3 fwd = db.bone_rotations[db.index(f, 0)] * Vec3::UnitZ();
      fwd.y() = 0.0f;
      const Vec3 d = db.bone_positions[db.index(f + static_cast<int>(horizon), 0)] - p0;
      const int gait = static_cast<int>(db.gait_speed[f]);
      if (gait == 0 || fwd.norm() < 1e-6f || Vec3(d.x(), 0.0f, d.z()).norm() < o.min_displacement_m) {
        h.counts[0] += 1.0;
        continue;
      }
      fwd.normalize();
      const Vec3 left(fwd.z(), 0.0f, -fwd.x());
      const double angle = std::atan2(static_cast<double>(d.dot(left)), static_cast<double>(d.dot(fwd)));
      int sector = static_cast<int>(std::floor(angle / width + 0.5));
      sector = ((sector % h.bins) + h.bins) % h.bins;
      h.counts[static_cast<size_t>(GaitDirectionHistogram::cell(gait, sector, h.bins))] += 1.0;
    }
  }
}

CoveragePlan plan_coverage(const GaitDirectionHistogram& source, double synthesized_frames, bool include_source,
                           const CoverageTargetOptions& o) {
  o.validate();
  if (!(synthesized_frames > 0.0) || !std::isfinite(synthesized_frames)) {
    fail("augment target: {} frames to synthesize; expected a positive number", synthesized_frames);
  }
  if (source.bins != o.direction_bins || static_cast<int>(source.counts.size()) != source.num_cells()) {
    fail("augment target: the source histogram has {} sectors, the target {}", source.bins, o.direction_bins);
  }
  CoveragePlan plan;
  plan.source = source;
  if (!include_source) std::fill(plan.source.counts.begin(), plan.source.counts.end(), 0.0);
  const int n = source.num_cells();
  double share_sum = 0.0;
  for (double s : o.gait_shares) share_sum += s;
  std::vector<double> t(static_cast<size_t>(n));  // target shares, sum 1
  t[0] = o.gait_shares[0] / share_sum;
  for (int g = 1; g < kNumGaitSpeeds; ++g) {
    for (int s = 0; s < o.direction_bins; ++s) {
      t[static_cast<size_t>(GaitDirectionHistogram::cell(g, s, o.direction_bins))] =
          o.gait_shares[g] / share_sum / o.direction_bins;
    }
  }
  const std::vector<double>& h = plan.source.counts;
  auto filled = [&](double lambda) {
    double sum = 0.0;
    for (int c = 0; c < n; ++c) sum += std::max(0.0, lambda * t[static_cast<size_t>(c)] - h[static_cast<size_t>(c)]);
    return sum;
  };
  // filled() grows from 0 without bound in lambda (some share is positive):
  // bracket, then bisect to double precision.
  double lo = 0.0, hi = 1.0;
  while (filled(hi) < synthesized_frames) hi *= 2.0;
  for (int it = 0; it < 200 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (filled(mid) < synthesized_frames ? lo : hi) = mid;
  }
  plan.synthesized.resize(static_cast<size_t>(n));
  plan.window_weights.resize(static_cast<size_t>(n));
  double sum = 0.0;
  for (int c = 0; c < n; ++c) {
    plan.synthesized[static_cast<size_t>(c)] = std::max(0.0, hi * t[static_cast<size_t>(c)] - h[static_cast<size_t>(c)]);
    sum += plan.synthesized[static_cast<size_t>(c)];
  }
  for (int c = 0; c < n; ++c) {
    plan.synthesized[static_cast<size_t>(c)] *= synthesized_frames / sum;
    plan.window_weights[static_cast<size_t>(c)] = plan.synthesized[static_cast<size_t>(c)] / synthesized_frames;
  }
  plan.target.bins = o.direction_bins;
  plan.target.counts.resize(static_cast<size_t>(n));
  const double out_frames = synthesized_frames + (include_source ? source.total() : 0.0);
  for (int c = 0; c < n; ++c) plan.target.counts[static_cast<size_t>(c)] = t[static_cast<size_t>(c)] * out_frames;
  return plan;
}

namespace {

// Euclidean projection onto the probability simplex over the entries `free`
// marks (the others are zero).
void project_to_simplex(std::vector<double>& w, const std::vector<char>& free) {
  std::vector<double> v;
  for (size_t i = 0; i < w.size(); ++i) {
    if (free[i]) v.push_back(w[i]);
  }
  std::sort(v.begin(), v.end(), std::greater<double>());
  double cum = 0.0, theta = 0.0;
  for (size_t k = 0; k < v.size(); ++k) {
    cum += v[k];
    const double t = (cum - 1.0) / static_cast<double>(k + 1);
    if (v[k] - t > 0.0) theta = t;
  }
  for (size_t i = 0; i < w.size(); ++i) w[i] = free[i] ? std::max(0.0, w[i] - theta) : 0.0;
}

}  // namespace

std::vector<double> plan_requests(const std::vector<double>& have, const std::vector<std::vector<double>>& produced,
                                  double frames, const std::vector<double>& target) {
  const size_t n = have.size();
  if (produced.size() != n || target.size() != n) {
    fail("augment target: {} cells held, {} explored, {} targeted", n, produced.size(), target.size());
  }
  // p[r][c]: the share of a request r's frames that land in c.
  std::vector<std::vector<double>> p(n, std::vector<double>(n, 0.0));
  std::vector<char> free(n, 0);
  size_t explored = 0;
  double norm2 = 0.0;
  for (size_t r = 0; r < n; ++r) {
    if (produced[r].size() != n) fail("augment target: request {} has {} cells, expected {}", r, produced[r].size(), n);
    double sum = 0.0;
    for (double x : produced[r]) sum += x;
    if (!(sum > 0.0)) continue;
    free[r] = 1;
    ++explored;
    for (size_t c = 0; c < n; ++c) {
      p[r][c] = produced[r][c] / sum;
      norm2 += p[r][c] * p[r][c];
    }
  }
  if (explored == 0 || !(frames > 0.0)) return {};
  // Gradient of the objective in w: 2 frames P (have + frames P^T w - target);
  // its Lipschitz constant is at most 2 frames^2 |P|_F^2.
  std::vector<double> w(n, 0.0);
  for (size_t r = 0; r < n; ++r) w[r] = free[r] ? 1.0 / explored : 0.0;
  const double step = 1.0 / (2.0 * frames * frames * norm2);
  std::vector<double> residual(n), grad(n);
  for (int it = 0; it < 20000; ++it) {
    for (size_t c = 0; c < n; ++c) {
      double x = have[c] - target[c];
      for (size_t r = 0; r < n; ++r) x += frames * w[r] * p[r][c];
      residual[c] = x;
    }
    double change = 0.0;
    for (size_t r = 0; r < n; ++r) {
      double g = 0.0;
      for (size_t c = 0; c < n; ++c) g += p[r][c] * residual[c];
      grad[r] = 2.0 * frames * g;
    }
    std::vector<double> next = w;
    for (size_t r = 0; r < n; ++r) next[r] -= step * grad[r];
    project_to_simplex(next, free);
    for (size_t r = 0; r < n; ++r) change = std::max(change, std::abs(next[r] - w[r]));
    w.swap(next);
    if (change < 1e-12) break;
  }
  return w;
}

std::string gait_direction_table(const std::vector<std::string>& names,
                                 const std::vector<GaitDirectionHistogram>& hs) {
  if (hs.empty() || names.size() != hs.size()) fail("gait-direction table: {} names for {} histograms", names.size(), hs.size());
  const int bins = hs[0].bins;
  for (const auto& h : hs) {
    if (h.bins != bins) fail("gait-direction table: histograms with {} and {} sectors", bins, h.bins);
  }
  std::string out = fmt::format("{:<22}", "share of frames (%)");
  for (const auto& n : names) out += fmt::format(" {:>10}", n.substr(0, 10));
  out += '\n';
  auto row = [&](const std::string& label, auto value) {
    out += fmt::format("{:<22}", label);
    for (const auto& h : hs) out += fmt::format(" {:>10.1f}", 100.0 * value(h) / std::max(1.0, h.total()));
    out += '\n';
  };
  for (int g = 0; g < kNumGaitSpeeds; ++g) {
    row(kGaitNames[g], [&](const GaitDirectionHistogram& h) { return h.gait_total(g); });
  }
  for (int g = 1; g < kNumGaitSpeeds; ++g) {
    for (int s = 0; s < bins; ++s) {
      const double deg = 360.0 * s / bins;
      row(fmt::format("  {} {:+.0f} deg", kGaitNames[g], deg > 180.0 ? deg - 360.0 : deg),
          [&](const GaitDirectionHistogram& h) {
            return h.counts[static_cast<size_t>(GaitDirectionHistogram::cell(g, s, bins))];
          });
    }
  }
  return out;
}

void write_gait_direction_csv(const std::string& path, const std::vector<std::string>& names,
                              const std::vector<GaitDirectionHistogram>& hs) {
  const std::string out = gait_direction_csv(names, hs);
  write_file_atomic(path, out);
}

std::string gait_direction_csv(const std::vector<std::string>& names, const std::vector<GaitDirectionHistogram>& hs) {
  if (hs.empty() || names.size() != hs.size()) fail("gait-direction CSV: {} names for {} histograms", names.size(), hs.size());
  const int bins = hs[0].bins;
  std::string out = "cell,gait,sector,angle_deg";
  for (const auto& n : names) out += "," + n;
  out += '\n';
  for (int c = 0; c < hs[0].num_cells(); ++c) {
    const int g = c == 0 ? 0 : 1 + (c - 1) / bins;
    const int s = c == 0 ? -1 : (c - 1) % bins;
    fmt::format_to(std::back_inserter(out), "{},{},{},{}", c, kGaitNames[g], s, s < 0 ? 0.0 : 360.0 * s / bins);
    for (const auto& h : hs) {
      if (h.bins != bins) fail("gait-direction CSV: histograms with {} and {} sectors", bins, h.bins);
      fmt::format_to(std::back_inserter(out), ",{:.1f}", h.counts[static_cast<size_t>(c)]);
    }
    out += '\n';
  }
  return out;
}

}  // namespace trajaug
