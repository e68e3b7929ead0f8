#include "motion/database_builder.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <spdlog/spdlog.h>

#include "motion/bvh.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/gait_label.h"
#include "motion/parallel.h"
#include "motion/plausibility.h"
#include "motion/progress.h"
#include "motion/yaml_config.h"

namespace trajaug {

namespace {

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

double parse_seconds(const std::string& s, const std::string& where) {
  double v = 0.0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);  // locale-independent
  if (s.empty() || ec != std::errc() || p != s.data() + s.size() || !std::isfinite(v) || v < 0.0) {
    fail("{}: expected seconds >= 0, found '{}'", where, s);
  }
  return v;
}

// Central differences with the reference's linear extrapolation at both ends.
template <typename T>
void extrapolate_ends(std::vector<T>& v, int start, int count, int stride, int b) {
  auto at = [&](int f) -> T& { return v[static_cast<size_t>(start + f) * stride + b]; };
  if (count >= 4) {
    at(0) = at(1) - (at(3) - at(2));
    at(count - 1) = at(count - 2) + (at(count - 2) - at(count - 3));
  } else if (count >= 3) {
    at(0) = at(1);
    at(count - 1) = at(count - 2);
  }
}
}  // namespace

std::vector<GaitLabelSpan> read_label_file(const std::string& path) {
  const std::string text = read_text_file(path, int64_t{1} << 28);
  std::vector<GaitLabelSpan> out;
  std::stringstream ss(text);
  std::string line;
  int lineno = 0;
  while (std::getline(ss, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const auto cells = split_csv_line(line);
    const std::string where = fmt::format("{}:{}", path, lineno);
    if (out.empty() && !cells.empty() && cells[0] == "take") continue;  // header
    if (cells.size() != 5) fail("{}: expected 5 columns (take,start_s,end_s,gait,direction), found {}", where, cells.size());
    GaitLabelSpan s;
    s.take = cells[0];
    s.start_s = parse_seconds(cells[1], where);
    s.end_s = parse_seconds(cells[2], where);
    if (s.end_s <= s.start_s) fail("{}: end_s {} must be after start_s {}", where, s.end_s, s.start_s);
    if (cells[3] != "-") {
      s.has_speed = true;
      s.speed = parse_gait_speed(cells[3], where);
    }
    if (cells[4] != "-") {
      s.has_direction = true;
      s.direction = parse_gait_direction(cells[4], where);
    }
    out.push_back(s);
  }
  return out;
}

ImportOptions ImportOptions::from_yaml(const YamlMap& m, ImportOptions d) {
  m.expect_keys({"fps", "resample", "mirror", "label_file", "holden_compatible"});
  d.fps = static_cast<float>(m.number("fps", d.fps, 10.0, 1000.0));
  const std::string method = m.string("resample", d.resample == ResampleMethod::kCubic ? "cubic" : "linear");
  if (method == "cubic") {
    d.resample = ResampleMethod::kCubic;
  } else if (method == "linear") {
    d.resample = ResampleMethod::kLinear;
  } else {
    fail("{}: expected cubic or linear, found '{}'", m.where("resample"), method);
  }
  d.mirror = m.boolean("mirror", d.mirror);
  d.label_file = m.string("label_file", d.label_file);
  d.holden_compatible = m.boolean("holden_compatible", d.holden_compatible);
  return d;
}

std::vector<uint8_t> detect_contacts(const std::vector<float>& speeds, float threshold_mps, int w) {
  const int n = static_cast<int>(speeds.size());
  std::vector<int> raw(n);
  for (int i = 0; i < n; ++i) raw[i] = speeds[i] < threshold_mps ? 1 : 0;
  std::vector<uint8_t> out(n);
  const int lo = -(w / 2), hi = w - w / 2 - 1, need = (w + 1) / 2;
  for (int i = 0; i < n; ++i) {
    int votes = 0;
    for (int k = lo; k <= hi; ++k) votes += raw[std::clamp(i + k, 0, n - 1)];
    out[i] = votes >= need ? 1 : 0;
  }
  return out;
}

void compute_velocities(MotionDatabase& db, int start, int count) {
  const float dt = 1.0f / db.fps;
  const int nb = db.num_bones;
  for (int f = start + 1; f + 1 < start + count; ++f) {
    for (int b = 0; b < nb; ++b) {
      const size_t i = db.index(f, b), ip = db.index(f - 1, b), in = db.index(f + 1, b);
      db.bone_velocities[i] = (db.bone_positions[in] - db.bone_positions[ip]) * (0.5f / dt);
      const Vec3 w1 = quat_to_scaled_angle_axis(db.bone_rotations[in] * db.bone_rotations[i].conjugate());
      const Vec3 w0 = quat_to_scaled_angle_axis(db.bone_rotations[i] * db.bone_rotations[ip].conjugate());
      db.bone_angular_velocities[i] = (w0 + w1) * (0.5f / dt);
    }
  }
  for (int b = 0; b < nb; ++b) {
    extrapolate_ends(db.bone_velocities, start, count, nb, b);
    extrapolate_ends(db.bone_angular_velocities, start, count, nb, b);
  }
}

MotionDatabase build_clip_database(const Skeleton& skel, const SkeletonProfile& profile, const Clip& source_clip,
                                   const ImportOptions& options, const std::vector<GaitLabelSpan>& labels) {
  const Clip clip = resample_clip(source_clip, options.fps, profile.time_scale, options.resample);
  const int n = clip.num_frames;
  if (n < kMinClipFrames) {
    fail("clip '{}': only {} frames at {} Hz; at least {} are needed", clip.name, n, options.fps, kMinClipFrames);
  }
  const int nb_src = clip.num_bones, nb = nb_src + 1;

  std::vector<Vec3> wp;
  std::vector<Quat> wr;
  clip_world(skel, clip, wp, wr);

  // Simulation bone (DESIGN.md "Root bone"): ground projection of root_position,
  // smoothed; facing = the projected forward axis of root_direction, smoothed.
  std::vector<Vec3> sim_pos(n), sim_dir(n);
  for (int f = 0; f < n; ++f) {
    const Vec3 p = wp[static_cast<size_t>(f) * nb_src + skel.roles.root_position];
    sim_pos[f] = Vec3(p.x(), 0.0f, p.z());
    Vec3 d = wr[static_cast<size_t>(f) * nb_src + skel.roles.root_direction] * skel.roles.root_direction_axis;
    d.y() = 0.0f;
    if (d.norm() < 1e-4f) d = f > 0 ? sim_dir[f - 1] : Vec3::UnitZ();  // axis pointing straight up: keep the last
    sim_dir[f] = d.normalized();
  }
  savgol_smooth(sim_pos.data()->data(), n, 3, 3, odd_window(profile.root_position_smoothing_s, options.fps), 3);
  savgol_smooth(sim_dir.data()->data(), n, 3, 3, odd_window(profile.root_direction_smoothing_s, options.fps), 3);
  std::vector<Quat> sim_rot(n);
  for (int f = 0; f < n; ++f) {
    sim_pos[f].y() = 0.0f;
    Vec3 d = sim_dir[f];
    d.y() = 0.0f;
    if (d.norm() < 1e-6f) d = Vec3::UnitZ();
    sim_rot[f] = quat_yaw(yaw_of(d.normalized()));
  }

  MotionDatabase db;
  db.profile = profile.name;
  db.fps = options.fps;
  db.num_frames = n;
  db.num_bones = nb;
  db.skeleton = add_root_bone(skel, "Simulation");

  db.bone_positions.resize(static_cast<size_t>(n) * nb);
  db.bone_rotations.resize(static_cast<size_t>(n) * nb);
  for (int f = 0; f < n; ++f) {
    const size_t o = static_cast<size_t>(f) * nb;
    db.bone_positions[o] = sim_pos[f];
    db.bone_rotations[o] = sim_rot[f];
    const Quat inv = sim_rot[f].conjugate();
    for (int j = 0; j < nb_src; ++j) {
      Vec3 p = clip.pos(f, j);
      Quat q = clip.rot(f, j);
      if (skel.parents[j] < 0) {  // the capture's root becomes relative to the simulation bone
        p = inv * (p - sim_pos[f]);
        q = (inv * q).normalized();
      }
      db.bone_positions[o + j + 1] = p;
      db.bone_rotations[o + j + 1] = q;
    }
  }

  db.bone_velocities.assign(static_cast<size_t>(n) * nb, Vec3::Zero());
  db.bone_angular_velocities.assign(static_cast<size_t>(n) * nb, Vec3::Zero());
  compute_velocities(db, 0, n);

  // Contacts: speed of each detect joint in world space.
  db.contact_bones = db.skeleton.detect_contact_joints();
  const int nc = db.num_contacts();
  db.contacts.assign(static_cast<size_t>(n) * nc, 0);
  {
    std::vector<Vec3> p(nb), v(nb), av(nb);
    std::vector<Quat> r(nb);
    std::vector<std::vector<float>> speeds(nc, std::vector<float>(n));
    for (int f = 0; f < n; ++f) {
      database_world(db, f, p.data(), r.data(), v.data(), av.data());
      for (int c = 0; c < nc; ++c) speeds[c][f] = v[db.contact_bones[c]].norm();
    }
    for (int c = 0; c < nc; ++c) {
      const auto states = detect_contacts(speeds[c], profile.contact_speed_mps, profile.contact_filter_frames);
      for (int f = 0; f < n; ++f) db.contacts[static_cast<size_t>(f) * nc + c] = states[f];
    }
  }

  // Gait labels from the root's speed and its velocity-vs-facing angle.
  db.gait_speed.resize(n);
  db.gait_direction.resize(n);
  for (int f = 0; f < n; ++f) {
    const GaitLabel g = gait_from_velocity(db.bone_velocities[db.index(f, 0)], sim_rot[f] * Vec3::UnitZ(), profile.gait);
    db.gait_speed[f] = g.speed;
    db.gait_direction[f] = g.direction;
  }
  // Overrides: spans are in seconds of the source take.
  for (const GaitLabelSpan& s : labels) {
    if (s.take != clip.name) continue;
    const double frames_per_source_s = options.fps / static_cast<double>(profile.time_scale);
    const int a = std::clamp(static_cast<int>(std::ceil(s.start_s * frames_per_source_s)), 0, n);
    const int b = std::clamp(static_cast<int>(std::ceil(s.end_s * frames_per_source_s)), 0, n);
    for (int f = a; f < b; ++f) {
      if (s.has_speed) db.gait_speed[f] = s.speed;
      if (s.has_direction) db.gait_direction[f] = s.direction;
      // Idle frames have no direction (database.h): an override cannot give one.
      if (db.gait_speed[f] == GaitSpeed::kIdle) db.gait_direction[f] = GaitDirection::kForward;
    }
  }
  db.ranges.push_back({0, n, clip.name, clip.mirrored});
  return db;
}

MotionDatabase build_database(const Skeleton& skeleton, const SkeletonProfile& profile, const std::vector<Clip>& clips,
                              const ImportOptions& options) {
  const std::vector<GaitLabelSpan> labels =
      options.label_file.empty() ? std::vector<GaitLabelSpan>{} : read_label_file(options.label_file);
  for (const auto& s : labels) {
    bool found = false;
    for (const Clip& c : clips) found = found || c.name == s.take;
    if (!found) fail("{}: label span names take '{}', which is not among the imported clips", options.label_file, s.take);
  }
  const int variants = options.mirror ? 2 : 1;
  const int jobs = static_cast<int>(clips.size()) * variants;
  std::vector<MotionDatabase> parts(jobs);
  Progress progress("import: building clips", jobs, "clips");
  parallel_for(static_cast<size_t>(jobs), options.threads, [&](size_t i) {
    struct Tick {
      Progress& p;
      ~Tick() { p.add(); }
    } tick{progress};
    try {
      const Clip& c = clips[i / variants];
      if (i % variants == 0) {
        parts[i] = build_clip_database(skeleton, profile, c, options, labels);
      } else {
        parts[i] = build_clip_database(skeleton, profile, mirror_clip(skeleton, c), options, labels);
      }
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {  // e.g. bad_alloc: an Error naming the clip
      fail("clip '{}': {}", clips[i / variants].name, e.what());
    }
  });
  progress.finish();
  MotionDatabase db;
  int total = 0;
  for (const auto& p : parts) total += p.num_frames;
  db.reserve_frames(total, parts.empty() ? 0 : parts[0].num_bones, parts.empty() ? 0 : parts[0].num_contacts());
  for (const auto& p : parts) db.append(p);
  const ContactThresholdReport thresholds = calibrate_contact_thresholds(db, profile);
  spdlog::info("import: {}", thresholds.summary());
  db.validate();
  return db;
}

namespace {

// The p-th percentile (0..100) of `v`, linear between order statistics; sorts v.
float percentile(std::vector<float>& v, float p) {
  std::sort(v.begin(), v.end());
  const double x = std::clamp(static_cast<double>(p), 0.0, 100.0) / 100.0 * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(x));
  const size_t j = std::min(i + 1, v.size() - 1);
  return static_cast<float>(v[i] + (x - static_cast<double>(i)) * (v[j] - v[i]));
}

}  // namespace

std::string ContactThresholdReport::summary() const {
  std::string out;
  if (!calibrate) {
    out = fmt::format("contact thresholds from profile '{}' (height_m):", profile);
  } else {
    out = fmt::format("contact thresholds calibrated from the source ({} frames, profile '{}'):", frames, profile);
    out += has_floor ? fmt::format(" floor {:.1f} cm;", 100.0f * floor_m) : std::string(" no floor (too few planted frames);");
  }
  for (size_t k = 0; k < joints.size(); ++k) {
    const ContactThreshold& j = joints[k];
    out += fmt::format("{} {} {:.1f} cm", k ? "," : "", j.name, 100.0f * j.threshold_m);
    if (calibrate && j.calibrated) {
      out += fmt::format(" (planted at {:.1f} cm over {} frames", 100.0f * j.planted_m, j.planted_frames);
      if (j.has_swing) out += fmt::format(", swinging down to {:.1f} cm", 100.0f * j.swing_low_m);
      out += ")";
    } else if (calibrate) {
      out += fmt::format(" (profile height_m; too few planted frames to measure: {})", j.planted_frames);
    }
  }
  return out;
}

ContactThresholdReport calibrate_contact_thresholds(MotionDatabase& db, const SkeletonProfile& profile) {
  std::vector<ContactJoint>& contacts = db.skeleton.roles.contacts;
  if (contacts.size() != profile.contacts.size()) {
    fail("profile '{}': {} contact joints, but the database skeleton has {}; import with the profile it names",
         profile.name, profile.contacts.size(), contacts.size());
  }
  ContactThresholdReport report;
  report.profile = profile.name;
  report.calibrate = profile.contact_thresholds == ContactThresholdSource::kCalibrate;
  report.frames = db.num_frames;
  report.joints.resize(contacts.size());
  for (size_t k = 0; k < contacts.size(); ++k) {
    ContactThreshold& t = report.joints[k];
    t.joint = contacts[k].joint;
    t.name = db.skeleton.names[t.joint];
    t.threshold_m = profile.contacts[k].height_m;
  }
  if (report.calibrate) {
    const ContactCalibration& cal = profile.contact_calibration;
    const int nb = db.num_bones, nc = static_cast<int>(contacts.size());
    // Heights of the velocity-planted and of the swinging frames of each contact
    // joint, range by range (the speed filter never crosses a range boundary, as
    // in build_clip_database).
    std::vector<std::vector<float>> planted(nc), swinging(nc);
    std::vector<Vec3> p(nb), v(nb), av(nb);
    std::vector<Quat> r(nb);
    for (const ClipRange& range : db.ranges) {
      const int n = range.length();
      std::vector<std::vector<float>> height(nc, std::vector<float>(n)), speed(nc, std::vector<float>(n));
      for (int f = 0; f < n; ++f) {
        database_world(db, range.start + f, p.data(), r.data(), v.data(), av.data());
        for (int c = 0; c < nc; ++c) {
          height[c][f] = p[contacts[c].joint].y();
          speed[c][f] = v[contacts[c].joint].norm();
        }
      }
      for (int c = 0; c < nc; ++c) {
        const auto on = detect_contacts(speed[c], profile.contact_speed_mps, profile.contact_filter_frames);
        for (int f = 0; f < n; ++f) {
          if (on[f]) planted[c].push_back(height[c][f]);
          if (speed[c][f] > cal.swing_speed_mps) swinging[c].push_back(height[c][f]);
        }
      }
    }
    // Pool each joint with its mirror twin: the controllers learn mirrored data,
    // and a left/right difference of the capture's calibration is not a gait.
    auto pooled = [&](const std::vector<std::vector<float>>& per_joint, int c) {
      std::vector<float> pool = per_joint[c];
      const int twin = db.skeleton.mirror.empty() ? contacts[c].joint : db.skeleton.mirror[contacts[c].joint];
      for (int d = 0; d < nc; ++d) {
        if (d != c && contacts[d].joint == twin) pool.insert(pool.end(), per_joint[d].begin(), per_joint[d].end());
      }
      return pool;
    };
    std::vector<float> low(nc, 0.0f);
    std::vector<uint8_t> measured(nc, 0);
    for (int c = 0; c < nc; ++c) {
      std::vector<float> pool = pooled(planted, c), swing = pooled(swinging, c);
      ContactThreshold& t = report.joints[c];
      t.planted_frames = static_cast<int>(pool.size());
      t.swing_frames = static_cast<int>(swing.size());
      if (t.swing_frames >= cal.min_planted_frames) {
        t.has_swing = true;
        t.swing_low_m = percentile(swing, cal.swing_percentile);
      }
      if (t.planted_frames < cal.min_planted_frames) continue;
      measured[c] = 1;
      low[c] = percentile(pool, cal.floor_percentile);
      t.planted_m = percentile(pool, cal.planted_percentile);
    }
    for (int c = 0; c < nc; ++c) {
      if (!measured[c]) continue;
      report.floor_m = report.has_floor ? std::min(report.floor_m, low[c]) : low[c];
      report.has_floor = true;
    }
    for (int c = 0; c < nc; ++c) {
      ContactThreshold& t = report.joints[c];
      if (!measured[c]) {
        if (!profile.contacts[c].has_height) {
          fail("profile '{}' ({}): contact joint '{}' has {} velocity-planted frames (speed < {:g} m/s) in the source; "
               "calibrating its threshold needs at least {}; give it a height_m in the profile as a fallback, or "
               "import more motion",
               profile.name, profile.source, t.name, t.planted_frames, profile.contact_speed_mps,
               profile.contact_calibration.min_planted_frames);
        }
        continue;
      }
      t.calibrated = true;
      // Just above the planted foot, at most halfway to the swinging foot's low tail.
      float margin = cal.margin_m;
      if (t.has_swing) margin = std::clamp(0.5f * (t.swing_low_m - t.planted_m), 0.0f, cal.margin_m);
      t.threshold_m = std::max(t.planted_m + margin, report.floor_m);
      if (!(t.threshold_m >= 0.0f)) {
        fail("profile '{}' ({}): contact joint '{}' is planted at {:.1f} cm, so its calibrated threshold {:.1f} cm "
             "is below y = 0 (the capture's floor is at {:.1f} cm); use contact_thresholds: profile with height_m, "
             "or raise the capture to the floor",
             profile.name, profile.source, t.name, 100.0f * t.planted_m, 100.0f * t.threshold_m,
             100.0f * report.floor_m);
      }
    }
  }
  for (size_t k = 0; k < contacts.size(); ++k) contacts[k].height_threshold_m = report.joints[k].threshold_m;
  return report;
}

namespace {
// Positions in metres within the database's bound, named by file, frame and joint
// (the BVH parser bounds file units; a file in metres could still exceed it).
void check_clip_plausible(const Clip& clip, const std::vector<std::string>& names, const std::string& source) {
  for (int f = 0; f < clip.num_frames; ++f) {
    for (int j = 0; j < clip.num_bones; ++j) {
      const Vec3 p = clip.pos(f, j);
      if (!(p.cwiseAbs().maxCoeff() <= kMaxAbsPositionM)) {
        fail("{}: frame {} joint '{}': position ({:g}, {:g}, {:g}) m is beyond the plausible +-{:g} m", source, f + 1,
             shorten(names[j]), p.x(), p.y(), p.z(), kMaxAbsPositionM);
      }
    }
  }
}

// The take cropped to its kHoldenTakes range (ImportOptions::holden_compatible).
Clip holden_crop(const Clip& clip, const std::string& source) {
  for (const HoldenTake& t : kHoldenTakes) {
    if (clip.name != t.stem) continue;
    if (clip.num_frames < t.stop) {
      fail("{}: {} frames; import.holden_compatible crops take '{}' to source frames [{}, {}), so it needs {}", source,
           clip.num_frames, t.stem, t.start, t.stop, t.stop);
    }
    Clip out = clip;
    out.resize(t.stop - t.start, clip.num_bones);
    const size_t nb = static_cast<size_t>(clip.num_bones);
    std::copy(clip.positions.begin() + t.start * nb, clip.positions.begin() + t.stop * nb, out.positions.begin());
    std::copy(clip.rotations.begin() + t.start * nb, clip.rotations.begin() + t.stop * nb, out.rotations.begin());
    return out;
  }
  std::string takes;
  for (const HoldenTake& t : kHoldenTakes) takes += (takes.empty() ? "" : ", ") + std::string(t.stem);
  fail("{}: import.holden_compatible knows the takes of the LMM reference ({}), not '{}'", source, takes,
       shorten(clip.name));
}
}  // namespace

MotionDatabase import_bvh(const std::vector<std::string>& paths, const SkeletonProfile& profile,
                          const ImportOptions& options) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) {
      std::vector<std::string> in_dir;
      for (const auto& e : std::filesystem::directory_iterator(p)) {
        std::string ext = e.path().extension().string();
        std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
        if (e.is_regular_file() && ext == ".bvh") in_dir.push_back(e.path().string());
      }
      std::sort(in_dir.begin(), in_dir.end());
      if (in_dir.empty()) fail("{}: directory holds no .bvh files", p);
      files.insert(files.end(), in_dir.begin(), in_dir.end());
    } else if (std::filesystem::exists(p, ec)) {
      files.push_back(p);
    } else {
      fail("{}: no such file or directory", p);
    }
  }
  if (files.empty()) fail("import: no input files");
  SkeletonProfile used = profile;
  if (options.holden_compatible) {
    if (profile.time_scale != 1.0f) {
      fail("profile '{}' ({}): time_scale {:g} with import.holden_compatible, which sets the reference's 1/0.9; "
           "expected time_scale 1", profile.name, profile.source, profile.time_scale);
    }
    used.time_scale = kHoldenTimeScale;
  }
  Skeleton skeleton;
  std::vector<Clip> clips;
  Progress progress("import: reading BVH", static_cast<int64_t>(files.size()), "files");
  for (const std::string& f : files) {
    const BvhFile bvh = read_bvh(f);
    Skeleton s;
    try {
      s = bvh_skeleton(bvh, profile.units_to_m);
      if (clips.empty()) {
        skeleton = s;
        profile.apply(skeleton);
      }
    } catch (const Error& e) {  // e.g. a role joint the file lacks: say which file
      fail("{}: {}", f, e.what());
    }
    if (!clips.empty() && (s.names != skeleton.names || s.parents != skeleton.parents)) {
      fail("{}: its hierarchy differs from '{}'; all files of one import must share a skeleton", f, files[0]);
    }
    Clip clip = bvh_to_clip(bvh, profile.units_to_m, std::filesystem::path(f).stem().string());
    check_clip_plausible(clip, s.names, f);
    if (options.holden_compatible) clip = holden_crop(clip, f);
    const int frames = resampled_frame_count(clip, options.fps, used.time_scale);
    if (frames < kMinClipFrames) {
      fail("{}: {} frame(s) at {:g} Hz give {} at the database's {:g} Hz; at least {} are needed", f, clip.num_frames,
           clip.fps, frames, options.fps, kMinClipFrames);
    }
    clips.push_back(std::move(clip));
    progress.add();
  }
  progress.finish();
  return build_database(skeleton, used, clips, options);
}

}  // namespace trajaug
