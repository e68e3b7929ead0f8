#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "eval/controller_run.h"
#include "eval/reproduce.h"
#include "eval/table1.h"
#include "tests/table1_fixture.h"
#include "motion/bvh.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"
#include "motion/yaml_config.h"
#include "tests/eval/toe_fixture.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::toe_pose;
using test_fixture::toe_skeleton;

// Travels at `speed` along the stick's heading of `delay` frames ago, facing
// it, with the toe always on the ground (under the root, so turning does not
// move it): it skates at exactly `speed` and answers each turn `delay` frames
// late.
class SlidingFollower : public Controller {
 public:
  SlidingFollower(int delay, float speed) : delay_(delay), speed_(speed) {}
  void reset(const Pose& pose) override {
    out_ = pose;
    headings_.clear();
    heading_ = 0.0;
  }
  const Pose& step(const ControlInput& in) override {
    if (in.stick.norm() > 0.2f) heading_ = std::atan2(in.stick.x(), in.stick.z());
    headings_.push_back(heading_);
    const double h = headings_[std::max<int>(0, static_cast<int>(headings_.size()) - 1 - delay_)];
    out_.positions[0] += Vec3(static_cast<float>(std::sin(h)), 0.0f, static_cast<float>(std::cos(h))) * (speed_ / 60.0f);
    out_.rotations[0] = quat_yaw(static_cast<float>(h));
    if (nan_at_ >= 0 && static_cast<int>(headings_.size()) == nan_at_ + 1) out_.positions[1].x() = std::nanf("");
    return out_;
  }
  float fps() const override { return fps_; }
  int nan_at_ = -1;
  float fps_ = 60.0f;

 private:
  int delay_;
  float speed_;
  double heading_ = 0.0;
  std::vector<double> headings_;
  Pose out_;
};

TEST(ControllerRun, ScoresASlidingDelayedFollowerWithItsKnownAnswers) {
  const Skeleton s = toe_skeleton();
  const TestSet set = scripted_test_set("walk");
  SlidingFollower c(18, 1.5f);
  const ControllerRecording rec = run_controller(c, s, toe_pose(), set);
  ASSERT_EQ(rec.frames, set.controls.num_frames());
  EXPECT_TRUE(rec.world_positions[1].isApprox(Vec3(0.0f, 0.02f, 0.0f) + rec.root(0) - Vec3(0.0f, 0.92f, 0.0f), 1e-5f));
  MotionEnvelope envelope;
  envelope.lo = {Vec3::Zero(), Vec3(0.0f, -1.0f, 0.0f)};
  envelope.hi = {Vec3::Zero(), Vec3(0.0f, -0.8f, 0.0f)};
  envelope.max_root_speed_mps = 2.0;
  const FollowReference ref{simulation_root_path(set, SimulationOptions{}, toe_pose()), SimulationOptions{}, envelope, {}};
  const ControllerScore score = score_run(rec, s, set, ref);
  // Eq. (5): the toe is always planted and moves at 1.5 m/s (a little less at
  // the turns' corners, where the central difference cuts them).
  EXPECT_NEAR(score.foot_skating.metres_per_second, 1.5, 0.01);
  EXPECT_NEAR(score.foot_skating.metres_per_frame_30hz, 0.05, 0.0004);
  // Eq. (6): 18 frames = 0.3 s late at every turn.
  EXPECT_EQ(score.responsiveness.completed, score.responsiveness.turns);
  EXPECT_NEAR(score.responsiveness.mean_delay_s, 0.3, 1.5 / 60.0);
  EXPECT_NEAR(score.travelled_m, 1.5 * set.controls.num_frames() / 60.0, 0.05);
  EXPECT_NE(score_json(score).find("\"responsiveness_s\": 0."), std::string::npos) << score_json(score);
  // 1.5 m/s where the simulation walks 1.75 (slowing at its reversals), 0.3 s
  // late at every corner: slow and sluggish, but going where the stick says.
  EXPECT_NEAR(score.follow.travelled_m, score.travelled_m, 1e-5);
  EXPECT_NEAR(score.follow.travelled_m / score.follow.nominal_m, 1.0, 0.2);
  EXPECT_TRUE(score.follow.follows) << score.follow.verdict;
  EXPECT_GT(score.follow.mean_deviation_m, 0.1);
  // No completed turn: null, not a perfect 0.
  ControllerScore none = score;
  none.responsiveness.completed = 0;
  EXPECT_NE(score_json(none).find("\"responsiveness_s\": null"), std::string::npos);
}

