#include <gtest/gtest.h>

#include "motion/progress.h"
#include "motion/synth/synth_capture.h"
#include "train/torch/kinematics.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

// The reference nets' skeleton order: simulation bone, then the LaFAN1 joints.
std::vector<int> lafan_parents() { return add_root_bone(lafan1_skeleton(), "Simulation").parents; }

struct Inputs {
  torch::Tensor txy, lpos, lvel, lang, rvel, rang;
};
Inputs random_inputs(int64_t n, int64_t nb) {
  torch::manual_seed(3);
  return {torch::randn({n, nb, 3, 2}).requires_grad_(), torch::randn({n, nb, 3}).requires_grad_(),
          torch::randn({n, nb, 3}).requires_grad_(), torch::randn({n, nb, 3}).requires_grad_(), torch::randn({n, 3}),
          torch::randn({n, 3})};
}

TEST(Kinematics, FusedFunctionMatchesTheOpGraphValuesAndGradients) {
  const std::vector<int> parents = lafan_parents();
  const int64_t nb = static_cast<int64_t>(parents.size()) - 1;
  const Inputs in = random_inputs(16, nb);
  const torch::Tensor w[4] = {torch::randn({16, nb, 3, 3}), torch::randn({16, nb, 3}), torch::randn({16, nb, 3}),
                              torch::randn({16, nb, 3})};
  std::vector<torch::Tensor> grads[2], values[2];
  for (int k = 0; k < 2; ++k) {
    const torch::Tensor xfm = xfm_from_txy(in.txy);
    const CharacterSpace c = k == 0 ? fk_character(xfm, in.lpos, in.lvel, in.lang, in.rvel, in.rang, parents)
                                    : fk_character_ops(xfm, in.lpos, in.lvel, in.lang, in.rvel, in.rang, parents);
    const torch::Tensor loss = (c.xfm * w[0]).sum() + (c.pos * w[1]).sum() + (c.vel * w[2]).sum() + (c.ang * w[3]).sum();
    grads[k] = torch::autograd::grad({loss}, {in.txy, in.lpos, in.lvel, in.lang});
    values[k] = {c.xfm, c.pos, c.vel, c.ang};
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((values[0][i] - values[1][i]).abs().max().item<float>(), 1e-4f) << "output " << i;
    const float scale = grads[1][i].abs().max().item<float>();
    EXPECT_LT((grads[0][i] - grads[1][i]).abs().max().item<float>(), 1e-4f * scale) << "gradient " << i;
  }
}

TEST(Kinematics, CharacterSpaceIsTheWorldPoseSeenFromTheSimulationBone) {
  Progress::set_enabled(false);
  const MotionDatabase db = test_fixture::procedural_database(0.3, 4.0);
  const int J = db.num_bones, nb = J - 1, f = db.num_frames / 2;
  torch::Tensor lxfm = torch::empty({1, nb, 3, 3}), lpos = torch::empty({1, nb, 3}), lvel = torch::empty({1, nb, 3}),
                lang = torch::empty({1, nb, 3});
  std::vector<Vec3> wp(J), wv(J), wa(J);
  std::vector<Quat> wr(J);
  database_world(db, f, wp.data(), wr.data(), wv.data(), wa.data());
  const Quat q0 = wr[0];
  for (int j = 1; j < J; ++j) {
    const Mat3 m = db.bone_rotations[db.index(f, j)].toRotationMatrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) lxfm[0][j - 1][r][c] = m(r, c);
      lpos[0][j - 1][r] = db.bone_positions[db.index(f, j)][r];
      lvel[0][j - 1][r] = db.bone_velocities[db.index(f, j)][r];
      lang[0][j - 1][r] = db.bone_angular_velocities[db.index(f, j)][r];
    }
  }
  const Vec3 rv = q0.conjugate() * wv[0], ra = q0.conjugate() * wa[0];
  const torch::Tensor rvel = torch::tensor({rv.x(), rv.y(), rv.z()}).view({1, 3});
  const torch::Tensor rang = torch::tensor({ra.x(), ra.y(), ra.z()}).view({1, 3});
  const CharacterSpace c = fk_character(lxfm, lpos, lvel, lang, rvel, rang, db.skeleton.parents);
  for (int j = 1; j < J; ++j) {
    const Vec3 p = q0.conjugate() * (wp[j] - wp[0]);
    const Vec3 v = q0.conjugate() * wv[j];
    const Vec3 a = q0.conjugate() * wa[j];
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(c.pos[0][j - 1][k].item<float>(), p[k], 1e-4) << "bone " << j;
      EXPECT_NEAR(c.vel[0][j - 1][k].item<float>(), v[k], 1e-3) << "bone " << j;
      EXPECT_NEAR(c.ang[0][j - 1][k].item<float>(), a[k], 1e-3) << "bone " << j;
    }
  }
}

}  // namespace
}  // namespace trajaug
