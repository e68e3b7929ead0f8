// The schedule block MANN (`mann:`) and the PAE (`phases:`) share
// (train/train_schedule.h): both sections read every schedule key the same
// way, refuse bad values naming the key and the file, keep their own
// defaults, and keep the resume/cache signatures they had before the block
// existed.

#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "motion/yaml_config.h"
#include "tests/error_of.h"
#include "train/mann_trainer.h"
#include "train/phase_trainer.h"
#include "train/train_schedule.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;

bool same(const TrainSchedule& a, const TrainSchedule& b) {
  return a.epochs == b.epochs && a.iterations == b.iterations && a.batch_size == b.batch_size &&
         a.learning_rate == b.learning_rate && a.weight_decay == b.weight_decay && a.restart_epochs == b.restart_epochs &&
         a.restart_mult == b.restart_mult && a.checkpoint_every == b.checkpoint_every && a.log_every == b.log_every;
}

// A valid value for each schedule key, other than every default.
std::string good_value(const std::string& key) {
  if (key == "learning_rate") return "0.0025";
  if (key == "weight_decay") return "0.125";
  if (key == "restart_mult") return "1.5";
  return "7";
}

TEST(TrainSchedule, BothSectionsReadEveryScheduleKeyAlike) {
  for (const char* key : TrainSchedule::kKeys) {
    SCOPED_TRACE(key);
    const YamlMap m = YamlMap::load_string(fmt::format("{}: {}\n", key, good_value(key)), "t.yaml");
    const MannTrainOptions mann = MannTrainOptions::from_yaml(m, MannTrainOptions{});
    const PhaseOptions pae = PhaseOptions::from_yaml(m, PhaseOptions{});
    EXPECT_TRUE(same(mann.schedule, TrainSchedule::from_yaml(m, MannTrainOptions{}.schedule)));
    EXPECT_TRUE(same(pae.schedule, TrainSchedule::from_yaml(m, PhaseOptions{}.schedule)));
    EXPECT_FALSE(same(mann.schedule, MannTrainOptions{}.schedule)) << "the key changed nothing";
    EXPECT_FALSE(same(pae.schedule, PhaseOptions{}.schedule)) << "the key changed nothing";
  }
}

TEST(TrainSchedule, OutOfRangeValuesAreRefusedNamingTheKeyAndFileInBothSections) {
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"epochs", "0"},         {"iterations", "-1"},      {"batch_size", "0"},
      {"learning_rate", "0"},  {"weight_decay", "2"},     {"restart_epochs", "0"},
      {"restart_mult", "0.5"}, {"checkpoint_every", "0"}, {"log_every", "0"}};
  EXPECT_EQ(bad.size(), std::size(TrainSchedule::kKeys));
  for (const auto& [key, value] : bad) {
    SCOPED_TRACE(key);
    const YamlMap m = YamlMap::load_string(key + ": " + value + "\n", "bad.yaml");
    for (const std::string& e : {error_of([&] { MannTrainOptions::from_yaml(m, MannTrainOptions{}); }),
                                 error_of([&] { PhaseOptions::from_yaml(m, PhaseOptions{}); })}) {
      EXPECT_TRUE(has(e, "bad.yaml") && has(e, "'" + key + "'") && has(e, "out of range")) << e;
    }
  }
}

TEST(TrainSchedule, EachSectionKeepsItsDefaults) {
  const TrainSchedule m = MannTrainOptions{}.schedule, p = PhaseOptions{}.schedule;
  EXPECT_EQ(m.epochs, 250);
  EXPECT_EQ(m.learning_rate, 1e-3f);
  EXPECT_EQ(m.checkpoint_every, 5000);
  EXPECT_EQ(m.log_every, 100);
  EXPECT_EQ(p.epochs, 30);
  EXPECT_EQ(p.learning_rate, 1e-4f);
  EXPECT_EQ(p.checkpoint_every, 1000);
  EXPECT_EQ(p.log_every, 50);
  for (const TrainSchedule& s : {m, p}) {
    EXPECT_EQ(s.iterations, 0);
    EXPECT_EQ(s.batch_size, 32);
    EXPECT_EQ(s.weight_decay, 1e-4f);
    EXPECT_EQ(s.restart_epochs, 10);
    EXPECT_EQ(s.restart_mult, 2.0f);
  }
}