TEST(ControllerRun, RefusesADivergingControllerOrAnotherRate) {
  const Skeleton s = toe_skeleton();
  const TestSet set = scripted_test_set("run");
  SlidingFollower nan(0, 1.0f);
  nan.nan_at_ = 100;
  try {
    run_controller(nan, s, toe_pose(), set);
    FAIL() << "a non-finite pose was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 100"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Toe"), std::string::npos) << e.what();
  }
  SlidingFollower slow(0, 1.0f);
  slow.fps_ = 30.0f;
  EXPECT_THROW(run_controller(slow, s, toe_pose(), set), Error);
}

TEST(ControllerRun, SetsRunTogetherGiveEachSetsOwnRunAndItsOwnError) {
  const Skeleton s = toe_skeleton();
  const TestSet run = scripted_test_set("run"), walk = scripted_test_set("walk");
  ASSERT_NE(run.controls.num_frames(), walk.controls.num_frames());  // sets of different lengths
  SlidingFollower a(3, 1.0f), b(7, 2.0f), diverging(0, 1.0f), other_rate(0, 1.0f);
  diverging.nan_at_ = 50;
  other_rate.fps_ = 30.0f;
  const std::vector<ControllerRunResult> together =
      run_controllers({&a, &diverging, &b, &other_rate}, s, toe_pose(), {&run, &run, &walk, &walk});
  ASSERT_EQ(together.size(), 4u);
  SlidingFollower a1(3, 1.0f), b1(7, 2.0f);
  const ControllerRecording ra = run_controller(a1, s, toe_pose(), run);
  const ControllerRecording rb = run_controller(b1, s, toe_pose(), walk);
  EXPECT_TRUE(together[0].error.empty()) << together[0].error;
  EXPECT_TRUE(together[2].error.empty()) << together[2].error;
  EXPECT_EQ(together[0].recording.frames, ra.frames);
  EXPECT_EQ(together[2].recording.frames, rb.frames);
  EXPECT_EQ(together[0].recording.world_positions, ra.world_positions);
  EXPECT_EQ(together[2].recording.world_positions, rb.world_positions);
  EXPECT_EQ(together[2].recording.local_rotations.size(), rb.local_rotations.size());
  // The failures are run_controller's messages, and leave no recording.
  EXPECT_NE(together[1].error.find("frame 50"), std::string::npos) << together[1].error;
  EXPECT_NE(together[3].error.find("30 Hz"), std::string::npos) << together[3].error;
  EXPECT_EQ(together[1].recording.frames, 0);
  EXPECT_THROW(run_controllers({&a}, s, toe_pose(), {&run, &walk}), Error);
  EXPECT_THROW(run_controllers({&a, &a}, s, toe_pose(), {&run, &walk}), Error);  // one controller, two states
}

TEST(ControllerRun, StartPoseAndBvhOfARun) {
  const MotionDatabase db = test_fixture::procedural_database(0.3, 12.0);
  const Pose start = evaluation_start_pose(db);
  EXPECT_EQ(start.num_bones(), db.num_bones);
  EXPECT_TRUE(start.positions[0].isZero());
  EXPECT_TRUE(start.rotations[0].isApprox(Quat::Identity()));
  // A run of a still controller becomes a one-range database that exports.
  test_fixture::Still still;
  const TestSet set = scripted_test_set("walk");
  const ControllerRecording rec = run_controller(still, db.skeleton, start, set);
  const MotionDatabase out = recording_database(rec, db, "still_walk");
  EXPECT_EQ(out.num_frames, set.controls.num_frames());
  const std::string dir = (std::filesystem::temp_directory_path() / ("trajaug_eval_bvh_" + std::to_string(::getpid()))).string();
  const auto files = export_database_bvh(out, dir);
  ASSERT_EQ(files.size(), 1u);
  EXPECT_EQ(read_bvh(files[0]).num_frames, set.controls.num_frames());
  std::filesystem::remove_all(dir);
}

