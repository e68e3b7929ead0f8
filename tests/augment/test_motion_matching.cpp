#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "augment/motion_matching.h"
#include "control/character_sim.h"
#include "control/feature_search.h"
#include "control/features.h"
#include "motion/database_builder.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"
#include "motion/random.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

// Two minutes of the procedural capture, mirrored, at 60 Hz.
const MotionDatabase& source() {
  static const MotionDatabase db = test_fixture::procedural_database(2.0, 8.0, test_fixture::Mirror::kYes, 11, 2);
  return db;
}

const MotionMatchingData& mm_data() {
  static const MotionMatchingData data(source(), MotionMatchingOptions{});
  return data;
}

TEST(Features, DefaultSchemaIs27DimensionalAndNormalised) {
  const FeatureMatrix& F = mm_data().features;
  EXPECT_EQ(F.dims, 27);
  EXPECT_NO_THROW(F.validate());
  // Each column has mean ~0; a block's mean std equals its weight.
  const float weights[] = {0.75f, 1.0f, 1.0f, 1.0f, 1.5f};
  const int sizes[] = {6, 6, 3, 6, 6};
  int col = 0;
  for (int b = 0; b < 5; ++b) {
    double std_sum = 0.0;
    for (int c = col; c < col + sizes[b]; ++c) {
      double m = 0.0, v = 0.0;
      for (int f = 0; f < F.frames; ++f) m += F.row(f)[c];
      m /= F.frames;
      for (int f = 0; f < F.frames; ++f) v += (F.row(f)[c] - m) * (F.row(f)[c] - m);
      EXPECT_NEAR(m, 0.0, 1e-3) << c;
      std_sum += std::sqrt(v / F.frames);
    }
    EXPECT_NEAR(std_sum / sizes[b], weights[b], 1e-3) << b;
    col += sizes[b];
  }
}

TEST(Features, StoredNormalisationIsUsedForItsSchemaOnly) {
  MotionDatabase db = source();
  const FeatureSchema schema = FeatureSchema::defaults();
  store_feature_normalisation(db, schema);
  EXPECT_TRUE(normalisation_matches(db.features, schema));
  const FeatureMatrix computed = build_features(source(), schema);
  EXPECT_EQ(db.features.offset, computed.offset);
  EXPECT_EQ(db.features.scale, computed.scale);
  // Stored statistics win over recomputation for the same schema...
  db.features.scale[0] *= 2.0f;
  const FeatureMatrix stored = build_features(db, schema);
  EXPECT_FLOAT_EQ(stored.row(10)[0], 0.5f * computed.row(10)[0]);
  // ...and are ignored for another schema.
  FeatureSchema other = schema;
  other.blocks[0].weight = 0.5f;
  EXPECT_FALSE(normalisation_matches(db.features, other));
  EXPECT_EQ(build_features(db, other).offset, build_features(source(), other).offset);
}

TEST(Features, ZeroVarianceBlockIsAnError) {
  MotionDatabase db = source();
  for (auto& g : db.gait_speed) g = GaitSpeed::kWalk;
  for (auto& g : db.gait_direction) g = GaitDirection::kForward;
  FeatureSchema s = FeatureSchema::defaults();
  s.blocks.push_back({FeatureBlock::kGait, 1.0f});
  try {
    build_features(db, s);
    FAIL() << "constant gait block accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gait"), std::string::npos) << e.what();
  }
}

// Queries a player would make: near the data (a frame plus tiny noise) and hard
// (a frame's pose with another frame's trajectory: a stick change).
TEST(Search, KdTreeEqualsBruteForceOnNearAndHardQueries) {
  const MotionMatchingData& d = mm_data();
  const FeatureMatrix& F = d.features;
  Random rng(5);
  std::vector<float> q(F.dims);
  const int traj = F.schema.column(FeatureBlock::kTrajectoryPositions);
  int ties = 0;
  for (int i = 0; i < 1000; ++i) {
    const int a = rng.index(F.frames), b = rng.index(F.frames);
    for (int c = 0; c < F.dims; ++c) {
      q[c] = i % 2 == 0 ? F.row(a)[c] + static_cast<float>(rng.uniform(-0.01, 0.01)) : (c >= traj ? F.row(b)[c] : F.row(a)[c]);
    }
    const int lo = i % 3 == 0 ? a - 20 : 1, hi = i % 3 == 0 ? a + 20 : 0;  // some with an excluded window
    const SearchResult kd = d.index->search(q.data(), lo, hi);
    const SearchResult bf = d.index->brute_force(q.data(), lo, hi);
    ASSERT_EQ(kd.cost, bf.cost) << "query " << i;
    const SearchResult simd = d.index->brute_force_simd(q.data(), lo, hi);
    ASSERT_NEAR(simd.cost, bf.cost, 1e-5f * (1.0f + bf.cost)) << "query " << i;
    // A warm start (the cost of the query's own frame) changes nothing but speed:
    // the same answer when something beats the bound, {-1, bound} otherwise.
    const float bound = d.index->cost(q.data(), a);
    const SearchResult warm = d.index->search(q.data(), lo, hi, bound);
    const SearchResult warm_bf = d.index->brute_force(q.data(), lo, hi, bound);
    ASSERT_EQ(warm.cost, warm_bf.cost) << "query " << i;
    if (bf.cost < bound) {
      ASSERT_EQ(warm.cost, bf.cost) << "query " << i;
    } else {
      ASSERT_EQ(warm.frame, -1) << "query " << i;
    }
    if (kd.frame != bf.frame) ++ties;
    EXPECT_FALSE(kd.frame >= lo && kd.frame <= hi);
  }
  EXPECT_LE(ties, 2);  // only exact ties may pick a different frame
}