// One test per rule of validate() (schedules filled in code): the message
// names the section and the key.
TEST(TrainSchedule, ValidateNamesTheKeyOfEachUnusableValue) {
  struct Rule {
    const char* key;
    void (*spoil)(TrainSchedule&);
  };
  const Rule rules[] = {
      {"epochs", [](TrainSchedule& s) { s.epochs = 0; }},
      {"iterations", [](TrainSchedule& s) { s.iterations = -3; }},
      {"batch_size", [](TrainSchedule& s) { s.batch_size = 0; }},
      {"learning_rate", [](TrainSchedule& s) { s.learning_rate = 0.0f; }},
      {"learning_rate", [](TrainSchedule& s) { s.learning_rate = INFINITY; }},
      {"weight_decay", [](TrainSchedule& s) { s.weight_decay = -0.1f; }},
      {"weight_decay", [](TrainSchedule& s) { s.weight_decay = NAN; }},
      {"restart_epochs", [](TrainSchedule& s) { s.restart_epochs = 0; }},
      {"restart_mult", [](TrainSchedule& s) { s.restart_mult = 0.5f; }},
      {"checkpoint_every", [](TrainSchedule& s) { s.checkpoint_every = 0; }},
      {"log_every", [](TrainSchedule& s) { s.log_every = 0; }},
  };
  EXPECT_NO_THROW(TrainSchedule{}.validate("x"));
  for (const Rule& r : rules) {
    SCOPED_TRACE(r.key);
    MannTrainOptions mann;
    r.spoil(mann.schedule);
    const std::string e = error_of([&] { mann.validate(); });
    EXPECT_TRUE(has(e, "mann: ") && has(e, r.key)) << e;
    PhaseOptions pae;
    r.spoil(pae.schedule);
    const std::string f = error_of([&] { pae.validate(); });
    EXPECT_TRUE(has(f, "phases: ") && has(f, r.key)) << f;
  }
}

TEST(TrainSchedule, EpochsWithWarmRestartsOrOneDecayOverAnIterationBudget) {
  TrainSchedule s;
  s.epochs = 5;
  s.restart_epochs = 2;
  s.restart_mult = 3.0f;
  s.learning_rate = 1e-3f;
  const int64_t per_epoch = 7;
  EXPECT_EQ(s.total_iterations(per_epoch), 35);
  EXPECT_EQ(s.first_period(per_epoch), 14);
  EXPECT_EQ(s.period_mult(), 3.0f);
  // Restarts at steps 14 and 14 + 42.
  EXPECT_EQ(s.learning_rate_at(0, per_epoch), 1e-3f);
  EXPECT_EQ(s.learning_rate_at(14, per_epoch), 1e-3f);
  EXPECT_LT(s.learning_rate_at(13, per_epoch), 1e-4f);
  EXPECT_EQ(s.learning_rate_at(56, per_epoch), 1e-3f);
  for (int64_t step : {0, 5, 13, 14, 30, 55, 56, 100}) {
    EXPECT_EQ(s.learning_rate_at(step, per_epoch), cosine_restart_lr(1e-3f, step, 14, 3.0f)) << step;
  }
  s.iterations = 40;  // a budget: one decay over the whole run, no restart
  EXPECT_EQ(s.total_iterations(per_epoch), 40);
  EXPECT_EQ(s.first_period(per_epoch), 40);
  EXPECT_EQ(s.period_mult(), 1.0f);
  EXPECT_NEAR(s.learning_rate_at(20, per_epoch), 0.5e-3f, 1e-9f);
  EXPECT_GT(s.learning_rate_at(39, per_epoch), 0.0f);
  EXPECT_LT(s.learning_rate_at(39, per_epoch), 1e-5f);
}

