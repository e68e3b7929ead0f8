#include "eval/coverage.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <random>

#include <fmt/format.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"

namespace trajaug {

namespace {

// Uniform integer in [0, n): rejection of the low 2^64 mod n values, then modulo
// (exact, and defined by this code rather than by the standard library).
uint64_t draw_below(std::mt19937_64& rng, uint64_t n) {
  const uint64_t threshold = (0 - n) % n;
  while (true) {
    const uint64_t x = rng();
    if (x >= threshold) return x % n;
  }
}

}  // namespace

void CoverageOptions::validate() const {
  if (samples < 1 || samples > 10000000) fail("coverage option samples: expected 1 .. 10000000, found {}", samples);
  if (!(horizon_s > 0.0) || !std::isfinite(horizon_s)) {
    fail("coverage option horizon_s: expected a positive number of seconds, found {}", horizon_s);
  }
  if (bins < 2 || bins > 3600) fail("coverage option bins: expected 2 .. 3600, found {}", bins);
  if (!(min_displacement_m >= 0.0) || !std::isfinite(min_displacement_m)) {
    fail("coverage option min_displacement_m: expected >= 0, found {}", min_displacement_m);
  }
}

CoverageResult trajectory_coverage(const std::vector<Vec3>& pos, const std::vector<Quat>& rot,
                                   const std::vector<ClipRange>& ranges, float fps, const CoverageOptions& o,
                                   const std::string& name) {
  o.validate();
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail("coverage of '{}': rate {} Hz is not positive", name, fps);
  if (pos.size() != rot.size()) {
    fail("coverage of '{}': {} root positions but {} root rotations", name, pos.size(), rot.size());
  }
  const int n = static_cast<int>(pos.size());
  for (int f = 0; f < n; ++f) {
    if (!pos[f].allFinite() || !rot[f].coeffs().allFinite()) fail("coverage of '{}': frame {} is not finite", name, f);
  }
  const long horizon_l = std::lround(o.horizon_s * fps);
  if (horizon_l < 1 || horizon_l > 1000000) {
    fail("coverage of '{}': a horizon of {} s at {} Hz is {} frames; expected 1 .. 1000000", name, o.horizon_s, fps,
         horizon_l);
  }
  const int h = static_cast<int>(horizon_l);

  // Candidates: frames start .. stop - 1 - H of each range, counted cumulatively
  // so a draw maps to a frame by binary search (no per-candidate array).
  std::vector<int64_t> cumulative;  // candidates in ranges before and including r
  int64_t total = 0;
  int longest = 0;
  for (size_t r = 0; r < ranges.size(); ++r) {
    const ClipRange& cr = ranges[r];
    if (cr.start < 0 || cr.stop > n || cr.start > cr.stop) {
      fail("coverage of '{}': range {} ('{}') spans frames {}..{}, outside the {} frames", name, r, cr.source,
           cr.start, cr.stop, n);
    }
    longest = std::max(longest, cr.length());
    total += std::max(0, cr.length() - h);
    cumulative.push_back(total);
  }
  if (total == 0) {
    fail("coverage of '{}': no frame has {} s of future ({} frames at {} Hz) inside its range; the longest of {} "
         "ranges has {} frames, at least {} are needed",
         name, o.horizon_s, h, fps, ranges.size(), longest, h + 1);
  }

  CoverageResult res;
  res.horizon_frames = h;
  res.candidate_frames = static_cast<int>(std::min<int64_t>(total, INT32_MAX));
  res.bin_width_deg = 360.0 / o.bins;
  res.counts.assign(o.bins, 0);
  res.sample_frames.resize(o.samples);
  res.sample_bins.resize(o.samples);
  res.paths.resize(static_cast<size_t>(o.samples) * (h + 1));

  std::mt19937_64 rng(o.seed);
  const double bin_width_rad = 2.0 * kPi / o.bins;
  for (int s = 0; s < o.samples; ++s) {
    const int64_t k = static_cast<int64_t>(draw_below(rng, static_cast<uint64_t>(total)));
    const size_t r = static_cast<size_t>(std::upper_bound(cumulative.begin(), cumulative.end(), k) - cumulative.begin());
    const int64_t before = r == 0 ? 0 : cumulative[r - 1];
    const int f = ranges[r].start + static_cast<int>(k - before);
    res.sample_frames[s] = f;

    // The root's yaw frame at f: +Z = facing, +X = its left.
    Vec3 fwd = rot[f] * Vec3::UnitZ();
    fwd.y() = 0.0f;
    if (fwd.norm() < 1e-6f) fail("coverage of '{}': frame {}: the root faces straight up or down", name, f);
    fwd.normalize();
    const Vec3 left(fwd.z(), 0.0f, -fwd.x());
    for (int step = 0; step <= h; ++step) {
      const Vec3 d = pos[f + step] - pos[f];
      res.paths[static_cast<size_t>(s) * (h + 1) + step] = Eigen::Vector2f(d.dot(left), d.dot(fwd));
    }
    const Eigen::Vector2f end = res.path_point(s, h);
    if (end.norm() < o.min_displacement_m) {
      res.sample_bins[s] = -1;
      ++res.samples_skipped;
      continue;
    }
    // Bin k is centred on k * width, so bin 0 is straight ahead.
    const double angle = std::atan2(static_cast<double>(end.x()), static_cast<double>(end.y()));
    int bin = static_cast<int>(std::floor(angle / bin_width_rad + 0.5));
    bin = ((bin % o.bins) + o.bins) % o.bins;
    res.sample_bins[s] = bin;
    ++res.counts[bin];
    ++res.samples_used;
  }
  if (res.samples_used == 0) {
    fail("coverage of '{}': all {} samples moved less than {} m in {} s; a dataset that stands still has no "
         "direction coverage",
         name, o.samples, o.min_displacement_m, o.horizon_s);
  }

  res.density.resize(o.bins);
  double max_density = 0.0;
  for (int b = 0; b < o.bins; ++b) {
    res.density[b] = static_cast<double>(res.counts[b]) * o.bins / res.samples_used;
    max_density = std::max(max_density, res.density[b]);
  }
  double var = 0.0, var_max = 0.0;
  for (int b = 0; b < o.bins; ++b) {
    var += (res.density[b] - 1.0) * (res.density[b] - 1.0);
    const double m = res.density[b] / max_density, mean_m = 1.0 / max_density;
    var_max += (m - mean_m) * (m - mean_m);
  }
  res.std = std::sqrt(var / o.bins);
  res.std_max_normalised = std::sqrt(var_max / o.bins);
  return res;
}

CoverageResult database_coverage(const MotionDatabase& db, const CoverageOptions& options, const std::string& name) {
  if (db.num_bones < 1) fail("coverage of '{}': the database has no bones", name);
  const size_t expected = static_cast<size_t>(db.num_frames) * db.num_bones;
  if (db.bone_positions.size() != expected || db.bone_rotations.size() != expected) {
    fail("coverage of '{}': {} bone positions and {} rotations for {} frames x {} bones", name,
         db.bone_positions.size(), db.bone_rotations.size(), db.num_frames, db.num_bones);
  }
  std::vector<Vec3> pos(db.num_frames);
  std::vector<Quat> rot(db.num_frames);
  for (int f = 0; f < db.num_frames; ++f) {  // bone 0 is stored in world space
    pos[f] = db.bone_positions[db.index(f, 0)];
    rot[f] = db.bone_rotations[db.index(f, 0)];
  }
  return trajectory_coverage(pos, rot, db.ranges, db.fps, options, name);
}

void write_coverage_paths_csv(const std::string& path, const CoverageResult& r) {
  std::string out = "sample,step,x,z\n";
  out.reserve(out.size() + r.paths.size() * 28);
  for (int s = 0; s < r.num_samples(); ++s) {
    for (int step = 0; step <= r.horizon_frames; ++step) {
      const Eigen::Vector2f& p = r.path_point(s, step);
      fmt::format_to(std::back_inserter(out), "{},{},{},{}\n", s, step, p.x(), p.y());
    }
  }
  write_file_atomic(path, out);
}

void write_coverage_density_csv(const std::string& path, const CoverageResult& r) {
  std::string out = "bin,angle_deg,count,density\n";
  for (size_t b = 0; b < r.density.size(); ++b) {
    fmt::format_to(std::back_inserter(out), "{},{},{},{}\n", b, b * r.bin_width_deg, r.counts[b], r.density[b]);
  }
  write_file_atomic(path, out);
}

}  // namespace trajaug
