#include "motion/yaml_config.h"

#include <charconv>
#include <cmath>

#include <yaml-cpp/depthguard.h>

#include "motion/error.h"

namespace trajaug {

namespace {
std::string join_path(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
}  // namespace

YamlMap YamlMap::load_file(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    fail("{}: cannot open the YAML file", path);
  } catch (const YAML::DeepRecursion& e) {  // its own message says "bad file"
    fail("{}: line {}: YAML nested {} levels deep; expected a config of a few levels", path, e.mark.line + 1,
         e.depth());
  } catch (const YAML::Exception& e) {
    fail("{}: line {}: YAML syntax error: {}", path, e.mark.line + 1, e.msg);
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) fail("{}: expected a mapping of keys at the top level", path);
  return YamlMap(root, path, "");
}

YamlMap YamlMap::load_string(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::DeepRecursion& e) {
    fail("{}: line {}: YAML nested {} levels deep; expected a config of a few levels", source, e.mark.line + 1,
         e.depth());
  } catch (const YAML::Exception& e) {
    fail("{}: line {}: YAML syntax error: {}", source, e.mark.line + 1, e.msg);
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) fail("{}: expected a mapping of keys at the top level", source);
  return YamlMap(root, source, "");
}

YamlMap::YamlMap(YAML::Node node, std::string source, std::string path)
    : node_(std::move(node)), source_(std::move(source)), path_(std::move(path)) {}

std::string YamlMap::dump() const { return node_ ? YAML::Dump(node_) : std::string(); }

std::string YamlMap::where(const std::string& key) const {
  const std::string full = join_path(path_, key);
  YAML::Node n = node_[key];
  const YAML::Mark mark = n.IsDefined() ? n.Mark() : node_.Mark();
  if (mark.line < 0) return fmt::format("{}: key '{}'", source_, full);  // a section absent from the file
  return fmt::format("{}: key '{}' (line {})", source_, full, mark.line + 1);
}

bool YamlMap::has(const std::string& key) const { return node_[key].IsDefined() && !node_[key].IsNull(); }

YAML::Node YamlMap::get(const std::string& key) const { return node_[key]; }

void YamlMap::expect_keys(std::initializer_list<const char*> allowed) const {
  std::vector<std::pair<std::string, int>> seen;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (!it->first.IsScalar()) {
      fail("{}: line {}: a key of '{}' is not a plain name", source_, it->first.Mark().line + 1,
           path_.empty() ? "(top level)" : path_);
    }
    const std::string key = it->first.Scalar();
    const int line = it->first.Mark().line + 1;
    for (const auto& [k, l] : seen) {
      if (k == key) fail("{}: line {}: key '{}' repeats (first on line {})", source_, line, join_path(path_, key), l);
    }
    seen.emplace_back(key, line);
    bool ok = false;
    for (const char* a : allowed) ok = ok || key == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail("{}: line {}: unknown key '{}'; expected one of: {}", source_,
           it->first.Mark().line + 1, join_path(path_, key), list);
    }
  }
}

YamlMap YamlMap::map(const std::string& key) const {
  YAML::Node n = get(key);
  if (!n.IsDefined() || n.IsNull()) return YamlMap(YAML::Node(YAML::NodeType::Map), source_, join_path(path_, key));
  if (!n.IsMap()) fail("{}: expected a mapping", where(key));
  return YamlMap(n, source_, join_path(path_, key));
}

std::vector<YamlMap> YamlMap::maps(const std::string& key) const {
  YAML::Node n = get(key);
  std::vector<YamlMap> out;
  if (!n.IsDefined() || n.IsNull()) return out;
  if (!n.IsSequence()) fail("{}: expected a list", where(key));
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) fail("{}: item {} should be a mapping", where(key), i);
    out.emplace_back(n[i], source_, fmt::format("{}[{}]", join_path(path_, key), i));
  }
  return out;
}

double YamlMap::to_number(const YAML::Node& n, const std::string& key) const {
  if (!n.IsScalar()) fail("{}: expected a number", where(key));
  const std::string s = n.Scalar();
  if (n.Tag() == "!") fail("{}: expected a number, found the quoted string \"{}\"", where(key), s);
  double v = 0.0;
  const char* end = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || ptr != end || !std::isfinite(v)) {
    fail("{}: expected a finite number, found '{}'", where(key), s);
  }
  return v;
}

double YamlMap::number(const std::string& key, double fallback, double lo, double hi) const {
  if (!has(key)) return fallback;
  return required_number(key, lo, hi);
}

double YamlMap::required_number(const std::string& key, double lo, double hi) const {
  if (!has(key)) fail("{}: required key is missing", where(key));
  const double v = to_number(get(key), key);
  if (v < lo || v > hi) fail("{}: value {} is out of range [{}, {}]", where(key), v, lo, hi);
  return v;
}

int YamlMap::integer(const std::string& key, int fallback, int lo, int hi) const {
  return static_cast<int>(integer64(key, fallback, lo, hi));
}

int64_t YamlMap::integer64(const std::string& key, int64_t fallback, int64_t lo, int64_t hi) const {
  if (!has(key)) return fallback;
  const YAML::Node n = get(key);
  if (!n.IsScalar() || n.Tag() == "!") fail("{}: expected an integer", where(key));
  const std::string s = n.Scalar();
  int64_t v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || p != s.data() + s.size()) fail("{}: expected an integer, found '{}'", where(key), s);
  if (v < lo || v > hi) fail("{}: value {} is out of range [{}, {}]", where(key), v, lo, hi);
  return v;
}

bool YamlMap::boolean(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  const std::string s = get(key).IsScalar() && get(key).Tag() != "!" ? get(key).Scalar() : "";
  if (s == "true") return true;
  if (s == "false") return false;
  fail("{}: expected true or false, found '{}'", where(key), s);
}

std::string YamlMap::string(const std::string& key, const std::string& fallback) const {
  if (!has(key)) return fallback;
  return required_string(key);
}

std::string YamlMap::required_string(const std::string& key) const {
  YAML::Node n = get(key);
  if (!n.IsDefined() || n.IsNull()) fail("{}: required key is missing", where(key));
  if (!n.IsScalar()) fail("{}: expected a string", where(key));
  return n.Scalar();
}

std::vector<double> YamlMap::numbers(const std::string& key, size_t count) const {
  YAML::Node n = get(key);
  if (!n.IsDefined() || !n.IsSequence() || n.size() != count) {
    fail("{}: expected a list of {} numbers", where(key), count);
  }
  std::vector<double> out;
  for (size_t i = 0; i < count; ++i) out.push_back(to_number(n[i], key));
  return out;
}

std::vector<std::string> YamlMap::strings(const std::string& key) const {
  YAML::Node n = get(key);
  if (!n.IsDefined() || !n.IsSequence()) fail("{}: expected a list of strings", where(key));
  std::vector<std::string> out;
  for (size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsScalar()) fail("{}: item {} should be a string", where(key), i);
    out.push_back(n[i].Scalar());
  }
  return out;
}

}  // namespace trajaug
