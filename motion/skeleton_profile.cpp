#include "motion/skeleton_profile.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {

const std::map<std::string, std::string>& embedded_profiles();  // generated at build time

std::string SkeletonProfile::embedded_text(const std::string& name) {
  const auto& embedded = embedded_profiles();
  const auto it = embedded.find(name);
  return it == embedded.end() ? std::string() : it->second;
}

std::vector<std::string> SkeletonProfile::embedded_names() {
  std::vector<std::string> out;
  for (const auto& kv : embedded_profiles()) out.push_back(kv.first);
  return out;
}

SkeletonProfile SkeletonProfile::from_yaml(const YamlMap& m) {
  m.expect_keys({"name", "units_to_m", "time_scale", "roles", "contacts", "contact_thresholds",
                 "contact_calibration", "mirror", "contact_detection", "root_smoothing", "gait_labels"});
  SkeletonProfile p;
  p.source = m.source();
  p.name = m.required_string("name");
  p.units_to_m = static_cast<float>(m.number("units_to_m", 0.01, 1e-6, 1e3));
  p.time_scale = static_cast<float>(m.number("time_scale", 1.0, 0.25, 4.0));

  const YamlMap roles = m.map("roles");
  roles.expect_keys({"hips", "root_position", "root_direction", "root_direction_axis", "left_foot",
                     "right_foot", "left_toe", "right_toe"});
  p.hips = roles.required_string("hips");
  p.root_position = roles.required_string("root_position");
  p.root_direction = roles.required_string("root_direction");
  const auto axis = roles.numbers("root_direction_axis", 3);
  p.root_direction_axis = Vec3(axis[0], axis[1], axis[2]);
  if (p.root_direction_axis.norm() < 1e-6f) fail("{}: must not be the zero vector", roles.where("root_direction_axis"));
  p.root_direction_axis.normalize();
  p.left_foot = roles.required_string("left_foot");
  p.right_foot = roles.required_string("right_foot");
  p.left_toe = roles.required_string("left_toe");
  p.right_toe = roles.required_string("right_toe");

  const std::string thresholds = m.string("contact_thresholds", "profile");
  if (thresholds == "profile") {
    p.contact_thresholds = ContactThresholdSource::kProfile;
  } else if (thresholds == "calibrate") {
    p.contact_thresholds = ContactThresholdSource::kCalibrate;
  } else {
    fail("{}: expected profile (the contacts' height_m) or calibrate (measured from the source at import), found '{}'",
         m.where("contact_thresholds"), thresholds);
  }
  const bool calibrate = p.contact_thresholds == ContactThresholdSource::kCalibrate;
  if (m.has("contact_calibration") && !calibrate) {
    fail("{}: only read with contact_thresholds: calibrate (this profile uses its height_m values)",
         m.where("contact_calibration"));
  }
  const YamlMap cc = m.map("contact_calibration");
  cc.expect_keys({"floor_percentile", "planted_percentile", "margin_m", "swing_speed_mps", "swing_percentile",
                  "min_planted_frames"});
  ContactCalibration& cal = p.contact_calibration;
  cal.floor_percentile = static_cast<float>(cc.number("floor_percentile", cal.floor_percentile, 0.0, 50.0));
  cal.planted_percentile = static_cast<float>(cc.number("planted_percentile", cal.planted_percentile, 50.0, 100.0));
  cal.margin_m = static_cast<float>(cc.number("margin_m", cal.margin_m, 0.0, 0.2));
  cal.swing_speed_mps = static_cast<float>(cc.number("swing_speed_mps", cal.swing_speed_mps, 0.01, 100.0));
  cal.swing_percentile = static_cast<float>(cc.number("swing_percentile", cal.swing_percentile, 0.0, 50.0));
  cal.min_planted_frames = cc.integer("min_planted_frames", cal.min_planted_frames, 1, 1000000);

  for (const YamlMap& c : m.maps("contacts")) {
    c.expect_keys({"joint", "height_m", "detect"});
    Contact contact;
    contact.joint = c.required_string("joint");
    contact.has_height = c.has("height_m");
    if (contact.has_height || !calibrate) {
      contact.height_m = static_cast<float>(c.required_number("height_m", 0.0, 1.0));
    }
    contact.detect = c.boolean("detect", false);
    p.contacts.push_back(contact);
  }
  if (p.contacts.empty()) fail("{}: at least one contact joint is required", m.where("contacts"));

  const YamlMap mirror = m.map("mirror");
  mirror.expect_keys({"prefixes", "pairs", "local_flip"});
  if (mirror.has("prefixes")) {
    const auto s = mirror.strings("prefixes");
    if (s.size() % 2 != 0) fail("{}: expected pairs of prefixes [left, right, ...]", mirror.where("prefixes"));
    for (size_t i = 0; i + 1 < s.size(); i += 2) p.mirror_prefixes.emplace_back(s[i], s[i + 1]);
  }
  if (mirror.has("pairs")) {
    const auto s = mirror.strings("pairs");
    if (s.size() % 2 != 0) fail("{}: expected pairs of joint names [a, b, ...]", mirror.where("pairs"));
    for (size_t i = 0; i + 1 < s.size(); i += 2) p.mirror_pairs.emplace_back(s[i], s[i + 1]);
  }
  if (mirror.has("local_flip")) {
    const auto f = mirror.numbers("local_flip", 3);
    for (double v : f) {
      if (v != 1.0 && v != -1.0) fail("{}: entries must be 1 or -1", mirror.where("local_flip"));
    }
    if (f[0] * f[1] * f[2] != 1.0) fail("{}: must be a rotation (an even number of -1)", mirror.where("local_flip"));
    p.mirror_local_flip = Vec3(f[0], f[1], f[2]);
  }

  const YamlMap cd = m.map("contact_detection");
  cd.expect_keys({"speed_mps", "filter_frames"});
  p.contact_speed_mps = static_cast<float>(cd.number("speed_mps", 0.15, 1e-4, 10.0));
  p.contact_filter_frames = cd.integer("filter_frames", 6, 1, 121);
  if (calibrate && cal.swing_speed_mps <= p.contact_speed_mps) {
    fail("{}: {} m/s must exceed contact_detection.speed_mps ({} m/s): a swinging foot moves faster than a planted one",
         cc.where("swing_speed_mps"), cal.swing_speed_mps, p.contact_speed_mps);
  }

  const YamlMap rs = m.map("root_smoothing");
  rs.expect_keys({"position_s", "direction_s"});
  p.root_position_smoothing_s = static_cast<float>(rs.number("position_s", 0.5, 0.0, 10.0));
  p.root_direction_smoothing_s = static_cast<float>(rs.number("direction_s", 1.0, 0.0, 10.0));

  const YamlMap g = m.map("gait_labels");
  g.expect_keys({"idle_below_mps", "run_above_mps", "forward_within_deg", "backward_beyond_deg"});
  p.gait.idle_below_mps = static_cast<float>(g.number("idle_below_mps", 0.3, 0.0, 10.0));
  p.gait.run_above_mps = static_cast<float>(g.number("run_above_mps", 2.6, 0.0, 20.0));
  p.gait.forward_within_deg = static_cast<float>(g.number("forward_within_deg", 45.0, 0.0, 180.0));
  p.gait.backward_beyond_deg = static_cast<float>(g.number("backward_beyond_deg", 135.0, 0.0, 180.0));
  if (p.gait.run_above_mps <= p.gait.idle_below_mps) {
    fail("{}: run_above_mps must exceed idle_below_mps", g.where("run_above_mps"));
  }
  if (p.gait.backward_beyond_deg < p.gait.forward_within_deg) {
    fail("{}: backward_beyond_deg must be at least forward_within_deg", g.where("backward_beyond_deg"));
  }
  return p;
}

