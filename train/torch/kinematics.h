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

// One frame of the same recurrence over plain row-major arrays (what
// fk_character() runs per frame, and the fused LMM loss calls directly):
// lxfm [nb*9], lpos, lvel, lang [nb*3], rvel, rang [3]; parents of every bone
// (parents[0] = -1, checked by the caller) -> xfm [nb*9], pos, vel, ang [nb*3].
void fk_character_frame(const float* lxfm, const float* lpos, const float* lvel, const float* lang, const float* rvel,
                        const float* rang, const int* parents, int nb, float* xfm, float* pos, float* vel, float* ang);
// Its backward: gxfm, gpos, gvel, gang hold dL/d(xfm, pos, vel, ang) on entry
// and are clobbered (children's adjoints are added to their parents'); writes
// dL/d(lxfm, lpos, lvel, lang) into glxfm, glpos, glvel, glang. xfm and ang
// are the forward's outputs. No gradient is taken to rvel and rang.
void fk_character_frame_backward(const float* lxfm, const float* lpos, const float* lvel, const float* lang,
                                 const float* rang, const float* xfm, const float* ang, const int* parents, int nb,
                                 float* gxfm, float* gpos, float* gvel, float* gang, float* glxfm, float* glpos,
                                 float* glvel, float* glang);

// Two columns [..., 3, 2] -> an orthonormal rotation matrix [..., 3, 3]
// (Gram-Schmidt: c0 = a/|a|, c2 = a x b / |a x b|, c1 = c2 x c0).
torch::Tensor xfm_from_txy(const torch::Tensor& txy);

}  // namespace trajaug
