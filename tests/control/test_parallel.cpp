// motion/parallel.h (tested here: the control kit's suite links trajaug_motion).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "motion/error.h"
#include "motion/parallel.h"

namespace trajaug {
namespace {

struct Custom : std::runtime_error {
  int index;
  explicit Custom(int i) : std::runtime_error("custom " + std::to_string(i)), index(i) {}
};

TEST(ParallelFor, VisitsEveryIndexOnce) {
  for (int threads : {-3, 0, 1, 2, 3, 8, 5000}) {
    const size_t n = 1000;
    std::vector<std::atomic<int>> visits(n);
    parallel_for(n, threads, [&](size_t i) { visits[i].fetch_add(1); });
    for (size_t i = 0; i < n; ++i) ASSERT_EQ(visits[i].load(), 1) << "index " << i << ", " << threads << " threads";
  }
}

TEST(ParallelFor, NothingToDoCallsNothing) {
  bool called = false;
  parallel_for(0, 4, [&](size_t) { called = true; });
  EXPECT_FALSE(called);
}

TEST(ParallelFor, OneThreadRunsInOrderOnTheCallingThread) {
  std::vector<size_t> order;
  const std::thread::id caller = std::this_thread::get_id();
  bool same_thread = true;
  parallel_for(50, 1, [&](size_t i) {
    order.push_back(i);
    same_thread = same_thread && std::this_thread::get_id() == caller;
  });
  ASSERT_EQ(order.size(), 50u);
  for (size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
  EXPECT_TRUE(same_thread);
}

// Per-index work of uneven cost writing its own slot: any thread count gives
// the same bytes.
TEST(ParallelFor, SameResultsForOneAndManyThreads) {
  auto run = [](int threads) {
    std::vector<double> out(777);
    parallel_for(out.size(), threads, [&](size_t i) {
      double x = static_cast<double>(i) + 0.5;
      for (size_t k = 0; k < (i % 13) * 200; ++k) x = x * 1.0000001 + 1e-9 * static_cast<double>(k);
      out[i] = x;
    });
    return out;
  };
  const std::vector<double> one = run(1);
  for (int t : {2, 4, 7}) EXPECT_EQ(run(t), one) << t << " threads";
}

TEST(ParallelFor, RethrowsTheExceptionOnTheCallingThreadUnchanged) {
  for (int threads : {1, 4}) {
    try {
      parallel_for(100, threads, [](size_t i) {
        if (i == 42) fail("job {} failed", i);
      });
      ADD_FAILURE() << "no exception";
    } catch (const Error& e) {
      EXPECT_STREQ(e.what(), "job 42 failed");
    }
    try {
      parallel_for(100, threads, [](size_t i) {
        if (i == 7) throw Custom(static_cast<int>(i));
      });
      ADD_FAILURE() << "no exception";
    } catch (const Custom& e) {  // the type survives, not just the message
      EXPECT_EQ(e.index, 7);
    }
  }
}

TEST(ParallelFor, OneThreadStopsAtTheFirstError) {
  std::vector<size_t> visited;
  EXPECT_THROW(parallel_for(100, 1,
                            [&](size_t i) {
                              visited.push_back(i);
                              if (i == 3) throw std::runtime_error("stop");
                            }),
               std::runtime_error);
  EXPECT_EQ(visited, (std::vector<size_t>{0, 1, 2, 3}));
}

// After an error no worker starts new work, and the caller hears of it only
// once every worker has finished what it was running.
TEST(ParallelFor, ManyThreadsStopTakingWorkAndFinishBeforeTheRethrow) {
  const int threads = 4;
  const size_t n = 10000;
  std::atomic<int> started{0}, running{0};
  std::atomic<bool> thrown{false};
  try {
    parallel_for(n, threads, [&](size_t i) {
      started.fetch_add(1);
      running.fetch_add(1);
      if (i == 0) {
        thrown.store(true);
        running.fetch_sub(1);
        throw std::runtime_error("first");
      }
      // Every other job takes a while, so some are in flight at the throw.
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      running.fetch_sub(1);
    });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "first");
    EXPECT_EQ(running.load(), 0);  // nobody is still inside a body
  }
  EXPECT_TRUE(thrown.load());
  // Index 0 is the first handed out, so the error comes before almost all of
  // the work: each worker finishes at most the job it holds (a loose bound,
  // for a loaded machine; without the stop all 10000 run, taking 5 s).
  EXPECT_LT(started.load(), 1000);
}

TEST(ParallelFor, TheFirstOfSeveralErrorsWins) {
  // With one thread "first" is the lowest failing index.
  try {
    parallel_for(10, 1, [](size_t i) {
      if (i >= 4) throw Custom(static_cast<int>(i));
    });
    ADD_FAILURE() << "no exception";
  } catch (const Custom& e) {
    EXPECT_EQ(e.index, 4);
  }
}

// Two jobs fail on two threads, index 0 first in time: its error is the one
// rethrown, not the later one (waits are bounded, so a scheduling surprise
// can only make the test weaker, never hang it).
TEST(ParallelFor, TheFirstErrorInTimeWinsAcrossThreads) {
  std::atomic<bool> one_started{false}, zero_thrown{false};
  auto wait_for = [](const std::atomic<bool>& flag) {
    for (int k = 0; k < 1000 && !flag.load(); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  };
  try {
    parallel_for(2, 2, [&](size_t i) {
      if (i == 0) {
        wait_for(one_started);
        zero_thrown.store(true);
        throw Custom(0);
      }
      one_started.store(true);
      wait_for(zero_thrown);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      throw Custom(1);
    });
    ADD_FAILURE() << "no exception";
  } catch (const Custom& e) {
    EXPECT_EQ(e.index, 0);
  }
}

}  // namespace
}  // namespace trajaug
