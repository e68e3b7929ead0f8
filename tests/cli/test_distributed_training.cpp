// Data-parallel training through the built binary (docs/DISTRIBUTED.md,
// "Data-parallel training"): `trajaug launch` runs N ranks on loopback; two
// ranks with the config's global batch give the weights of one rank (LMM's
// three networks, MANN, the PAE) within 1e-5 after 20 steps; a resume may
// change the world size; a rank killed mid-run makes the other exit with an
// error naming its rank and step, and leaves a loadable checkpoint; only rank
// 0 writes (rank 1 gets another --out and must leave it untouched).

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "tests/cli/cli_run.h"
#include "train/checkpoint.h"

namespace {

namespace fs = std::filesystem;

using ShRun = trajaug_test::CliRun;

std::string bin() { return trajaug_test::binary(); }
ShRun sh(const std::string& cmd) { return trajaug_test::run_shell(cmd); }

// A rendezvous port of this test process (ctest runs tests side by side).
int port(int k) { return 20000 + static_cast<int>((::getpid() * 16 + k) % 40000); }

#ifdef TRAJAUG_HAVE_TORCH
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The weights of two checkpoints agree within 1e-5 (and their steps exactly).
void expect_same_weights(const std::string& a, const std::string& b) {
  SCOPED_TRACE(a + " vs " + b);
  ASSERT_TRUE(fs::exists(a));
  ASSERT_TRUE(fs::exists(b));
  const trajaug::Checkpoint x = trajaug::load_checkpoint(a), y = trajaug::load_checkpoint(b);
  EXPECT_EQ(x.step, y.step);
  ASSERT_EQ(x.parameters.size(), y.parameters.size());
  ASSERT_FALSE(x.parameters.empty());
  float worst = 0.0f;
  size_t beyond = 0;
  for (size_t i = 0; i < x.parameters.size(); ++i) {
    const float e = std::abs(x.parameters[i] - y.parameters[i]);
    worst = std::max(worst, e);
    beyond += e > 1e-5f ? 1 : 0;
  }
  std::cout << a << " vs " << b << ": largest weight difference " << worst << "\n";
  EXPECT_EQ(beyond, 0u) << beyond << " of " << x.parameters.size() << " weights differ by more than 1e-5, the largest by "
                        << worst;
  // The loss logs (the terms averaged over the ranks) agree too.
  ASSERT_EQ(x.log.size(), y.log.size());
  for (size_t i = 0; i < x.log.size(); ++i) EXPECT_NEAR(x.log[i], y.log[i], 1e-4f * (1.0f + std::abs(x.log[i]))) << i;
}
#endif

#ifdef TRAJAUG_HAVE_TORCH

// One tiny database for the suite, and configs of 10 and 20 steps.
class DataParallel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = (fs::temp_directory_path() / ("trajaug_dp_" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const std::string tiny = std::string(TRAJAUG_SOURCE_DIR) + "/configs/tiny.yaml";
    ok_ = sh(bin() + " --config " + tiny + " synth-capture --minutes 0.4 --out " + dir_ + "/cap").code == 0 &&
          sh(bin() + " --config " + tiny + " import " + dir_ + "/cap --profile lafan1 --out " + dir_ + "/src.tadb").code == 0;
    for (int steps : {10, 20}) {
      // Global batch 32; MANN without dropout and gating noise (ranks draw
      // their own masks: equal in distribution only, docs/DISTRIBUTED.md).
      std::ofstream(dir_ + "/c" + std::to_string(steps) + ".yaml")
          << "lmm:\n  preset: holden\n  batch_size: 32\n  iterations: {decompressor: " << steps << ", stepper: " << steps
          << ", projector: " << steps << "}\n  log_every: 5\n  checkpoint_every: 10\n"
          << "phases:\n  iterations: " << steps << "\n  batch_size: 32\n  log_every: 5\n  checkpoint_every: 10\n"
          << "mann:\n  width: 64\n  iterations: " << steps
          << "\n  batch_size: 32\n  dropout: 0\n  gating_phase_noise: 0\n  gating_amplitude_noise: 0\n"
          << "  log_every: 5\n  checkpoint_every: 10\n";
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  void SetUp() override { ASSERT_TRUE(ok_) << "could not build the tiny database"; }

  // `trajaug ARGS` as `nproc` ranks; rank r > 0 gets OUT_rankR for the OUT
  // that follows `--out ` (so the test sees whether it wrote anything).
  static ShRun ranks(int nproc, int k, const std::string& args) {
    std::string a = args;
    const size_t at = a.find("--out ");
    if (at != std::string::npos) {
      const size_t end = a.find(' ', at + 6);
      a.insert(end == std::string::npos ? a.size() : end, "$([ \"$RANK\" = 0 ] || echo _rank$RANK)");
    }
    return sh(bin() + " launch --nproc " + std::to_string(nproc) + " --master-port " + std::to_string(port(k)) +
              " -- sh -c 'exec " + bin() + " " + a + "'");
  }
  static std::string c(int steps) { return "--config " + dir_ + "/c" + std::to_string(steps) + ".yaml "; }

  static std::string dir_;
  static bool ok_;
};
std::string DataParallel::dir_;
bool DataParallel::ok_ = false;

TEST_F(DataParallel, LmmTwoRanksEqualOneAndResumeAcrossWorldSizes) {
  const std::string d = dir_, db = " --db " + dir_ + "/src.tadb";
  const ShRun one = sh(bin() + " " + c(20) + "train lmm" + db + " --out " + d + "/one");
  ASSERT_EQ(one.code, 0) << one.output;
  // The stepper and the projector train on the decompressor's latent: give
  // the two-rank run the one-rank latent, so both see the same data.
  fs::create_directories(d + "/two");
  for (const char* f : {"latent.bin", "features.bin", "features_norm.txt"}) fs::copy_file(d + "/one/" + f, d + "/two/" + f);
  const ShRun two = ranks(2, 0, c(20) + "train lmm --only stepper --only projector" + db + " --out " + d + "/two");
  ASSERT_EQ(two.code, 0) << two.output;
  EXPECT_NE(two.output.find("[rank 1] [info] distributed training: rank 1 of 2"), std::string::npos) << two.output;
  for (const char* n : {"stepper", "projector"}) {
    expect_same_weights(d + "/one/" + n + ".ckpt", d + "/two/" + n + ".ckpt");
    EXPECT_TRUE(fs::exists(d + "/two/" + n + ".bin")) << n;
  }
  // Rank 1 wrote nothing (its --out differs) and read the latent from rank 0.
  EXPECT_FALSE(fs::exists(d + "/two_rank1")) << "rank 1 wrote files";

  // The decompressor: 1 rank for 10 steps, then 2 ranks to 20 (rank 0 sends
  // the step, the RNG and the optimizer state); 2 -> 1 is the kill test's.
  ASSERT_EQ(sh(bin() + " " + c(10) + "train lmm --only decompressor" + db + " --out " + d + "/r12").code, 0);
  const ShRun r12 = ranks(2, 2, c(20) + "train lmm --only decompressor --resume" + db + " --out " + d + "/r12");
  ASSERT_EQ(r12.code, 0) << r12.output;
  EXPECT_FALSE(fs::exists(d + "/r12_rank1")) << "rank 1 wrote files";
  EXPECT_NE(r12.output.find("resuming from"), std::string::npos) << r12.output;
  expect_same_weights(d + "/one/decompressor.ckpt", d + "/r12/decompressor.ckpt");
}

TEST_F(DataParallel, PaeAndMannTwoRanksEqualOne) {
  const std::string d = dir_;
  ASSERT_EQ(sh(bin() + " " + c(20) + "phases --db " + d + "/src.tadb --out " + d + "/ph1.tadb").code, 0);
  const ShRun p2 = ranks(2, 3, c(20) + "phases --db " + d + "/src.tadb --out " + d + "/ph2.tadb");
  ASSERT_EQ(p2.code, 0) << p2.output;
  // The PAE's weights, all within 1e-5 (before round 6 the biases of conv1
  // and deconv1, whose true gradient is 0 under the centring, random-walked
  // by +-lr steps: 16 weights up to 2.2e-5 apart; docs/DISTRIBUTED.md).
  expect_same_weights(d + "/ph1.tadb.pae/pae.ckpt", d + "/ph2.tadb.pae/pae.ckpt");
  EXPECT_TRUE(fs::exists(d + "/ph2.tadb"));
  EXPECT_FALSE(fs::exists(d + "/ph2.tadb_rank1")) << "rank 1 wrote the database";
  EXPECT_FALSE(fs::exists(d + "/ph2.tadb_rank1.pae")) << "rank 1 wrote a checkpoint";

  ASSERT_EQ(sh(bin() + " " + c(20) + "train mann --db " + d + "/ph1.tadb --out " + d + "/m1").code, 0);
  const ShRun m2 = ranks(2, 4, c(20) + "train mann --db " + d + "/ph1.tadb --out " + d + "/m2");
  ASSERT_EQ(m2.code, 0) << m2.output;
  expect_same_weights(d + "/m1/mann.ckpt", d + "/m2/mann.ckpt");
  EXPECT_TRUE(fs::exists(d + "/m2/mann.bin"));
  EXPECT_FALSE(fs::exists(d + "/m2_rank1"));

  // The config's batch is the global batch: 32 does not split across 3 ranks.
  const ShRun bad = ranks(3, 5, c(20) + "train mann --db " + d + "/ph1.tadb --out " + d + "/m3");
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("the batch of 32 does not split evenly across 3 ranks"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(d + "/m3"));
}

// SIGKILL of rank 1 mid-run: rank 0 stops with an error naming its rank and
// the step, within the collective timeout; the last checkpoint loads and a
// one-rank resume continues from it.
TEST_F(DataParallel, AKilledRankStopsTheOthersAndLeavesTheCheckpoint) {
  const std::string d = dir_ + "/kill";
  fs::create_directories(d);
  std::ofstream(d + "/long.yaml") << "lmm:\n  preset: holden\n  iterations: {decompressor: 100000}\n"
                                  << "  log_every: 5\n  checkpoint_every: 5\n";
  const std::string env = "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port(6)) +
                          " TRAJAUG_DIST_TIMEOUT_S=20 ";
  const std::string cmd = bin() + " --config " + d + "/long.yaml train lmm --only decompressor --db " + dir_ +
                          "/src.tadb --out " + d + "/out";
  ASSERT_EQ(std::system(("(RANK=0 " + env + cmd + " > " + d + "/r0.log 2>&1; echo $? > " + d + "/r0.rc) &").c_str()), 0);
  ASSERT_EQ(std::system(("RANK=1 " + env + cmd + " > " + d + "/r1.log 2>&1 & echo $! > " + d + "/r1.pid").c_str()), 0);
  const std::string ckpt = d + "/out/decompressor.ckpt";
  auto wait_for = [](const std::string& path, int seconds) {
    for (int i = 0; i < seconds * 20 && !fs::exists(path); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return fs::exists(path);
  };
  const pid_t pid = static_cast<pid_t>(std::stol("0" + slurp(d + "/r1.pid")));
  ASSERT_GT(pid, 0);
  if (!wait_for(ckpt, 60)) {
    ::kill(pid, SIGKILL);
    FAIL() << "no checkpoint within 60 s\n" << slurp(d + "/r0.log");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a few more steps
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  // Rank 0 ends within the 20 s timeout (with slack for a loaded machine).
  ASSERT_TRUE(wait_for(d + "/r0.rc", 35)) << "rank 0 did not stop\n" << slurp(d + "/r0.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(slurp(d + "/r0.rc"), "1\n");
  const std::string log = slurp(d + "/r0.log");
  EXPECT_NE(log.find("distributed training, rank 0 of 2: lmm decompressor: step "), std::string::npos) << log;
  EXPECT_NE(log.find("gradient all-reduce failed"), std::string::npos) << log;
  EXPECT_NE(log.find("the last one is intact"), std::string::npos) << log;
  const trajaug::Checkpoint k = trajaug::load_checkpoint(ckpt);
  EXPECT_EQ(k.step % 5, 0);
  EXPECT_GE(k.step, 5);
  EXPECT_LT(k.step, 100000);
  EXPECT_FALSE(fs::exists(d + "/out/decompressor.bin"));  // the run did not finish
  // One rank resumes it (a different world size) for 5 more steps.
  std::ofstream(d + "/more.yaml") << "lmm:\n  preset: holden\n  iterations: {decompressor: " << k.step + 5
                                  << "}\n  log_every: 5\n  checkpoint_every: 5\n";
  const ShRun r = sh(bin() + " --config " + d + "/more.yaml train lmm --only decompressor --resume --db " + dir_ +
                   "/src.tadb --out " + d + "/out");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(trajaug::load_checkpoint(ckpt).step, k.step + 5);
}

// A malformed torchrun environment, and a rank whose rank 0 never comes:
// errors that say what to set.
TEST_F(DataParallel, EnvironmentErrorsNameTheVariable) {
  const std::string cmd = bin() + " train lmm --db " + dir_ + "/src.tadb --out " + dir_ + "/env";
  const ShRun no_rank = sh("WORLD_SIZE=2 " + cmd);
  EXPECT_EQ(no_rank.code, 1) << no_rank.output;
  EXPECT_NE(no_rank.output.find("WORLD_SIZE=2 but RANK is unset"), std::string::npos) << no_rank.output;
  const ShRun high = sh("RANK=2 WORLD_SIZE=2 " + cmd);
  EXPECT_NE(high.output.find("RANK=2 is not below WORLD_SIZE=2"), std::string::npos) << high.output;
  const ShRun bad = sh("RANK=1 WORLD_SIZE=2 TRAJAUG_DIST_TIMEOUT_S=soon " + cmd);
  EXPECT_NE(bad.output.find("TRAJAUG_DIST_TIMEOUT_S='soon': expected seconds in [1, 86400]"), std::string::npos)
      << bad.output;
  const ShRun alone = sh("RANK=1 WORLD_SIZE=2 MASTER_PORT=" + std::to_string(port(8)) + " TRAJAUG_DIST_TIMEOUT_S=1 " + cmd);
  EXPECT_EQ(alone.code, 1) << alone.output;
  EXPECT_NE(alone.output.find("rank 1 of 2: cannot join the group at 127.0.0.1:" + std::to_string(port(8)) +
                              " within 1 s"),
            std::string::npos)
      << alone.output;
  EXPECT_FALSE(fs::exists(dir_ + "/env"));
}

#endif  // TRAJAUG_HAVE_TORCH

// The launcher (no LibTorch needed): torchrun's variables, output prefixed by rank, and the first
// rank that fails stops the others and is named.
TEST(Launch, PrefixesOutputAndNamesTheRankThatFailed) {
  const std::string l = bin() + " launch --nproc 2 --master-port " + std::to_string(port(7)) + " -- ";
  const ShRun ok = sh(l + "sh -c 'echo r$RANK of $WORLD_SIZE local $LOCAL_RANK at $MASTER_ADDR:$MASTER_PORT'");
  ASSERT_EQ(ok.code, 0) << ok.output;
  EXPECT_NE(ok.output.find("[rank 0] r0 of 2 local 0 at 127.0.0.1:" + std::to_string(port(7))), std::string::npos)
      << ok.output;
  EXPECT_NE(ok.output.find("[rank 1] r1 of 2 local 1 at 127.0.0.1"), std::string::npos) << ok.output;
  // Rank 1 dies at once; rank 0 would sleep 60 s: it is stopped.
  const auto t0 = std::chrono::steady_clock::now();
  const ShRun bad = sh(l + "sh -c 'if [ $RANK = 1 ]; then echo bye >&2; kill -9 $$; fi; sleep 60'");
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("[rank 1] bye"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("launch: rank 1 of 2 was killed by signal 9"), std::string::npos) << bad.output;
  EXPECT_NE(bad.output.find("rank 0 was killed by signal 15"), std::string::npos) << bad.output;
  EXPECT_LT(s, 50.0) << "rank 0 was not stopped";
  const ShRun missing = sh(l + "/nonexistent/program");
  EXPECT_EQ(missing.code, 1) << missing.output;
  EXPECT_NE(missing.output.find("cannot run '/nonexistent/program'"), std::string::npos) << missing.output;
  EXPECT_NE(missing.output.find("exited with status 127"), std::string::npos) << missing.output;
  EXPECT_EQ(sh(bin() + " launch --nproc 2").code, 2);  // no command: a usage error
}

}  // namespace
