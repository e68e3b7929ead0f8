#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "augment/coverage_target.h"
#include "control/control_generator.h"
#include "motion/error.h"
#include "motion/math.h"
#include "motion/yaml_config.h"

namespace trajaug {
namespace {

// A one-bone database: one range per (heading, gait), a straight line at
// `speed_mps` in direction `heading_deg` relative to a facing turned by 30 deg.
MotionDatabase lines(const std::vector<double>& headings_deg, GaitSpeed gait, int frames_per_range = 120,
                     float speed_mps = 1.5f) {
  MotionDatabase db;
  db.fps = 60.0f;
  db.num_bones = 1;
  const Quat facing = quat_yaw(static_cast<float>(30.0 * kDegToRad));
  for (size_t r = 0; r < headings_deg.size(); ++r) {
    const Vec3 dir = facing * (quat_yaw(static_cast<float>(headings_deg[r] * kDegToRad)) * Vec3::UnitZ());
    ClipRange range;
    range.start = db.num_frames;
    for (int f = 0; f < frames_per_range; ++f) {
      db.bone_positions.push_back(Vec3(100.0f * r, 0.0f, 0.0f) + dir * (speed_mps * f / db.fps));
      db.bone_rotations.push_back(facing);
      db.gait_speed.push_back(gait);
      db.gait_direction.push_back(GaitDirection::kForward);
      ++db.num_frames;
    }
    range.stop = db.num_frames;
    range.source = "line" + std::to_string(r);
    db.ranges.push_back(range);
  }
  return db;
}

TEST(CoverageTarget, FramesLandInTheirGaitAndSector) {
  CoverageTargetOptions o;  // 12 sectors of 30 degrees, sector 3 = left, 6 = behind, 9 = right
  const MotionDatabase db = lines({0.0, 92.0, 178.0, -88.0, 40.0}, GaitSpeed::kWalk);
  const GaitDirectionHistogram h = measure_gait_directions(db, o);
  const double per_range = 120 - 60;  // frames with 1 s of future
  EXPECT_DOUBLE_EQ(h.total(), 5 * per_range);
  EXPECT_DOUBLE_EQ(h.counts[GaitDirectionHistogram::cell(1, 0, 12)], per_range);
  EXPECT_DOUBLE_EQ(h.counts[GaitDirectionHistogram::cell(1, 3, 12)], per_range);
  EXPECT_DOUBLE_EQ(h.counts[GaitDirectionHistogram::cell(1, 6, 12)], per_range);
  EXPECT_DOUBLE_EQ(h.counts[GaitDirectionHistogram::cell(1, 9, 12)], per_range);
  EXPECT_DOUBLE_EQ(h.counts[GaitDirectionHistogram::cell(1, 1, 12)], per_range);  // 40 deg: sector 1 (15..45)
  EXPECT_DOUBLE_EQ(h.gait_total(2), 0.0);
  // Run frames go to the run cells; idle labels and standing frames to idle.
  const GaitDirectionHistogram r = measure_gait_directions(lines({180.0}, GaitSpeed::kRun), o);
  EXPECT_DOUBLE_EQ(r.counts[GaitDirectionHistogram::cell(2, 6, 12)], per_range);
  EXPECT_DOUBLE_EQ(measure_gait_directions(lines({0.0}, GaitSpeed::kIdle), o).counts[0], per_range);
  EXPECT_DOUBLE_EQ(measure_gait_directions(lines({0.0}, GaitSpeed::kWalk, 120, 0.01f), o).counts[0], per_range);
  // Nothing with a second of future: a clear error.
  EXPECT_THROW(measure_gait_directions(lines({0.0}, GaitSpeed::kWalk, 40), o), Error);
}

TEST(CoverageTarget, WaterFillingFillsWhatTheSourceLacks) {
  CoverageTargetOptions o;
  o.direction_bins = 4;
  o.gait_shares[0] = 0.0;
  o.gait_shares[1] = 1.0;
  o.gait_shares[2] = 0.0;
  GaitDirectionHistogram src;
  src.bins = 4;
  src.counts = {0, 700, 100, 0, 200, 0, 0, 0, 0};  // walk: ahead 700, left 100, behind 0, right 200
  const CoveragePlan p = plan_coverage(src, 1000.0, true, o);
  // Level lambda * 1/4 with 1000 frames to add: behind 0 -> L, left 100 -> L,
  // right 200 -> L; 3 L - 300 = 1000 -> L = 433.3; ahead (700) is above it: 0.
  EXPECT_NEAR(p.synthesized[1], 0.0, 1e-6);
  EXPECT_NEAR(p.synthesized[2], 433.333 - 100, 1e-2);
  EXPECT_NEAR(p.synthesized[3], 433.333, 1e-2);
  EXPECT_NEAR(p.synthesized[4], 433.333 - 200, 1e-2);
  double sum = 0.0, weights = 0.0;
  for (size_t c = 0; c < p.synthesized.size(); ++c) sum += p.synthesized[c], weights += p.window_weights[c];
  EXPECT_NEAR(sum, 1000.0, 1e-6);
  EXPECT_NEAR(weights, 1.0, 1e-12);
  for (int c : {0, 5, 6, 7, 8}) EXPECT_EQ(p.synthesized[c], 0.0) << c;  // no share: nothing
  // Without the source in the output the plan is the target itself.
  const CoveragePlan alone = plan_coverage(src, 1000.0, false, o);
  for (int s = 0; s < 4; ++s) EXPECT_NEAR(alone.synthesized[1 + s], 250.0, 1e-6);
  // Enough frames to drown the surplus: every cell reaches the level.
  const CoveragePlan big = plan_coverage(src, 100000.0, true, o);
  EXPECT_NEAR(big.synthesized[1] + 700, big.synthesized[3], 1e-3);
  EXPECT_THROW(plan_coverage(src, 0.0, true, o), Error);
}

TEST(CoverageTarget, GaitSharesSplitIdleWalkAndRun) {
  CoverageTargetOptions o;  // idle 0.1, walk 0.45, run 0.45
  GaitDirectionHistogram src;
  src.bins = o.direction_bins;
  src.counts.assign(src.num_cells(), 0.0);
  const CoveragePlan p = plan_coverage(src, 10000.0, true, o);
  EXPECT_NEAR(p.synthesized[0], 1000.0, 1e-6);
  double walk = 0.0, run = 0.0;
  for (int s = 0; s < o.direction_bins; ++s) {
    walk += p.synthesized[GaitDirectionHistogram::cell(1, s, o.direction_bins)];
    run += p.synthesized[GaitDirectionHistogram::cell(2, s, o.direction_bins)];
  }
  EXPECT_NEAR(walk, 4500.0, 1e-6);
  EXPECT_NEAR(run, 4500.0, 1e-6);
}

TEST(CoverageTarget, OptionsComeFromYamlWithTheirErrors) {
  const auto load = [](const std::string& text) {
    return CoverageTargetOptions::from_yaml(YamlMap::load_string(text, "t.yaml"), CoverageTargetOptions{});
  };
  const CoverageTargetOptions o = load("direction_bins: 8\ngait_shares: {idle: 0, walk: 1, run: 3}\nhorizon_s: 0.5\n");
  EXPECT_EQ(o.direction_bins, 8);
  EXPECT_EQ(o.gait_shares[2], 3.0);
  EXPECT_EQ(o.horizon_s, 0.5);
  auto error = [&](const std::string& text) {
    try {
      load(text);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error("direction_bins: 0\n").find("direction_bins"), std::string::npos);
  EXPECT_NE(error("gait_shares: {idle: 0, walk: 0, run: 0}\n").find("all zero"), std::string::npos);
  EXPECT_NE(error("gait_shares: {trot: 1}\n").find("trot"), std::string::npos);
  EXPECT_NE(error("bins: 3\n").find("bins"), std::string::npos);
}

// Cell mode of the generator: a window asks for its sector's direction of
// travel relative to the facing, at every frame it moves.
TEST(CoverageTarget, CellWindowsTravelAtTheirDirectionToTheFacing) {
  for (int sector : {0, 2, 3, 6, 9}) {
    ControlOptions co;
    co.seed = 3;
    co.total_frames = 4000;
    co.direction_bins = 12;
    co.cell_weights.assign(1 + 2 * 12, 0.0);
    co.cell_weights[GaitDirectionHistogram::cell(1, sector, 12)] = 1.0;
    const GeneratedControls g = generate_controls_detailed(co);
    int moving = 0;
    double worst = 0.0;
    for (const ControlInput& in : g.trajectory.inputs) {
      if (in.stick.norm() < 0.2f) continue;
      ++moving;
      ASSERT_EQ(in.gait, ControlGait::kWalk);
      ASSERT_EQ(in.style, sector == 0 ? ControlStyle::kForward : ControlStyle::kStrafe);
      // Angle of the stick (travel) relative to the facing, + = to the facing's left.
      const Vec3 f = in.facing, d = in.stick.normalized();
      const Vec3 left(f.z(), 0.0f, -f.x());
      const double angle = std::atan2(d.dot(left), d.dot(f)) * 180.0 / kPi;
      double off = angle - 30.0 * sector;
      off = std::remainder(off, 360.0);
      worst = std::max(worst, std::abs(off));
    }
    EXPECT_GT(moving, 3000) << sector;
    EXPECT_LE(worst, 15.0 + 1e-3) << "sector " << sector;  // within the sector's +-15 deg
  }
  ControlOptions bad;
  bad.cell_weights = {1.0, 2.0};
  EXPECT_THROW(generate_controls(bad), Error);
}

}  // namespace
}  // namespace trajaug