SkeletonProfile SkeletonProfile::load(const std::string& name_or_path) {
  const auto& embedded = embedded_profiles();
  const auto it = embedded.find(name_or_path);
  if (it != embedded.end()) {
    return from_yaml(YamlMap::load_string(it->second, "embedded profile '" + name_or_path + "'"));
  }
  if (std::filesystem::exists(name_or_path)) return from_yaml(YamlMap::load_file(name_or_path));
  std::string names;
  for (const auto& kv : embedded) names += (names.empty() ? "" : ", ") + kv.first;
  fail("profile '{}': neither an embedded profile ({}) nor an existing YAML file", name_or_path, names);
}

namespace {

// The local-frame correction C (a diagonal sign matrix with det +1) that makes a
// mirrored pose consistent with the skeleton's offsets: C * o_k = M * o_mirror(k)
// for every joint k, M the reflection of X. Fitted by least squares over the
// four candidates; mirror_clip (clip_ops.h) explains where it enters.
Vec3 fit_local_flip(const Skeleton& s, const std::string& profile) {
  const Vec3 candidates[4] = {Vec3(1, 1, 1), Vec3(-1, 1, -1), Vec3(-1, -1, 1), Vec3(1, -1, -1)};
  const Vec3 reflect(-1, 1, 1);
  float best = std::numeric_limits<float>::max(), total = 0.0f;
  Vec3 best_flip = candidates[0];
  for (const Vec3& c : candidates) {
    float err = 0.0f;
    total = 0.0f;
    for (int k = 0; k < s.num_bones(); ++k) {
      if (s.parents[k] < 0) continue;
      err += (c.cwiseProduct(s.offsets[k]) - reflect.cwiseProduct(s.offsets[s.mirror[k]])).norm();
      total += s.offsets[k].norm();
    }
    if (err < best) {
      best = err;
      best_flip = c;
    }
  }
  if (total > 0.0f && best > 0.1f * total) {
    fail("profile '{}': the skeleton is not left/right symmetric under the mirror map (offset "
         "mismatch {:.1f}% of total bone length); check mirror.prefixes/pairs",
         profile, 100.0f * best / total);
  }
  return best_flip;
}

}  // namespace

