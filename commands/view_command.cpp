// `trajaug view`: the report's three.js player for BVH files, .tadb ranges and
// evaluation clips, or a reproduce folder's report.html (report/).

#include <charconv>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "commands/commands.h"
#include "commands/config.h"
#include "motion/bvh.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/skeleton_profile.h"
#include "motion/tadb_io.h"
#include "report/clip_builder.h"
#include "report/player_clip.h"
#include "report/player_page.h"
#include "report/reproduce_report.h"

namespace trajaug {

namespace {

namespace fs = std::filesystem;

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

int parse_int(const std::string& text, const std::string& arg, const char* what) {
  int v = 0;
  const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size() || v < 0) {
    fail("view: {}: {} '{}' is not a non-negative integer; expected FILE.tadb, FILE.tadb:RANGE or "
         "FILE.tadb:RANGE:FIRST-END (frames within the range, END exclusive)",
         arg, what, text);
  }
  return v;
}

// FILE.tadb[:RANGE[:FIRST-END]]: range 0 when none is given; the whole range when no frames are.
PlayerClip tadb_clip(const std::string& arg) {
  const size_t at = arg.rfind(".tadb:");
  const std::string path = at == std::string::npos ? arg : arg.substr(0, at + 5);
  const std::string spec = at == std::string::npos ? "" : arg.substr(at + 6);
  const MotionDatabase db = load_tadb(path);
  int range = 0, first = -1, end = -1;
  if (!spec.empty()) {
    const size_t colon = spec.find(':');
    range = parse_int(spec.substr(0, colon), arg, "the range");
    if (colon != std::string::npos) {
      const std::string frames = spec.substr(colon + 1);
      const size_t dash = frames.find('-');
      if (dash == std::string::npos) fail("view: {}: frames '{}' are not FIRST-END", arg, frames);
      first = parse_int(frames.substr(0, dash), arg, "the first frame");
      end = parse_int(frames.substr(dash + 1), arg, "the end frame");
    }
  }
  if (range >= static_cast<int>(db.ranges.size())) {
    fail("view: {}: range {} of a database with {} ranges (0 to {})", arg, range, db.ranges.size(),
         static_cast<int>(db.ranges.size()) - 1);
  }
  const ClipRange& r = db.ranges[range];
  if (first < 0) {
    first = 0;
    end = r.length();
  }
  if (first >= end || end > r.length()) {
    fail("view: {}: frames {} to {} of range {} ('{}', {} frames); expected 0 <= FIRST < END <= {}", arg, first, end,
         range, r.source, r.length(), r.length());
  }
  PlayerClip c = player_clip_from_database(db, r.start + first, end - first,
                                           fmt::format("{} range {} ({})", fs::path(path).filename().string(), range, r.source));
  return c;
}

// A BVH through the import (the profile's contacts and thresholds, the database rate).
PlayerClip bvh_clip(const std::string& path, const std::string& profile_name, const Config& config) {
  const BvhFile bvh = read_bvh(path);
  const std::vector<std::string> candidates =
      profile_name.empty() ? SkeletonProfile::embedded_names() : std::vector<std::string>{profile_name};
  for (const std::string& name : candidates) {
    const SkeletonProfile profile = SkeletonProfile::load(name);
    Skeleton skeleton = bvh_skeleton(bvh, profile.units_to_m);
    try {
      profile.apply(skeleton);
    } catch (const Error& e) {
      if (!profile_name.empty()) fail("view: {}: {}", path, e.what());
      continue;
    }
    ImportOptions options = config.import;
    options.mirror = false;
    options.label_file.clear();
    options.holden_compatible = false;
    const MotionDatabase db = import_bvh({path}, profile, options);
    PlayerClip c = player_clip_from_database(db, 0, db.ranges.front().length(), fs::path(path).filename().string());
    c.source = fmt::format("{} (profile {}, {:g} Hz)", path, profile.name, db.fps);
    return c;
  }
  fail("view: {}: no embedded skeleton profile fits its joints; pass --profile (lafan1, cmu or a YAML file)", path);
}

}  // namespace

void run_view(const ViewArgs& a, const Config& config) {
  if (!a.report.empty()) {
    if (!a.files.empty()) fail("view: --report DIR takes no FILES (the clips are DIR/eval/*.clip.js)");
    write_reproduce_report(a.report);
    spdlog::info("view: wrote {}/report.html", a.report);
    return;
  }
  if (a.files.empty()) fail("view: give FILES (BVH, FILE.tadb[:RANGE[:FIRST-END]], .clip.js) or --report DIR");
  std::vector<PlayerClip> clips;
  for (const std::string& f : a.files) {
    PlayerClip c = ends_with(f, ".clip.js")                                     ? read_player_clip_file(f)
                   : ends_with(f, ".tadb") || f.find(".tadb:") != std::string::npos ? tadb_clip(f)
                                                                                : bvh_clip(f, a.profile, config);
    c.group.clear();  // one group: every clip side by side
    spdlog::info("view: {}: {} frames at {:g} Hz, FS {:.4f} m/frame@30Hz", c.label, c.frames, c.fps, c.fs_m_per_frame_30hz);
    clips.push_back(std::move(c));
  }
  const std::string out = a.out.empty() ? "trajaug-view" : a.out;
  fs::create_directories(out + "/clips");
  PlayerPage page;
  page.title = clips.size() == 1 ? clips.front().label : fmt::format("{} clips", clips.size());
  for (size_t i = 0; i < clips.size(); ++i) {
    const std::string name = fmt::format("clips/{:02d}.clip.js", i);
    write_player_clip_file(out + "/" + name, clips[i]);
    page.clip_scripts.push_back(name);
  }
  page.groups = {""};
  page.columns = static_cast<int>(std::min<size_t>(clips.size(), 3));
  write_player_page(out + "/index.html", page);
  spdlog::info("view: wrote {}/index.html ({} clips); open it in a browser (file:// works offline)", out, clips.size());
}

}  // namespace trajaug
