#pragma once
// Strict YAML access for configs and skeleton profiles. Every lookup names the
// file, the key path and the line in its error; unknown keys are errors
// (`expect_keys`), numbers are range-checked, so a typo never passes silently.

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace trajaug {

class YamlMap {
 public:
  // Parses a file or a string; the top level must be a mapping (an empty
  // document counts as an empty mapping). Throws Error on a syntax error.
  static YamlMap load_file(const std::string& path);
  static YamlMap load_string(const std::string& text, const std::string& source);

  YamlMap(YAML::Node node, std::string source, std::string path);

  bool has(const std::string& key) const;
  // Throws if a key is not in `allowed`, is repeated, or is not a plain string.
  void expect_keys(std::initializer_list<const char*> allowed) const;

  YamlMap map(const std::string& key) const;  // the key must hold a mapping
  std::vector<YamlMap> maps(const std::string& key) const;  // a list of mappings
  double number(const std::string& key, double fallback, double lo, double hi) const;
  double required_number(const std::string& key, double lo, double hi) const;
  int integer(const std::string& key, int fallback, int lo, int hi) const;
  int64_t integer64(const std::string& key, int64_t fallback, int64_t lo, int64_t hi) const;
  bool boolean(const std::string& key, bool fallback) const;
  std::string string(const std::string& key, const std::string& fallback) const;
  std::string required_string(const std::string& key) const;
  std::vector<double> numbers(const std::string& key, size_t count) const;  // required
  std::vector<std::string> strings(const std::string& key) const;          // required list

  const std::string& source() const { return source_; }
  // The mapping as YAML text (keys in file order): what a cache key hashes.
  std::string dump() const;
  // "file: key 'a.b' (line N)" for error messages.
  std::string where(const std::string& key) const;

 private:
  YAML::Node get(const std::string& key) const;
  double to_number(const YAML::Node& n, const std::string& key) const;

  YAML::Node node_;
  std::string source_;
  std::string path_;
};

}  // namespace trajaug