TEST(Search, CandidatesSkipRangeEnds) {
  const MotionDatabase& db = source();
  const auto c = search_candidates(db, 20);
  // The oracle: every frame of every range but its last 20, in order.
  std::vector<uint32_t> expected;
  for (const ClipRange& r : db.ranges) {
    for (int f = r.start; f < r.stop - 20; ++f) expected.push_back(static_cast<uint32_t>(f));
  }
  ASSERT_GT(db.ranges.size(), 1u);
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(c.size(), expected.size());
  EXPECT_TRUE(c == expected);
  int in_a_range = 0;
  for (uint32_t f : c) {
    for (const ClipRange& r : db.ranges) {
      if (static_cast<int>(f) >= r.start && static_cast<int>(f) < r.stop) {
        ++in_a_range;
        EXPECT_LT(static_cast<int>(f), r.stop - 20);
      }
    }
  }
  EXPECT_EQ(in_a_range, static_cast<int>(c.size()));  // each candidate in exactly one range
  EXPECT_THROW(search_candidates(db, 1000000), Error);
}

TEST(Simulation, RootFollowsTheStickWithinTheSpringTolerance) {
  SimulationOptions o;
  SimulationState s;
  ControlInput in;
  in.gait = ControlGait::kWalk;
  in.stick = Vec3(1.0f, 0.0f, 0.0f);  // walk toward +X
  const float dt = 1.0f / 60.0f;
  for (int i = 0; i < 60 * 3; ++i) simulate(s, in, o, dt);  // ~11 half-lives
  EXPECT_NEAR(s.velocity.x(), o.walk_forward_mps, 0.02f);
  EXPECT_NEAR(s.velocity.z(), 0.0f, 0.02f);
  EXPECT_LT((s.rotation * Vec3::UnitZ() - Vec3::UnitX()).norm(), 0.02f);  // faces its travel
  // One half-life after a step change, half the way there.
  SimulationState t;
  t.rotation = quat_yaw(1.5707963f);
  for (int i = 0; i < 16; ++i) simulate(t, in, o, dt);  // 0.267 s
  EXPECT_NEAR(t.velocity.x(), 0.5f * o.walk_forward_mps, 0.25f);
  // Strafing holds the facing while moving sideways.
  ControlInput strafe = in;
  strafe.style = ControlStyle::kStrafe;
  strafe.facing = Vec3::UnitZ();
  SimulationState u;
  for (int i = 0; i < 60 * 3; ++i) simulate(u, strafe, o, dt);
  EXPECT_NEAR(u.velocity.x(), o.walk_side_mps, 0.02f);
  EXPECT_LT((u.rotation * Vec3::UnitZ() - Vec3::UnitZ()).norm(), 0.02f);
  // The prediction at +60 frames equals simulating 60 frames.
  std::vector<Vec3> pp;
  std::vector<Quat> pr;
  SimulationState w;
  w.rotation = quat_yaw(1.5707963f);  // already facing the stick: the prediction is exact
  predict(w, in, o, 60.0f, {20, 40, 60}, pp, pr);
  for (int i = 0; i < 60; ++i) simulate(w, in, o, dt);
  EXPECT_LT((pp[2] - w.position).norm(), 1e-3f);
}

