#pragma once
// The four Learned Motion Matching networks as LibTorch modules, built from an
// architecture (models/lmm_architecture.h) and the database's sizes. Each is
// an Mlp whose normalisation lives in registered buffers; the decompressor,
// stepper and projector convert exactly to the nnet .bin form (to_flat_net).

#include "models/lmm_architecture.h"
#include "models/torch/mlp.h"

namespace trajaug {

Mlp make_lmm_compressor(const LmmArchitecture& a, const LmmSizes& s);    // ELU
Mlp make_lmm_decompressor(const LmmArchitecture& a, const LmmSizes& s);  // ReLU
Mlp make_lmm_stepper(const LmmArchitecture& a, const LmmSizes& s);       // ReLU
Mlp make_lmm_projector(const LmmArchitecture& a, const LmmSizes& s);     // ReLU

}  // namespace trajaug
