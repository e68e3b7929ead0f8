#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "motion/error.h"
#include "motion/progress.h"
#include "motion/synth/synth_capture.h"
#include "models/torch/pae.h"
#include "motion/tadb_io.h"
#include "train/phase_trainer.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("trajaug_phases_" + std::to_string(::getpid()) + "_" + name);
  std::filesystem::remove_all(p);
  return p.string();
}

struct Labelled {
  SynthCapture capture;
  MotionDatabase db;
  std::vector<float> step_hz;  // the generator's, per database frame
};

PhaseOptions test_options() {
  PhaseOptions o;
  o.schedule.epochs = 6;
  o.schedule.restart_epochs = 6;
  o.schedule.learning_rate = 1e-3f;
  o.schedule.log_every = 20;
  return o;
}

// The procedural capture (its step frequency known per frame), labelled once.
const Labelled& labelled() {
  static const Labelled l = [] {  // built once per process
    Progress::set_enabled(false);
    Labelled r;
    r.capture = test_fixture::procedural_capture(2.0, 10.0);
    r.db = capture_database(r.capture, ImportOptions{});
    for (size_t t = 0; t < r.capture.takes.size(); ++t) {
      const SynthTake& take = r.capture.takes[t];
      const ClipRange& range = r.db.ranges[t];
      for (int f = range.start; f < range.stop; ++f) {
        const int k = std::min(take.clip.num_frames - 1,
                               static_cast<int>(std::lround((f - range.start) * take.clip.fps / r.db.fps)));
        r.step_hz.push_back(take.step_hz[k]);
      }
    }
    label_phases(r.db, test_options(), temp_dir("labelled"), false);
    return r;
  }();
  return l;
}

// Frames of steady gait: moving, and the step frequency within 2% over the
// whole window around the frame.
std::vector<int> steady_frames(const Labelled& l) {
  std::vector<int> out;
  const int h = static_cast<int>(l.db.phases.window_s * l.db.fps / 2);
  for (const ClipRange& r : l.db.ranges) {
    for (int f = r.start + h; f < r.stop - h; ++f) {
      const float s = l.step_hz[f];
      if (!(s > 0.5f) || l.db.gait_speed[f] == GaitSpeed::kIdle) continue;
      bool steady = true;
      for (int g = f - h; g <= f + h && steady; g += 4) steady = std::abs(l.step_hz[g] - s) < 0.02f * s;
      if (steady) out.push_back(f);
    }
  }
  return out;
}

int dominant_channel(const PhaseData& p, int frame) {
  int best = 0;
  for (int c = 1; c < p.channels; ++c) {
    if (p.amplitude[frame * p.channels + c] > p.amplitude[frame * p.channels + best]) best = c;
  }
  return best;
}

// One gait cycle is two steps (left and right): a joint's velocity repeats
// once per cycle, so the autoencoder's dominant frequency is the cycle
// frequency, half the generator's step frequency (steps per second).
void check_dominant_frequency(const Labelled& l) {
  const PhaseData& p = l.db.phases;
  ASSERT_EQ(p.channels, 5);
  const std::vector<int> frames = steady_frames(l);
  ASSERT_GT(frames.size(), 1000u);
  std::vector<float> err;
  for (int f : frames) {
    const int c = dominant_channel(p, f);
    const float cycle_hz = 0.5f * l.step_hz[f];
    err.push_back(std::abs(p.frequency[f * p.channels + c] - cycle_hz) / cycle_hz);
  }
  std::sort(err.begin(), err.end());
  const float median = err[err.size() / 2];
  const float within = static_cast<float>(std::lower_bound(err.begin(), err.end(), 0.1f) - err.begin()) / err.size();
  ::testing::Test::RecordProperty("median_relative_error", std::to_string(median));
  ::testing::Test::RecordProperty("fraction_within_10pct", std::to_string(within));
  EXPECT_LT(median, 0.1f);
}

void check_phase_advances(const Labelled& l) {
  const PhaseData& p = l.db.phases;
  const std::vector<int> frames = steady_frames(l);
  int forward = 0, total = 0;
  for (int f : frames) {
    if (std::find(frames.begin(), frames.end(), f + 1) == frames.end()) continue;
    const int c = dominant_channel(p, f);
    if (dominant_channel(p, f + 1) != c) continue;
    float d = p.phase[(f + 1) * p.channels + c] - p.phase[f * p.channels + c];
    d -= std::round(d);  // mod 1, into [-0.5, 0.5]
    forward += d > 0.0f ? 1 : 0;
    ++total;
  }
  ASSERT_GT(total, 1000);
  // One direction throughout (either sign is a valid orientation of the manifold).
  const float share = std::max(forward, total - forward) / static_cast<float>(total);
  ::testing::Test::RecordProperty("monotonic_share", std::to_string(share));
  EXPECT_GT(share, 0.95f);
}