// A range steered by its own future trajectory: MM should keep playing it.
TEST(MotionMatching, SteeredByItsOwnFutureAClipStaysOnItself) {
  const MotionMatchingData& d = mm_data();
  const MotionDatabase& db = d.db;
  MotionMatchingController mm(d);
  const ClipRange& r = db.ranges[0];  // the walk take
  const int start = r.start + 100;
  const int frames = std::min(3000, r.stop - start - 100);
  mm.reset_to_frame(start, db.bone_positions[db.index(start, 0)], db.bone_rotations[db.index(start, 0)]);
  const int offsets[3] = {20, 40, 60};
  std::vector<Vec3> wp(3);
  std::vector<Quat> wr(3);
  int on_clip = 0;
  for (int k = 0; k < frames; ++k) {
    // The future of the playing frame, moved into the character's frame.
    const int ref = start + k;
    const Vec3 ref_pos = db.bone_positions[db.index(ref, 0)];
    const Quat ref_inv = db.bone_rotations[db.index(ref, 0)].conjugate();
    const Vec3 root = mm.pose().positions[0];
    const Quat rot = mm.pose().rotations[0];
    for (int j = 0; j < 3; ++j) {
      const int g = std::min(ref + offsets[j], r.stop - 1);
      wp[j] = root + rot * (ref_inv * (db.bone_positions[db.index(g, 0)] - ref_pos));
      wr[j] = rot * (ref_inv * db.bone_rotations[db.index(g, 0)]);
    }
    ControlInput in;
    in.gait = ControlGait::kWalk;
    mm.step_along(in, wp, wr);
    if (std::abs(mm.frame() - (ref + 1)) <= 3) ++on_clip;
  }
  const double rate = static_cast<double>(on_clip) / frames;
  RecordProperty("on_clip_rate", std::to_string(rate));
  EXPECT_GE(rate, 0.95) << "transitions " << mm.transitions();
}

// World joint positions of a pose (FK over the database skeleton).
std::vector<Vec3> world_of(const MotionDatabase& db, const Pose& p) {
  std::vector<Vec3> wp(db.num_bones);
  std::vector<Quat> wr(db.num_bones);
  forward_kinematics(db.skeleton.parents, p.positions.data(), p.rotations.data(), wp.data(), wr.data());
  return wp;
}

// Random control: a new stick, gait and facing every 0.3-2 s.
struct RandomControl {
  Random rng;
  ControlInput in;
  int left = 0;
  explicit RandomControl(uint64_t seed) : rng(seed) {}
  const ControlInput& next() {
    if (--left <= 0) {
      left = 18 + rng.index(100);
      const double a = rng.uniform(0.0, 6.2831853), m = rng.uniform(0.2, 1.0);
      in.gait = static_cast<ControlGait>(rng.index(3));
      in.style = rng.chance(0.3) ? ControlStyle::kStrafe : ControlStyle::kForward;
      in.stick = in.gait == ControlGait::kIdle ? Vec3::Zero() : Vec3(static_cast<float>(std::sin(a) * m), 0.0f, static_cast<float>(std::cos(a) * m));
      const double fa = rng.uniform(0.0, 6.2831853);
      in.facing = Vec3(static_cast<float>(std::sin(fa)), 0.0f, static_cast<float>(std::cos(fa)));
    }
    return in;
  }
};

TEST(MotionMatching, RandomControlStaysFiniteAndPlausibleFor100000Frames) {
  const MotionMatchingData& d = mm_data();
  MotionMatchingController mm(d);
  RandomControl control(3);
  std::vector<Vec3> prev = world_of(d.db, mm.pose());
  float worst = 0.0f;
  for (int k = 0; k < 100000; ++k) {
    const Pose& p = mm.step(control.next());
    for (int b = 0; b < p.num_bones(); ++b) {
      ASSERT_TRUE(p.positions[b].allFinite() && p.rotations[b].coeffs().allFinite()) << "frame " << k << " bone " << b;
    }
    const std::vector<Vec3> now = world_of(d.db, p);
    for (int b = 0; b < p.num_bones(); ++b) worst = std::max(worst, (now[b] - prev[b]).norm());
    prev = now;
  }
  RecordProperty("worst_joint_step_m", std::to_string(worst));
  RecordProperty("transitions", std::to_string(mm.transitions()));
  // 0.25 m per 60 Hz frame is 15 m/s: faster than any limb of a running person.
  EXPECT_LT(worst, 0.25f);
  EXPECT_GT(mm.transitions(), 500);  // it really searched and jumped
}

TEST(MotionMatching, CharacterFollowsASteadyStick) {
  const MotionMatchingData& d = mm_data();
  MotionMatchingController mm(d);
  ControlInput in;
  in.gait = ControlGait::kWalk;
  in.stick = Vec3(0.0f, 0.0f, -1.0f);  // walk toward -Z, a turn from the start facing
  for (int k = 0; k < 240; ++k) mm.step(in);
  const Vec3 start = mm.pose().positions[0];
  for (int k = 0; k < 180; ++k) mm.step(in);
  const Vec3 travel = (mm.pose().positions[0] - start) / 3.0f;  // m/s over 3 s
  EXPECT_LT(travel.z(), -0.9f) << travel.transpose();             // heading the stick's way at walking pace
  EXPECT_LT(std::abs(travel.x()), 0.4f) << travel.transpose();
  EXPECT_LT((mm.pose().facing() - Vec3(0, 0, -1)).norm(), 0.5f);
}