// --- Table 1.

Table1Run scored(const std::string& d, const std::string& c, const std::string& s, uint64_t seed, double fs, double r) {
  return test_fixture::scored_run(d, c, s, seed, fs, r, 3);
}

TEST(Table1, MeanAndStdOverSeedsInEveryFormat) {
  Table1 t;
  t.preset = "configs/x.yaml";
  t.config_hash = fnv1a_hex("x");
  t.version = "test";
  t.seeds = {1, 2};
  t.datasets = {"Original", "TrajAug"};
  t.controllers = {"mann"};
  t.test_sets = {"walk"};
  t.runs = {scored("Original", "mann", "walk", 1, 0.010, 0.50), scored("Original", "mann", "walk", 2, 0.012, 0.70),
            scored("TrajAug", "mann", "walk", 1, 0.008, 0.40), scored("TrajAug", "mann", "walk", 2, 0.008, 0.40)};
  EXPECT_TRUE(t.complete());
  const std::string md = table1_markdown(t);
  EXPECT_NE(md.find("metres per frame at 30 Hz"), std::string::npos);
  EXPECT_NE(md.find("| Original | 0.0110 ± 0.0014 | 0.600 ± 0.141 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| TrajAug | 0.0080 ± 0.0000 | 0.400 ± 0.000 |"), std::string::npos) << md;
  EXPECT_NE(md.find("1 / 4"), std::string::npos) << md;
  const std::string csv = table1_csv(t);
  EXPECT_NE(csv.find("Original,mann,walk,2,0,0.011,"), std::string::npos) << csv;
  const std::string json = table1_json(t);
  EXPECT_NE(json.find("\"format_version\": 3"), std::string::npos);
  EXPECT_NE(json.find("\"seeds\": [1, 2]"), std::string::npos);
  // A failed run leaves its cell short, is listed, and the table is incomplete.
  t.runs[3].ok = false;
  t.runs[3].error = "eval 'walk': frame 9: bone 3 (\"Hips\") is not finite";
  EXPECT_FALSE(t.complete());
  EXPECT_NE(table1_markdown(t).find("Runs without a score"), std::string::npos);
  EXPECT_NE(table1_json(t).find("(\\\"Hips\\\")"), std::string::npos) << table1_json(t);
  // Where each training stage ran: one line when all agree, a list when not.
  Table1Training a;
  a.dataset = "Original";
  a.network = "mann";
  a.seed = 1;
  a.kernels = "cpu A; OpenBLAS Haswell; oneDNN avx2";
  Table1Training b = a;
  b.seed = 2;
  t.training = {a, b};
  EXPECT_NE(table1_markdown(t).find("\nTrained on: cpu A; OpenBLAS Haswell; oneDNN avx2\n"), std::string::npos)
      << table1_markdown(t);
  EXPECT_NE(table1_json(t).find("\"kernels\": \"cpu A; OpenBLAS Haswell; oneDNN avx2\"}"), std::string::npos);
  t.training[1].kernels = "cpu B; OpenBLAS SkylakeX; oneDNN avx512_core";
  t.training.push_back(a);
  t.training.back().kernels.clear();  // a record from before 0.3.4
  const std::string several = table1_markdown(t);
  EXPECT_NE(several.find("Trained on several machines or kernel settings"), std::string::npos) << several;
  EXPECT_NE(several.find("\n- cpu A; OpenBLAS Haswell; oneDNN avx2\n- cpu B; OpenBLAS SkylakeX; oneDNN "
                         "avx512_core\n- not recorded\n"),
            std::string::npos)
      << several;
  EXPECT_NE(table1_json(t).find("\"kernels\": null}"), std::string::npos);
  // A cell with no completed turn has no responsiveness: incomplete too.
  t.runs[3] = scored("TrajAug", "mann", "walk", 2, 0.008, 0.0);
  t.runs[3].score.responsiveness.completed = 0;
  EXPECT_FALSE(t.complete());
}

