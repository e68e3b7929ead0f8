// The LMM pose-vector layout (models/lmm_pose_layout.h): its blocks tile the
// vector, sizes that are no layout are refused with a message, and the public
// reference decompressor (shared/reference/holden-lmm, 23 bones, 338 outputs)
// round-trips through it.

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "models/lmm_architecture.h"
#include "models/lmm_pose_layout.h"
#include "models/nnet.h"
#include "tests/error_of.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;

std::vector<LmmPoseBlock> blocks_in_order(const LmmPoseLayout& l) {
  return {l.positions(),     l.rotations(),           l.velocities(), l.angular_velocities(),
          l.root_velocity(), l.root_angular_velocity(), l.contacts()};
}

TEST(LmmPoseLayout, BlocksPartitionTheVectorExactly) {
  for (int bones : {2, 3, 23, 32}) {
    for (int contacts : {0, 2, 4}) {
      SCOPED_TRACE(testing::Message() << bones << " bones, " << contacts << " contacts");
      const LmmPoseLayout l = LmmPoseLayout::from_bones(bones, contacts);
      const int nb = bones - 1;
      EXPECT_EQ(l.moving_bones(), nb);
      EXPECT_EQ(l.size(), 15 * nb + 6 + contacts);
      // In order, each starting where the last ended, from 0 to size().
      int at = 0;
      for (const LmmPoseBlock& b : blocks_in_order(l)) {
        EXPECT_EQ(b.offset, at);
        EXPECT_GE(b.size, 0);
        at = b.end();
      }
      EXPECT_EQ(at, l.size());
      const std::vector<int> sizes = {3 * nb, 6 * nb, 3 * nb, 3 * nb, 3, 3, contacts};
      for (size_t i = 0; i < sizes.size(); ++i) EXPECT_EQ(blocks_in_order(l)[i].size, sizes[i]) << i;
      // The per-bone blocks and the rest tile it too.
      EXPECT_EQ(l.bone_blocks().offset, l.positions().offset);
      EXPECT_EQ(l.bone_blocks().end(), l.angular_velocities().end());
      EXPECT_EQ(l.root_blocks().offset, l.root_velocity().offset);
      EXPECT_EQ(l.root_blocks().end(), l.size());
    }
  }
}

TEST(LmmPoseLayout, FromSizeRoundTripsEveryLayout) {
  for (int bones = 2; bones <= 64; ++bones) {
    for (int contacts : {0, 2, 5}) {
      const LmmPoseLayout l = LmmPoseLayout::from_size(LmmPoseLayout::from_bones(bones, contacts).size(), contacts);
      EXPECT_EQ(l.num_bones, bones);
      EXPECT_EQ(l.num_contacts, contacts);
    }
  }
}

TEST(LmmPoseLayout, FromSizeRefusesASizeThatIsNoLayoutNamingItAndTheNearest) {
  // One more and one fewer than the reference's 338; 0, below the smallest
  // (2 bones: 23), negative.
  struct Case {
    int size;
    std::vector<std::string> parts;
  };
  for (const Case& c : {Case{339, {"339 values", "15 x (bones - 1) + 6 + 2", "338 (23 bones)", "353 (24 bones)"}},
                        Case{337, {"337 values", "323 (22 bones)", "338 (23 bones)"}},
                        Case{0, {"0 values", "23 (2 bones)"}}, Case{22, {"22 values", "23 (2 bones)"}},
                        Case{-15, {"-15 values", "23 (2 bones)"}}}) {
    SCOPED_TRACE(c.size);
    const std::string e = error_of([&] { LmmPoseLayout::from_size(c.size); });
    for (const std::string& p : c.parts) EXPECT_TRUE(has(e, p)) << "'" << p << "' missing from: " << e;
  }
  // 8 = 6 + 2 would be a layout of one bone (the simulation bone alone): none.
  EXPECT_TRUE(has(error_of([] { LmmPoseLayout::from_size(8); }), "8 values"));
  EXPECT_TRUE(has(error_of([] { LmmPoseLayout::from_bones(1); }), "1 bones"));
  EXPECT_TRUE(has(error_of([] { LmmPoseLayout::from_bones(23, -1); }), "-1 contacts"));
}

// README of shared/reference/holden-lmm: decompressor 59 -> 512 -> 338; for
// bones 1..22 local positions (66), two-column rotations (132), velocities
// (66), angular velocities (66); root velocity (3), angular velocity (3); 2
// contacts.
TEST(LmmPoseLayout, HoldenReferenceDecompressorRoundTrips) {
  const FlatNet d = read_nnet(TRAJAUG_SHARED_DIR "/reference/holden-lmm/decompressor.bin");
  ASSERT_EQ(d.outputs(), 338);
  const LmmPoseLayout l = LmmPoseLayout::from_size(d.outputs());
  EXPECT_EQ(l.num_bones, 23);
  EXPECT_EQ(LmmPoseLayout::from_bones(l.num_bones).size(), d.outputs());
  const std::vector<std::pair<int, int>> readme = {{0, 66}, {66, 132}, {198, 66}, {264, 66},
                                                   {330, 3}, {333, 3}, {336, 2}};
  const std::vector<LmmPoseBlock> b = blocks_in_order(l);
  for (size_t i = 0; i < readme.size(); ++i) {
    EXPECT_EQ(b[i].offset, readme[i].first) << i;
    EXPECT_EQ(b[i].size, readme[i].second) << i;
  }
  // The net's output statistics agree with what the blocks hold: contacts are
  // 0/1 (mean in [0, 1], std at most 0.5); rotation-matrix entries are in
  // [-1, 1]; the local positions of bones 1.. are bone offsets, not all zero.
  for (int c = l.contacts().offset; c < l.contacts().end(); ++c) {
    EXPECT_GE(d.output_mean[c], 0.0f) << c;
    EXPECT_LE(d.output_mean[c], 1.0f) << c;
    EXPECT_LE(d.output_std[c], 0.5f + 1e-3f) << c;
  }
  for (int c = l.rotations().offset; c < l.rotations().end(); ++c) {
    EXPECT_LE(std::abs(d.output_mean[c]), 1.0f) << c;
    EXPECT_LE(d.output_std[c], 1.0f) << c;
  }
  float offsets = 0.0f;
  for (int c = l.positions().offset; c < l.positions().end(); ++c) offsets += std::abs(d.output_mean[c]);
  EXPECT_GT(offsets, 1.0f);
  // The trainer's sizes give the same layout.
  const LmmSizes s;
  EXPECT_EQ(s.decompressor_outputs(), 338);
  EXPECT_EQ(s.compressor_inputs(), 338 + 15 * 22);
  EXPECT_EQ(s.pose().num_bones, 23);
}

}  // namespace
}  // namespace trajaug
