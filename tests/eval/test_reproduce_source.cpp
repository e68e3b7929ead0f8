#include <gtest/gtest.h>

#include <string>

#include "eval/reproduce.h"
#include "motion/error.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

// reproduce.source picks the embedded source; lmm-reference needs its nets.
const std::string kBase = "seeds: [1]\nrecorded_walk: x.bin\n";

ReproduceSettings parse(const std::string& extra) {
  return ReproduceSettings::from_yaml(YamlMap::load_string(kBase + extra, "cfg.yaml"), "/base");
}

std::string error_of(const std::string& extra) {
  try {
    parse(extra);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ReproduceSource, DefaultsToTheProceduralCapture) {
  const ReproduceSettings s = parse("");
  EXPECT_EQ(s.source, "procedural");
  EXPECT_TRUE(s.lmm_reference.empty());
}

TEST(ReproduceSource, LmmReferenceReadsItsNetsFolderAndCaptureOptions) {
  const ReproduceSettings s = parse(
      "source: lmm-reference\nlmm_reference: ../nets\n"
      "lmm_capture: {minutes: 3, takes: 2, direction_bias: 0.5, seed: 4, foot_lock: true}\n");
  EXPECT_EQ(s.source, "lmm-reference");
  EXPECT_EQ(s.lmm_reference, "/nets");  // relative to the config's folder
  EXPECT_DOUBLE_EQ(s.lmm_capture.minutes, 3.0);
  EXPECT_EQ(s.lmm_capture.takes, 2);
  EXPECT_DOUBLE_EQ(s.lmm_capture.direction_bias, 0.5);
  EXPECT_EQ(s.lmm_capture.seed, 4u);
  EXPECT_TRUE(s.lmm_capture.foot_lock);
}

TEST(ReproduceSource, BadSourcesAreRefused) {
  std::string msg = error_of("source: mocap\n");
  EXPECT_NE(msg.find("unknown source 'mocap'"), std::string::npos) << msg;
  msg = error_of("source: lmm-reference\n");
  EXPECT_NE(msg.find("lmm_reference: DIR"), std::string::npos) << msg;
  msg = error_of("source: lmm-reference\nlmm_reference: n\nlmm_capture: {direction_bais: 1}\n");
  EXPECT_NE(msg.find("direction_bais"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cfg.yaml"), std::string::npos) << msg;
  msg = error_of("lmm_capture: {minutes: 0.2, takes: 10}\n");
  EXPECT_NE(msg.find("per take"), std::string::npos) << msg;
}

}  // namespace
}  // namespace trajaug