// The "Distance travelled" and "Datasets" tables of table1.md, and the
// dataset info of table1.json, carry their numbers: the mean travelled
// distance over seeds against the nominal path, and each dataset's frames,
// coverage std (raw and max-normalised) and foot skating.
TEST(Table1, DistanceAndDatasetTablesCarryTheirNumbers) {
  Table1 t;
  t.seeds = {1, 2};
  t.datasets = {"Original", "TrajAug"};
  t.controllers = {"mann", "lmm"};
  t.test_sets = {"walk", "run"};
  auto run = [](const std::string& d, const std::string& c, const std::string& s, uint64_t seed, double travelled,
                double nominal) {
    Table1Run r = scored(d, c, s, seed, 0.01, 0.5);
    r.score.travelled_m = travelled;
    r.score.follow.nominal_m = nominal;
    return r;
  };
  for (const char* d : {"Original", "TrajAug"}) {
    for (const char* c : {"mann", "lmm"}) {
      const double k = std::string(d) == "TrajAug" ? 2.0 : 1.0;
      t.runs.push_back(run(d, c, "walk", 1, 10.0 * k, 40.0));
      t.runs.push_back(run(d, c, "walk", 2, 14.0 * k, 40.0));
      t.runs.push_back(run(d, c, "run", 1, std::string(c) == "lmm" ? 55.0 : 61.0, 90.0));
      t.runs.push_back(run(d, c, "run", 2, std::string(c) == "lmm" ? 57.0 : 61.0, 90.0));
    }
  }
  t.dataset_info = {{"Original", 7200, 0.1234, 0.5678, 0.00413}, {"TrajAug", 21600, 0.2345, 0.6789, 0.00722}};
  const std::string md = table1_markdown(t);
  const std::string distance = md.substr(md.find("## Distance travelled"));
  EXPECT_NE(distance.find("| mann | Original | 12 of 40 | 61 of 90 |\n"), std::string::npos) << distance;
  EXPECT_NE(distance.find("| mann | TrajAug | 24 of 40 | 61 of 90 |\n"), std::string::npos) << distance;
  EXPECT_NE(distance.find("| lmm | Original | 12 of 40 | 56 of 90 |\n"), std::string::npos) << distance;
  const std::string datasets = md.substr(md.find("## Datasets"));
  EXPECT_NE(datasets.find("| Original | 7200 | 0.123 | 0.568 | 0.0041 |\n"), std::string::npos) << datasets;
  EXPECT_NE(datasets.find("| TrajAug | 21600 | 0.234 | 0.679 | 0.0072 |\n"), std::string::npos) << datasets;
  const std::string json = table1_json(t);
  EXPECT_NE(json.find("{\"name\": \"TrajAug\", \"frames\": 21600, \"coverage_std\": 0.2345"), std::string::npos) << json;
  EXPECT_NE(json.find("\"foot_skating_m_per_frame_30hz\": 0.00722}"), std::string::npos) << json;
  // The CSV's nominal and mean travelled columns (14th and 15th).
  EXPECT_NE(table1_csv(t).find("TrajAug,mann,walk,2,0,0.01,0,0.5,0,4,1,2,0,40,24,"), std::string::npos) << table1_csv(t);
}