// Fractional epochs: the nearest whole batch, at least one; the same rule for
// the restart period.
TEST(TrainSchedule, FractionalEpochsRoundToWholeBatches) {
  TrainSchedule s;
  s.epochs = 0.5;
  s.restart_epochs = 0.25;
  EXPECT_EQ(s.total_iterations(7), 4);  // 3.5 -> 4
  EXPECT_EQ(s.first_period(7), 2);      // 1.75 -> 2
  EXPECT_EQ(s.total_iterations(1000), 500);
  s.epochs = 0.001;
  EXPECT_EQ(s.total_iterations(7), 1);
  s.validate("mann");
  s.epochs = 0.0005;
  EXPECT_THROW(s.validate("mann"), Error);
  const YamlMap m = YamlMap::load_string("epochs: 1.5\nrestart_epochs: 1.5\n", "t.yaml");
  const TrainSchedule r = TrainSchedule::from_yaml(m, TrainSchedule{});
  EXPECT_EQ(r.epochs, 1.5);
  EXPECT_EQ(r.restart_epochs, 1.5);
}

// The signatures that key the resume checks and the stage cache, as the
// options gave them before the shared block (recorded from that build).
TEST(TrainSchedule, SignaturesAreThoseOfTheOptionsBeforeTheSharedBlock) {
  EXPECT_EQ(MannTrainOptions{}.signature(),
            "mann experts=8 gating=128 hidden=[512,512] dropout=0x1.333334p-2 batch=32 lr=0x1.0624dep-10 "
            "wd=0x1.a36e2ep-14 restart=10 mult=0x1p+1 fs=0x1.99999ap-4 bl=0x1.0624dep-10 seed=1234 iterations=0 "
            "noise=[0x1.99999ap-5,0x1.333334p-2,0x0p+0] rollout=4");
  EXPECT_EQ(PhaseOptions{}.signature(),
            "pae channels=5 window=0x1p+1 sample_fps=0x1.ep+4 batch=32 lr=0x1.a36e2ep-14 wd=0x1.a36e2ep-14 restart=10 "
            "mult=0x1p+1 seed=1234 iterations=0");
  const YamlMap config = YamlMap::load_string(
      "mann:\n  width: 128\n  epochs: 6\n  iterations: 300\n  restart_epochs: 6\n  log_every: 20\n"
      "  checkpoint_every: 1000\n  learning_rate: 0.002\n  weight_decay: 0.0005\n  restart_mult: 1.5\n"
      "  batch_size: 16\n"
      "phases:\n  epochs: 3\n  iterations: 300\n  restart_epochs: 3\n  learning_rate: 0.001\n  log_every: 20\n"
      "  batch_size: 64\n  weight_decay: 0.001\n  restart_mult: 3\n",
      "t.yaml");
  EXPECT_EQ(MannTrainOptions::from_yaml(config.map("mann"), MannTrainOptions{}).signature(),
            "mann experts=8 gating=128 hidden=[128,128] dropout=0x1.333334p-2 batch=16 lr=0x1.0624dep-9 "
            "wd=0x1.0624dep-11 restart=6 mult=0x1.8p+0 fs=0x1.99999ap-4 bl=0x1.0624dep-10 seed=1234 iterations=300 "
            "noise=[0x1.99999ap-5,0x1.333334p-2,0x0p+0] rollout=4");
  EXPECT_EQ(PhaseOptions::from_yaml(config.map("phases"), PhaseOptions{}).signature(),
            "pae channels=5 window=0x1p+1 sample_fps=0x1.ep+4 batch=64 lr=0x1.0624dep-10 wd=0x1.0624dep-10 restart=3 "
            "mult=0x1.8p+1 seed=1234 iterations=300");
}

}  // namespace
}  // namespace trajaug
