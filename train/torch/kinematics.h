#pragma once
// Forward kinematics with velocities in the character's (simulation bone's)
// frame, differentiable, for the decompressor's character-space losses:
//   r_j = R_p l_j,  R_j = R_p L_j,  P_j = r_j + P_p,
//   V_j = V_p + R_p v_j + A_p x r_j,  A_j = R_p a_j + A_p,
// with the root's R = I, P = 0, V = root velocity, A = root angular velocity.
// fk_character() is one fused LibTorch autograd function with a hand-written
// backward over plain loops (the per-bone op graph costs ~2.6 ms a batch
// here); fk_character_ops() is the same recurrence in LibTorch ops, the
// oracle its test compares against.

#include <vector>

#include <torch/torch.h>

namespace trajaug {

struct CharacterSpace {
  torch::Tensor xfm, pos, vel, ang;  // [N, nb, 3, 3], [N, nb, 3] x 3 (bones 1..)
};

// lxfm [N, nb, 3, 3] local rotation matrices of bones 1..; lpos, lvel, lang
// [N, nb, 3]; rvel, rang [N, 3] (no gradient is taken to them); parents of
// every bone (parents[0] = -1, parents[j] < j).
CharacterSpace fk_character(const torch::Tensor& lxfm, const torch::Tensor& lpos, const torch::Tensor& lvel,
                            const torch::Tensor& lang, const torch::Tensor& rvel, const torch::Tensor& rang,
                            const std::vector<int>& parents);
CharacterSpace fk_character_ops(const torch::Tensor& lxfm, const torch::Tensor& lpos, const torch::Tensor& lvel,
                                const torch::Tensor& lang, const torch::Tensor& rvel, const torch::Tensor& rang,
                                const std::vector<int>& parents);

// Two columns [..., 3, 2] -> an orthonormal rotation matrix [..., 3, 3]
// (Gram-Schmidt: c0 = a/|a|, c2 = a x b / |a x b|, c1 = c2 x c0).
torch::Tensor xfm_from_txy(const torch::Tensor& txy);

}  // namespace trajaug