void check_idle_manifold(const Labelled& l) {
  const PhaseData& p = l.db.phases;
  double idle = 0.0, moving = 0.0;
  int ni = 0, nm = 0;
  for (int f = 0; f < l.db.num_frames; ++f) {
    double a = 0.0;
    for (int c = 0; c < p.channels; ++c) a += std::hypot(p.manifold[2 * (f * p.channels + c)], p.manifold[2 * (f * p.channels + c) + 1]);
    if (l.step_hz[f] == 0.0f) {
      idle += a;
      ++ni;
    } else if (l.db.gait_speed[f] != GaitSpeed::kIdle) {
      moving += a;
      ++nm;
    }
  }
  ASSERT_GT(ni, 100);
  ASSERT_GT(nm, 1000);
  ::testing::Test::RecordProperty("idle_over_moving_amplitude", std::to_string((idle / ni) / (moving / nm)));
  EXPECT_LT(idle / ni, 0.3 * moving / nm);
}

void check_file_round_trip(const Labelled& l) {
  const std::string dir = temp_dir("file");
  std::filesystem::create_directories(dir);
  save_tadb(dir + "/p.tadb", l.db);
  const MotionDatabase back = load_tadb(dir + "/p.tadb");
  EXPECT_EQ(back.phases.phase, l.db.phases.phase);
  EXPECT_EQ(back.phases.frequency, l.db.phases.frequency);
  std::filesystem::remove_all(dir);
}

// One training (about a minute), every property checked on it: the dominant
// channel's frequency is the gait cycle's, the phase advances one way on steady
// gait, standing frames have a small manifold, and the phases survive the file.
TEST(Phases, LabelTheProceduralCaptureFaithfully) {
  const Labelled& l = labelled();
  {
    SCOPED_TRACE("dominant frequency");
    check_dominant_frequency(l);
  }
  {
    SCOPED_TRACE("phase advance");
    check_phase_advances(l);
  }
  {
    SCOPED_TRACE("idle manifold");
    check_idle_manifold(l);
  }
  {
    SCOPED_TRACE("file");
    check_file_round_trip(l);
  }
}

TEST(Phases, ResumeGivesTheSameBytes) {
  Progress::set_enabled(false);
  const MotionDatabase src = test_fixture::procedural_database(0.4, 4.0);
  PhaseOptions o = test_options();
  o.schedule.epochs = 2;
  MotionDatabase a = src, b = src;
  const std::string da = temp_dir("ra"), db = temp_dir("rb");
  label_phases(a, o, da, false);
  o.schedule.epochs = 1;
  label_phases(b, o, db, false);
  o.schedule.epochs = 2;
  label_phases(b, o, db, true);
  EXPECT_TRUE(a.phases.phase == b.phases.phase);
  EXPECT_TRUE(a.phases.amplitude == b.phases.amplitude);
  std::filesystem::remove_all(da);
  std::filesystem::remove_all(db);
}

// Every weight of the autoencoder moves its loss: no parameter whose true
// gradient is 0 (a bias before the centring over time was one; Adam turns
// the rounding noise of such a gradient into steps of +-lr, so the weight
// random-walks, differently for every summation order: 2 ranks, another BLAS).
TEST(Phases, EveryAutoencoderWeightHasAGradient) {
  torch::manual_seed(3);
  PaeOptions o;
  o.input_channels = 12;
  Pae pae(o);
  const torch::Tensor x = torch::randn({16, o.input_channels, o.window});
  const PaeOutput out = pae->forward(x);
  torch::mse_loss(out.reconstruction, x).backward();
  float largest = 0.0f;
  for (const auto& p : pae->named_parameters()) largest = std::max(largest, p.value().grad().abs().max().item<float>());
  ASSERT_GT(largest, 0.0f);
  for (const auto& p : pae->named_parameters()) {
    EXPECT_GT(p.value().grad().abs().max().item<float>(), 1e-4f * largest) << p.key() << ": a gradient of about 0";
  }
}

// Labelling runs the encoder alone: the same phases, frequencies, amplitudes
// and offsets as the whole autoencoder's, bit for bit.
TEST(Phases, TheEncoderAloneGivesTheAutoencodersPhasesBitForBit) {
  torch::manual_seed(4);
  PaeOptions o;
  o.input_channels = 12;
  Pae pae(o);
  pae->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::randn({9, o.input_channels, o.window});
  const PaeOutput whole = pae->forward(x), enc = pae->encode(x);
  EXPECT_FALSE(enc.reconstruction.defined());
  EXPECT_TRUE(torch::equal(whole.latent, enc.latent));
  EXPECT_TRUE(torch::equal(whole.phase, enc.phase));
  EXPECT_TRUE(torch::equal(whole.frequency, enc.frequency));
  EXPECT_TRUE(torch::equal(whole.amplitude, enc.amplitude));
  EXPECT_TRUE(torch::equal(whole.offset, enc.offset));
}

}  // namespace
}  // namespace trajaug
