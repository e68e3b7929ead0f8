#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "models/nnet.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

const std::string kRef = test_fixture::reference_nets(true);

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("trajaug_nnet_" + std::to_string(::getpid()) + "_" + name)).string();
}

// An independent evaluation straight from the documented byte layout, in
// double precision with plain loops: the oracle for the Eigen runtime.
std::vector<double> naive_forward(const std::string& path, const std::vector<double>& input) {
  std::ifstream f(path, std::ios::binary);
  auto i32 = [&] {
    int32_t v;
    f.read(reinterpret_cast<char*>(&v), 4);
    return v;
  };
  auto floats = [&](size_t n) {
    std::vector<float> v(n);
    f.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * 4));
    return v;
  };
  const auto in_mean = floats(i32()), in_std = floats(i32()), out_mean = floats(i32()), out_std = floats(i32());
  std::vector<double> x(input.size());
  for (size_t i = 0; i < x.size(); ++i) x[i] = (input[i] - in_mean[i]) / in_std[i];
  const int layers = i32();
  for (int l = 0; l < layers; ++l) {
    const int rows = i32(), cols = i32();
    const auto w = floats(static_cast<size_t>(rows) * cols);
    const auto b = floats(i32());
    std::vector<double> y(cols);
    for (int c = 0; c < cols; ++c) {
      double s = b[c];
      for (int r = 0; r < rows; ++r) s += x[r] * w[static_cast<size_t>(r) * cols + c];
      y[c] = (l + 1 < layers) ? std::max(s, 0.0) : s;
    }
    x = y;
  }
  for (size_t i = 0; i < x.size(); ++i) x[i] = x[i] * out_std[i] + out_mean[i];
  return x;
}

TEST(Nnet, ReferenceNetsLoadWithTheDocumentedShapes) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const FlatNet d = read_nnet(kRef + "decompressor.bin");
  EXPECT_EQ(d.inputs(), 59);
  EXPECT_EQ(d.outputs(), 338);
  ASSERT_EQ(d.layers.size(), 2u);
  EXPECT_EQ(d.layers[0].weight.cols(), 512);
  const FlatNet s = read_nnet(kRef + "stepper.bin");
  EXPECT_EQ(s.inputs(), 59);
  EXPECT_EQ(s.outputs(), 59);
  EXPECT_EQ(s.layers.size(), 3u);
  const FlatNet p = read_nnet(kRef + "projector.bin");
  EXPECT_EQ(p.inputs(), 27);
  EXPECT_EQ(p.outputs(), 59);
  EXPECT_EQ(p.layers.size(), 5u);
}

TEST(Nnet, RuntimeMatchesADirectLoopOverTheFormat) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  for (const char* name : {"decompressor.bin", "stepper.bin", "projector.bin"}) {
    const FlatNet net = read_nnet(kRef + name);
    std::vector<double> input(net.inputs());
    for (int i = 0; i < net.inputs(); ++i) input[i] = net.input_mean[i] + net.input_std[i] * std::sin(0.7 * i + 0.3);
    std::vector<float> in(input.begin(), input.end()), out(net.outputs());
    std::vector<Eigen::VectorXf> scratch;
    net.evaluate(in.data(), out.data(), scratch);
    const std::vector<double> ref = naive_forward(kRef + name, std::vector<double>(in.begin(), in.end()));
    double worst = 0.0;
    for (int i = 0; i < net.outputs(); ++i) {
      const double rel = std::abs(out[i] - ref[i]) / (std::abs(ref[i]) + 1e-2 * std::abs(net.output_std[i]) + 1e-6);
      worst = std::max(worst, rel);
    }
    EXPECT_LT(worst, 1e-4) << name;  // float vs double accumulation over 512-wide layers
  }
}

TEST(Nnet, WriteReadRoundTripIsExact) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const FlatNet net = read_nnet(kRef + "stepper.bin");
  const std::string path = temp_path("stepper.bin");
  write_nnet(path, net);
  EXPECT_EQ(read_binary_file(path, 1 << 30), read_binary_file(kRef + "stepper.bin", 1 << 30));  // byte for byte
  std::filesystem::remove(path);
}

TEST(Nnet, TruncatedOrInconsistentFilesAreRefused) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kReferenceNets);
  const std::vector<uint8_t> bytes = read_binary_file(kRef + "decompressor.bin", 1 << 30);
  const std::string path = temp_path("bad.bin");
  for (size_t cut : {size_t{0}, size_t{3}, size_t{200}, bytes.size() / 2, bytes.size() - 1}) {
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(cut));
    try {
      read_nnet(path);
      ADD_FAILURE() << "cut at " << cut << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
  FlatNet net = read_nnet(kRef + "stepper.bin");
  net.layers[1].weight.resize(3, 3);  // no longer chains
  net.layers[1].weight.setZero();
  EXPECT_THROW(write_nnet(path, net), Error);
  std::filesystem::remove(path);
}

TEST(HoldenFeatureFiles, RoundTripAndRefuseMismatches) {
  HoldenFeatures f;
  f.frames = 3;
  f.dims = 2;
  f.values = {1, 2, 3, 4, 5, 6};
  f.offset = {0.5f, -0.5f};
  f.scale = {2, 3};
  const std::string path = temp_path("features.bin");
  write_holden_features(path, f);
  const HoldenFeatures g = read_holden_features(path);
  EXPECT_EQ(g.values, f.values);
  EXPECT_EQ(g.offset, f.offset);
  EXPECT_EQ(g.scale, f.scale);
  HoldenLatent l;
  l.frames = 2;
  l.dims = 3;
  l.values = {1, 2, 3, 4, 5, 6};
  write_holden_latent(path, l);
  EXPECT_EQ(read_holden_latent(path).values, l.values);
  EXPECT_THROW(read_holden_features(path), Error);  // a latent file is not a features file
  f.scale.pop_back();
  EXPECT_THROW(write_holden_features(path, f), Error);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace trajaug
