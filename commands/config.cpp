#include "commands/config.h"

#include <charconv>
#include <filesystem>
#include <sstream>

#include "commands/commands.h"
#include "motion/error.h"

namespace trajaug {

Config Config::load(const std::string& path) {
  Config c;
  c.path = path;
  if (!path.empty()) {
    c.yaml = YamlMap::load_file(path);
    c.yaml.expect_keys({"import", "synth", "controls", "motion_matching", "augment", "lmm", "phases", "mann",
                        "mann_controller", "reproduce"});
  }
  const YamlMap& m = c.yaml;
  c.mann_controller = MannControllerOptions::from_yaml(m.map("mann_controller"), MannControllerOptions{});
  if (m.has("reproduce")) {
    c.reproduce = ReproduceSettings::from_yaml(m.map("reproduce"), std::filesystem::path(path).parent_path().string());
  }
  c.mann = MannTrainOptions::from_yaml(m.map("mann"), MannTrainOptions{});
  c.phases = PhaseOptions::from_yaml(m.map("phases"), PhaseOptions{});
  c.import = ImportOptions::from_yaml(m.map("import"), ImportOptions{});
  c.lmm = LmmTrainOptions::from_yaml(m.map("lmm"), LmmTrainOptions{});
  c.synth = SynthOptions::from_yaml(m.map("synth"), SynthOptions{});
  c.augment = augment_options_from_config(m);
  c.controls = ControlOptions::from_yaml(m.map("controls"), ControlOptions{});
  c.motion_matching = MotionMatchingOptions::from_yaml(m.map("motion_matching"), {});
  return c;
}

std::string Config::section_text(const std::string& name) const { return name + ":\n" + yaml.map(name).dump(); }

std::vector<uint64_t> parse_seeds(const std::string& text) {
  std::vector<uint64_t> out;
  if (text.empty()) return out;
  if (text.back() == ',') fail("--seeds '{}': a trailing comma; expected e.g. 1,2,3", text);
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    uint64_t v = 0;
    const auto r = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || r.ec != std::errc() || r.ptr != item.data() + item.size()) {
      fail("--seeds '{}': expected comma-separated unsigned integers such as 1,2,3; found '{}'", text, item);
    }
    out.push_back(v);
  }
  return out;
}

}  // namespace trajaug
