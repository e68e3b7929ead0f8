#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

std::string error_of(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Yaml, UnknownKeyNamesKeyLineAndFile) {
  const YamlMap m = YamlMap::load_string("a: 1\nbee: 2\n", "c.yaml");
  const std::string e = error_of([&] { m.expect_keys({"a", "b"}); });
  EXPECT_NE(e.find("c.yaml: line 2"), std::string::npos) << e;
  EXPECT_NE(e.find("'bee'"), std::string::npos) << e;
}

TEST(Yaml, RepeatedKeyIsRefused) {
  const YamlMap m = YamlMap::load_string("import:\n  fps: 30\n  fps: 120\n", "c.yaml");
  const std::string e = error_of([&] { m.map("import").expect_keys({"fps"}); });
  EXPECT_NE(e.find("repeats"), std::string::npos) << e;
  EXPECT_NE(e.find("import.fps"), std::string::npos) << e;
}

TEST(Yaml, NonScalarKeyIsAnErrorNotACrash) {
  const YamlMap m = YamlMap::load_string("import: {[a, b]: 1}\n", "c.yaml");
  const std::string e = error_of([&] { m.map("import").expect_keys({"fps"}); });
  EXPECT_NE(e.find("not a plain name"), std::string::npos) << e;
}

TEST(Yaml, NumbersAreStrict) {
  const YamlMap m = YamlMap::load_string("q: \"60\"\nx: 6o\nn: .nan\nf: 1.5\nbig: 99\nb: \"true\"\n", "c.yaml");
  EXPECT_NE(error_of([&] { m.number("q", 0, 0, 100); }).find("quoted"), std::string::npos);
  EXPECT_NE(error_of([&] { m.number("x", 0, 0, 100); }).find("finite number"), std::string::npos);
  EXPECT_NE(error_of([&] { m.number("n", 0, 0, 100); }).find("finite number"), std::string::npos);
  EXPECT_NE(error_of([&] { m.integer("f", 0, 0, 100); }).find("integer"), std::string::npos);
  EXPECT_NE(error_of([&] { m.integer("big", 0, 0, 10); }).find("out of range"), std::string::npos);
  EXPECT_NE(error_of([&] { m.boolean("b", false); }).find("true or false"), std::string::npos);
  EXPECT_EQ(m.integer64("big", 0, 0, 100), 99);
  EXPECT_DOUBLE_EQ(m.number("f", 0, 0, 100), 1.5);
  EXPECT_DOUBLE_EQ(m.number("absent", 7.0, 0, 100), 7.0);
}

TEST(Yaml, MissingKeyOfAnAbsentSectionHasNoBogusLine) {
  const YamlMap m = YamlMap::load_string("name: x\n", "p.yaml");
  const std::string e = error_of([&] { m.map("roles").required_string("hips"); });
  EXPECT_NE(e.find("roles.hips"), std::string::npos) << e;
  EXPECT_EQ(e.find("line 0"), std::string::npos) << e;
}

TEST(Yaml, SyntaxErrorNamesFileAndLine) {
  const std::string e = error_of([] { YamlMap::load_string("a: [1, 2\nb: 3\n", "bad.yaml"); });
  EXPECT_NE(e.find("bad.yaml: line"), std::string::npos) << e;
}

// yaml-cpp's own message for this is "bad file".
TEST(Yaml, DeepNestingSaysSoAndNamesTheFile) {
  const std::string deep = "import:\n  fps: " + std::string(3000, '[') + std::string(3000, ']') + "\n";
  const std::string path =
      (std::filesystem::temp_directory_path() / ("trajaug_deep_" + std::to_string(::getpid()) + ".yaml")).string();
  std::ofstream(path) << deep;
  for (int from_file = 0; from_file < 2; ++from_file) {
    try {
      if (from_file) {
        YamlMap::load_file(path);
      } else {
        YamlMap::load_string(deep, "deep.yaml");
      }
      ADD_FAILURE() << "expected trajaug::Error";
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(from_file ? path : "deep.yaml"), std::string::npos) << msg;
      EXPECT_NE(msg.find("nested"), std::string::npos) << msg;
      EXPECT_EQ(msg.find("bad file"), std::string::npos) << msg;
    }
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace trajaug
