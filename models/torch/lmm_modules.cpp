#include "models/torch/lmm_modules.h"

namespace trajaug {

namespace {
Mlp make(int inputs, int outputs, const std::vector<int>& hidden, MlpActivation act) {
  MlpOptions o;
  o.inputs = inputs;
  o.outputs = outputs;
  o.hidden = hidden;
  o.activation = act;
  return Mlp(o);
}
}  // namespace

Mlp make_lmm_compressor(const LmmArchitecture& a, const LmmSizes& s) {
  return make(s.compressor_inputs(), s.latent, a.compressor, MlpActivation::kELU);
}
Mlp make_lmm_decompressor(const LmmArchitecture& a, const LmmSizes& s) {
  return make(s.state(), s.decompressor_outputs(), a.decompressor, MlpActivation::kReLU);
}
Mlp make_lmm_stepper(const LmmArchitecture& a, const LmmSizes& s) {
  return make(s.state(), s.state(), a.stepper, MlpActivation::kReLU);
}
Mlp make_lmm_projector(const LmmArchitecture& a, const LmmSizes& s) {
  return make(s.features, s.state(), a.projector, MlpActivation::kReLU);
}

}  // namespace trajaug