void SkeletonProfile::apply(Skeleton& s) const {
  const std::string ctx = "profile '" + name + "' (" + source + ")";
  s.roles = SkeletonRoles{};
  s.roles.hips = s.require(hips, ctx + " roles.hips");
  s.roles.root_position = s.require(root_position, ctx + " roles.root_position");
  s.roles.root_direction = s.require(root_direction, ctx + " roles.root_direction");
  s.roles.root_direction_axis = root_direction_axis;
  s.roles.left_foot = s.require(left_foot, ctx + " roles.left_foot");
  s.roles.right_foot = s.require(right_foot, ctx + " roles.right_foot");
  s.roles.left_toe = s.require(left_toe, ctx + " roles.left_toe");
  s.roles.right_toe = s.require(right_toe, ctx + " roles.right_toe");
  for (const Contact& c : contacts) {
    s.roles.contacts.push_back({s.require(c.joint, ctx + " contacts"), c.height_m, c.detect});
  }

  s.mirror.assign(s.num_bones(), -1);
  for (const auto& pr : mirror_pairs) {
    const int a = s.require(pr.first, ctx + " mirror.pairs");
    const int b = s.require(pr.second, ctx + " mirror.pairs");
    s.mirror[a] = b;
    s.mirror[b] = a;
  }
  for (int j = 0; j < s.num_bones(); ++j) {
    if (s.mirror[j] >= 0) continue;
    const std::string& n = s.names[j];
    for (const auto& pr : mirror_prefixes) {
      for (int side = 0; side < 2 && s.mirror[j] < 0; ++side) {
        const std::string& from = side == 0 ? pr.first : pr.second;
        const std::string& to = side == 0 ? pr.second : pr.first;
        if (n.compare(0, from.size(), from) == 0) {
          const int other = s.find(to + n.substr(from.size()));
          if (other >= 0) s.mirror[j] = other;
        }
      }
    }
    if (s.mirror[j] < 0) s.mirror[j] = j;  // on the midline
  }
  for (int j = 0; j < s.num_bones(); ++j) {
    if (s.mirror[s.mirror[j]] != j) {
      fail("{}: the mirror map is not a pairing: '{}' maps to '{}' which maps to '{}'", ctx,
           shorten(s.names[j]), shorten(s.names[s.mirror[j]]), shorten(s.names[s.mirror[s.mirror[j]]]));
    }
  }
  s.mirror_local_flip = mirror_local_flip ? *mirror_local_flip : fit_local_flip(s, name);
}

}  // namespace trajaug
