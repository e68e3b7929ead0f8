#include "commands/info.h"

#include <array>

#include <fmt/format.h>

#include "eval/foot_skating.h"
#include "motion/bvh.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/tadb_io.h"

namespace trajaug {

std::string describe_database(const MotionDatabase& db) {
  std::string out;
  auto line = [&out](const std::string& s) { out += s + "\n"; };
  line(fmt::format("database: {} frames, {:.1f} s at {:g} Hz, {} bones, {} ranges, profile '{}'", db.num_frames,
                   db.duration_s(), db.fps, db.num_bones, db.ranges.size(), db.profile));
  int mirrored = 0;
  for (const auto& r : db.ranges) mirrored += r.mirrored ? 1 : 0;
  line(fmt::format("ranges: {} original, {} mirrored", db.ranges.size() - mirrored, mirrored));
  std::array<int, kNumGaitSpeeds> speed{};
  std::array<int, kNumGaitDirections> dir{};
  int moving = 0;
  for (int f = 0; f < db.num_frames; ++f) {
    ++speed[static_cast<int>(db.gait_speed[f])];
    if (db.gait_speed[f] != GaitSpeed::kIdle) {
      ++dir[static_cast<int>(db.gait_direction[f])];
      ++moving;
    }
  }
  auto pct = [](int a, int b) { return b > 0 ? 100.0 * a / b : 0.0; };
  auto bar = [](double p) { return std::string(static_cast<size_t>(p / 2.5 + 0.5), '#'); };
  line("gait (by frames):");
  for (int g = 0; g < kNumGaitSpeeds; ++g) {
    const double p = pct(speed[g], db.num_frames);
    line(fmt::format("  {:<9}{:>8} {:5.1f}% {}", gait_speed_name(static_cast<GaitSpeed>(g)), speed[g], p, bar(p)));
  }
  line("direction (by moving frames):");
  for (int d = 0; d < kNumGaitDirections; ++d) {
    const double p = pct(dir[d], moving);
    line(fmt::format("  {:<9}{:>8} {:5.1f}% {}", gait_direction_name(static_cast<GaitDirection>(d)), dir[d], p, bar(p)));
  }
  if (!db.skeleton.roles.contacts.empty()) {
    const FootSkating fs = foot_skating(db);
    line(fmt::format("foot skating (Eq. 5): {:.5f} m per frame at 30 Hz ({:.4f} m/s); contact below {}",
                     fs.metres_per_frame_30hz, fs.metres_per_second, contact_thresholds_text(db.skeleton)));
  }
  for (int c = 0; c < db.num_contacts(); ++c) {
    int on = 0;
    for (int f = 0; f < db.num_frames; ++f) on += db.contact(f, c) ? 1 : 0;
    line(fmt::format("contact {}: {:.1f}% of frames", db.skeleton.names[db.contact_bones[c]], pct(on, db.num_frames)));
  }
  if (!db.phases.empty()) {
    const PhaseData& p = db.phases;
    line(fmt::format("phases: {} channels over a {:.2f} s window", p.channels, p.window_s));
    for (int c = 0; c < p.channels; ++c) {
      // Mean frequency and amplitude over moving and over idle frames.
      double fm = 0, am = 0, ai = 0;
      int nm = 0, ni = 0;
      for (int f = 0; f < db.num_frames; ++f) {
        const size_t i = static_cast<size_t>(f) * p.channels + c;
        if (db.gait_speed[f] == GaitSpeed::kIdle) {
          ai += p.amplitude[i];
          ++ni;
        } else {
          fm += p.frequency[i];
          am += p.amplitude[i];
          ++nm;
        }
      }
      line(fmt::format("  channel {}: moving {:.2f} Hz, amplitude {:.3f}; idle amplitude {:.3f}", c,
                       nm ? fm / nm : 0.0, nm ? am / nm : 0.0, ni ? ai / ni : 0.0));
    }
  }
  return out;
}

std::string describe_bvh_file(const std::string& path, const std::string& profile_name,
                              const std::string& contact_thresholds) {
  if (!contact_thresholds.empty() && contact_thresholds != "profile" && contact_thresholds != "calibrate") {
    fail("--contact-thresholds: expected profile or calibrate, found '{}'", contact_thresholds);
  }
  const BvhFile bvh = read_bvh(path);
  int end_sites = 0;
  for (const auto& j : bvh.joints) end_sites += j.has_end_site ? 1 : 0;
  std::string out = fmt::format("bvh: {}\n{} frames, {:.2f} s at {:g} Hz, {} joints ({} end sites), {} channels\n",
                                path, bvh.num_frames, bvh.num_frames * bvh.frame_time_s, 1.0 / bvh.frame_time_s,
                                bvh.joints.size(), end_sites, bvh.num_channels);
  // Labels need a profile: the one asked for, else the first embedded one that fits.
  std::vector<std::string> candidates = profile_name.empty() ? SkeletonProfile::embedded_names()
                                                             : std::vector<std::string>{profile_name};
  for (const std::string& name : candidates) {
    SkeletonProfile profile = SkeletonProfile::load(name);
    if (contact_thresholds == "profile") profile.contact_thresholds = ContactThresholdSource::kProfile;
    if (contact_thresholds == "calibrate") profile.contact_thresholds = ContactThresholdSource::kCalibrate;
    Skeleton skeleton = bvh_skeleton(bvh, profile.units_to_m);
    try {
      profile.apply(skeleton);
    } catch (const Error& e) {
      if (!profile_name.empty()) fail("{}: {}", path, e.what());
      continue;
    }
    const Clip clip = bvh_to_clip(bvh, profile.units_to_m, path);
    try {
      MotionDatabase db = build_clip_database(skeleton, profile, clip, ImportOptions{}, {});
      // The thresholds an import of this file alone would store (import measures
      // over all its files together).
      const ContactThresholdReport thresholds = calibrate_contact_thresholds(db, profile);
      out += fmt::format("labels with profile '{}' at {:g} Hz:\n", profile.name, db.fps);
      out += thresholds.summary() + "\n";
      out += describe_database(db);
    } catch (const Error& e) {  // e.g. a clip too short to label: the summary above still holds
      out += fmt::format("(no labels with profile '{}': {})\n", profile.name, e.what());
    }
    return out;
  }
  out += "(no embedded profile fits this skeleton; pass --profile for gait histograms)\n";
  return out;
}

std::string describe_file(const std::string& path, const std::string& profile, const std::string& contact_thresholds) {
  // By content, or by name: an empty or cut-short DB.tadb is a broken database, not an empty BVH.
  const bool tadb_name = path.size() >= 5 && path.compare(path.size() - 5, 5, ".tadb") == 0;
  if (is_tadb_file(path) || tadb_name) {
    if (!contact_thresholds.empty()) {
      fail("{}: --contact-thresholds applies to a BVH; a database scores with the thresholds stored at its import",
           path);
    }
    return describe_database(load_tadb(path));
  }
  return describe_bvh_file(path, profile, contact_thresholds);
}

}  // namespace trajaug