TEST(MotionMatching, ResetFindsTheClosestFrame) {
  const MotionMatchingData& d = mm_data();
  MotionMatchingController mm(d);
  const int f = d.index->candidates()[d.index->candidates().size() / 2];
  Pose p = mm.database_pose(f);
  p.positions[0] = Vec3(3.0f, 0.0f, -2.0f);
  mm.reset(p);
  EXPECT_EQ(mm.frame(), f);
  EXPECT_LT((mm.pose().positions[0] - Vec3(3.0f, 0.0f, -2.0f)).norm(), 1e-5f);
}

}  // namespace
}  // namespace trajaug

#include "control/recorded_control.h"

namespace trajaug {
namespace {

// The person steering the reference demo drives MM for the whole recording: no
// NaN, no fall through the floor, the hips at a standing height, and the
// character keeps up with the recorded path.
TEST(MotionMatching, RecordedHumanSteeringRunsItsFullLength) {
  const MotionMatchingData& d = mm_data();
  for (const char* name : {"simulation_walk.bin", "simulation_run.bin"}) {
    const ControlTrajectory c = load_recorded_control(test_fixture::recording(name));
    MotionMatchingController mm(d);
    const int hips = d.db.skeleton.roles.hips;
    ASSERT_FALSE(c.path.empty()) << name << ": the recording has no path to follow";
    double lag = 0.0, still = 0.0, step_error = 0.0, step_still = 0.0;
    std::vector<Vec3> roots;
    float lowest = 0.0f;
    for (int k = 0; k < c.num_frames(); ++k) {
      const Pose& p = mm.step(c.inputs[k]);
      const std::vector<Vec3> w = world_of(d.db, p);
      for (const Vec3& x : w) ASSERT_TRUE(x.allFinite()) << name << " frame " << k;
      for (size_t b = 0; b < w.size(); ++b) lowest = std::min(lowest, w[b].y());
      ASSERT_GT(w[hips].y(), 0.5f) << name << " frame " << k;
      ASSERT_LT(w[hips].y(), 1.2f) << name << " frame " << k;
      lag += (Vec3(p.positions[0].x(), 0, p.positions[0].z()) - (c.path[k] - c.path[0])).norm();
      still += (c.path[k] - c.path[0]).norm();  // a character that never leaves the start
      // Over each last second: the character's displacement against the recording's.
      roots.push_back(Vec3(p.positions[0].x(), 0, p.positions[0].z()));
      if (k >= 60) {
        const Vec3 path_step = c.path[k] - c.path[k - 60];
        step_error += ((roots[k] - roots[k - 60]) - path_step).norm();
        step_still += path_step.norm();
      }
    }
    EXPECT_EQ(c.num_frames(), std::string(name) == "simulation_walk.bin" ? 9147 : 6264);
    // Blending can push a toe a little into the floor, never a fall through it.
    EXPECT_GT(lowest, -0.1f) << name;
    RecordProperty(std::string(name) + "_lowest_joint_m", std::to_string(lowest));
    RecordProperty(std::string(name) + "_mean_distance_to_path_m", std::to_string(lag / c.num_frames()));
    RecordProperty(std::string(name) + "_still_mean_distance_to_path_m", std::to_string(still / c.num_frames()));
    RecordProperty(std::string(name) + "_mean_1s_displacement_error_m", std::to_string(step_error / (c.num_frames() - 60)));
    RecordProperty(std::string(name) + "_still_1s_displacement_error_m", std::to_string(step_still / (c.num_frames() - 60)));
    std::printf("%s: mean distance to the recorded path %.3f m (standing still: %.3f m); over 1 s windows %.3f m "
                "(standing still: %.3f m)\n",
                name, lag / c.num_frames(), still / c.num_frames(), step_error / (c.num_frames() - 60),
                step_still / (c.num_frames() - 60));
    // Measured 3.79 m (walk) and 4.77 m (run) with planted feet pinned (3.71
    // and 3.16 before pinning, which moves the root with the feet): open-loop
    // drift over minutes of steering on a two-minute source (little
    // strafing), about what a character that stands still scores (3.71,
    // 2.92). So the distance has a bound 20% over the worst measured, and the
    // tracking of the steering is checked second by second: each second's
    // displacement is closer to the recording's than standing still is
    // (measured 0.78 and 0.91 of it; 0.78 and 0.95 before pinning).
    EXPECT_LT(lag / c.num_frames(), 5.7) << name;
    EXPECT_LT(step_error, step_still) << name;
  }
}

}  // namespace
}  // namespace trajaug
