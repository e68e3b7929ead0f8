#include <gtest/gtest.h>

#include <cmath>

#include "control/recorded_control.h"
#include "models/lmm_controller.h"
#include "motion/error.h"
#include "motion/synth/synth_capture.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

// Simulation bone + the 22 LaFAN1 joints: the reference nets' bone order.
Skeleton reference_skeleton() { return add_root_bone(lafan1_skeleton(), "Simulation"); }

TEST(LmmController, ReferenceNetsSteeredByTheRecordingKeepTheSkeleton) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const LmmNets nets = load_lmm_nets(test_fixture::reference_nets());
  EXPECT_EQ(nets.bones, 23);
  EXPECT_EQ(nets.latent, 32);
  const Skeleton skel = reference_skeleton();
  LmmController lmm(nets, skel.parents, LmmOptions{});
  const ControlTrajectory c = load_recorded_control(test_fixture::recording("simulation_walk.bin"));
  const int left_foot = skel.find("LeftFoot"), right_foot = skel.find("RightFoot");
  float worst_len = 0.0f, worst_foot = 0.0f;
  double foot_sum = 0.0;
  int foot_n = 0;
  double travelled = 0.0;
  Vec3 prev = lmm.step(c.inputs[0]).positions[0];
  for (int k = 1; k < c.num_frames(); ++k) {
    const Pose& p = lmm.step(c.inputs[k]);
    for (int b = 0; b < p.num_bones(); ++b) {
      ASSERT_TRUE(p.positions[b].allFinite() && p.rotations[b].coeffs().allFinite()) << "frame " << k << " bone " << b;
    }
    // Bone lengths (every bone below the hips) within 2% of the skeleton's.
    for (int b = 2; b < p.num_bones(); ++b) {
      const float len = skel.offsets[b].norm();
      worst_len = std::max(worst_len, std::abs(p.positions[b].norm() - len) / len);
    }
    // The decompressed pose puts the feet where its own features say (checks
    // the 6-D layout and the feature normalisation), relative to the root.
    std::vector<Vec3> wp(p.num_bones());
    std::vector<Quat> wr(p.num_bones());
    forward_kinematics(skel.parents, p.positions.data(), p.rotations.data(), wp.data(), wr.data());
    const Quat inv = p.rotations[0].conjugate();
    const Vec3 lf = inv * (wp[left_foot] - wp[0]), rf = inv * (wp[right_foot] - wp[0]);
    const Vec3 lf_feat(lmm.raw_feature(0), lmm.raw_feature(1), lmm.raw_feature(2));
    const Vec3 rf_feat(lmm.raw_feature(3), lmm.raw_feature(4), lmm.raw_feature(5));
    if (k > 120) {
      const float e = std::max((lf - lf_feat).norm(), (rf - rf_feat).norm());
      worst_foot = std::max(worst_foot, e);
      foot_sum += e;
      ++foot_n;
    }
    travelled += (p.positions[0] - prev).norm();
    prev = p.positions[0];
  }
  RecordProperty("worst_bone_length_error", std::to_string(worst_len));
  RecordProperty("worst_foot_vs_feature_m", std::to_string(worst_foot));
  RecordProperty("transitions", std::to_string(lmm.transitions()));
  EXPECT_LT(worst_len, 0.02f);
  // Mean 3.3 cm (blends after transitions reach 25 cm); with the rotation
  // columns read in the wrong order it is ~1 m.
  EXPECT_LT(foot_sum / foot_n, 0.06);
  RecordProperty("mean_foot_vs_feature_m", std::to_string(foot_sum / foot_n));
  EXPECT_GT(travelled, 100.0);  // it walked: the recording is 2.5 minutes of steering
  EXPECT_GT(lmm.transitions(), 10);
  EXPECT_EQ(lmm.recoveries(), 0);  // the trained reference stepper never leaves the data
}

TEST(LmmController, MissingOrMismatchedNetsAreRefused) {
  EXPECT_THROW(load_lmm_nets("/nonexistent"), Error);
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  LmmNets nets = load_lmm_nets(test_fixture::reference_nets());
  nets.feature_scale.pop_back();
  EXPECT_THROW(nets.validate(), Error);
}

}  // namespace
}  // namespace trajaug
