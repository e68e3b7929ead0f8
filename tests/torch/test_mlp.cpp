#include <gtest/gtest.h>

#include "models/torch/mlp.h"
#include "motion/error.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

const std::string kRef = test_fixture::reference_nets(true);

// The flat Eigen runtime and the LibTorch forward agree within 1e-5 relative.
TEST(Mlp, FlatRuntimeMatchesTheLibTorchForward) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  torch::manual_seed(0);
  for (const char* name : {"decompressor.bin", "stepper.bin", "projector.bin"}) {
    const FlatNet flat = read_nnet(kRef + name);
    Mlp mlp = from_flat_net(flat);
    mlp->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor x = mlp->input_mean + mlp->input_std * torch::randn({16, flat.inputs()});
    const torch::Tensor y = mlp->forward(x).contiguous();
    std::vector<Eigen::VectorXf> scratch;
    std::vector<float> out(flat.outputs());
    // Relative to each output vector's magnitude (norm-wise): elementwise ratios
    // near zero outputs only measure float rounding of the 512-wide sums.
    double worst = 0.0;
    for (int b = 0; b < 16; ++b) {
      const torch::Tensor row = x[b].contiguous();
      flat.evaluate(row.data_ptr<float>(), out.data(), scratch);
      double err = 0.0, mag = 0.0;
      for (int i = 0; i < flat.outputs(); ++i) {
        const double ref = y[b][i].item<float>();
        err = std::max(err, std::abs(out[i] - ref));
        mag = std::max(mag, std::abs(ref));
      }
      worst = std::max(worst, err / mag);
    }
    RecordProperty(std::string(name) + "_worst_relative", std::to_string(worst));
    EXPECT_LT(worst, 1e-5) << name;
  }
}

TEST(Mlp, FlatConversionRoundTripsExactly) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const FlatNet flat = read_nnet(kRef + "stepper.bin");
  Mlp mlp = from_flat_net(flat);
  const FlatNet back = to_flat_net(mlp);
  ASSERT_EQ(back.layers.size(), flat.layers.size());
  for (size_t l = 0; l < flat.layers.size(); ++l) {
    EXPECT_TRUE(back.layers[l].weight == flat.layers[l].weight) << l;
    EXPECT_TRUE(back.layers[l].bias == flat.layers[l].bias) << l;
  }
  EXPECT_TRUE(back.input_std == flat.input_std);
  MlpOptions elu;
  elu.inputs = 3;
  elu.outputs = 2;
  elu.hidden = {4};
  elu.activation = MlpActivation::kELU;
  Mlp e(elu);
  EXPECT_THROW(to_flat_net(e), Error);
}

}  // namespace
}  // namespace trajaug