// The learning curve: runs after a fraction of the budget have their own
// cells (the table's are the full budget's), a curve row in table1.md and
// points in table1.json; the training records are listed in both.
TEST(Table1, BudgetFractionsHaveTheirOwnCellsCurvesAndTrainingRecords) {
  Table1 t;
  t.seeds = {1};
  t.datasets = {"Original"};
  t.controllers = {"mann", "mm"};
  t.test_sets = {"walk", "run"};
  t.budget_fractions = {0.5, 1.0};
  for (double b : {0.5, 1.0}) {
    for (const char* s : {"walk", "run"}) {
      Table1Run r = scored("Original", "mann", s, 1, b == 1.0 ? 0.010 : 0.030, b == 1.0 ? 0.4 : 0.8);
      r.budget = b;
      t.runs.push_back(r);
    }
  }
  t.runs.push_back(scored("Original", "mm", "walk", 1, 0.005, 0.3));
  t.runs.push_back(scored("Original", "mm", "run", 1, 0.005, 0.3));
  t.training.push_back({"Original", "mann", 1, 1.0, 1200, 2.0, 0.9, 0.25, ""});
  ASSERT_EQ(t.cell("Original", "mann", "walk").size(), 1u);
  EXPECT_EQ(t.cell("Original", "mann", "walk")[0]->budget, 1.0);
  EXPECT_EQ(t.cell("Original", "mann", "walk", 0.5)[0]->score.foot_skating.metres_per_frame_30hz, 0.030);
  EXPECT_TRUE(t.complete());
  const std::string md = table1_markdown(t);
  EXPECT_NE(md.find("| Original | 0.0100 | 0.0100 | 0.400 | 0.400 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| mann | Original | 0.0300 / 0.800, 2/2 | 0.0100 / 0.400, 2/2 |"), std::string::npos) << md;
  EXPECT_EQ(md.find("| mm | Original | 0.0050 /"), std::string::npos) << md;  // nothing trained, no curve
  EXPECT_NE(md.find("| Original | mann | 1 | 100% | 1200 | 2 | 0.9 → 0.25 |"), std::string::npos) << md;
  const std::string json = table1_json(t);
  EXPECT_NE(json.find("\"budget_fractions\": [0.5, 1]"), std::string::npos) << json;
  EXPECT_NE(json.find("{\"dataset\": \"Original\", \"controller\": \"mann\", \"test_set\": \"run\", \"budget\": 0.5, "
                      "\"runs\": 1, \"runs_following\": 1, \"foot_skating\": {\"mean\": 0.03"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"network\": \"mann\", \"seed\": 1, \"budget\": 1, \"iterations\": 1200, \"epochs\": 2"),
            std::string::npos)
      << json;
}

TEST(ReproduceSettings, ValidatesAndResolvesPathsAgainstTheConfig) {
  const YamlMap ok = YamlMap::load_string("recorded_walk: ../data/w.bin\nseeds: [3, 4]\ncontrollers: [lmm]\n", "t.yaml");
  const ReproduceSettings s = ReproduceSettings::from_yaml(ok, "/x/configs");
  EXPECT_EQ(s.recorded_walk, "/x/data/w.bin");
  EXPECT_EQ(s.seeds, (std::vector<uint64_t>{3, 4}));
  EXPECT_EQ(s.budget_fractions, (std::vector<double>{0.25, 0.5, 1.0}));
  EXPECT_EQ(ReproduceSettings::from_yaml(YamlMap::load_string("recorded_walk: w.bin\nbudget_fractions: [0.5, 1]\n", "t.yaml"),
                                         "/x")
                .budget_fractions,
            (std::vector<double>{0.5, 1.0}));
  for (const char* bad : {"recorded_walk: a.bin\ncontrollers: [pfnn]\n", "recorded_walk: a.bin\ntest_sets: [jog]\n",
                          "test_sets: [recorded-run]\nrecorded_walk: a.bin\n", "seeds: [one]\nrecorded_walk: a.bin\n",
                          "controllers: [mann]\n", "recorded_walk: a.bin\nsped: 3\n", "recorded_walk: a.bin\nseeds: [2, 2]\n",
                          "recorded_walk: a.bin\ntest_sets: [walk, walk]\n",
                          "recorded_walk: a.bin\nbudget_fractions: [0.5]\n",
                          "recorded_walk: a.bin\nbudget_fractions: [0.5, 0.25, 1]\n",
                          "recorded_walk: a.bin\nbudget_fractions: [0, 1]\n",
                          "recorded_walk: a.bin\nbudget_fractions: [half, 1]\n"}) {
    EXPECT_THROW(ReproduceSettings::from_yaml(YamlMap::load_string(bad, "t.yaml"), "/x"), Error) << bad;
  }
  EXPECT_EQ(fnv1a_hex(""), "cbf29ce484222325");  // FNV-1a 64 offset basis
  EXPECT_EQ(fnv1a_hex("a"), "af63dc4c8601ec8c");
}

}  // namespace
}  // namespace trajaug
