// reproduce's stage graph (commands/stage_graph.h): order, concurrency, the
// cache, and a failing stage that stops the others and names itself.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "commands/stage_graph.h"
#include "motion/file_io.h"
#include "tests/error_of.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
namespace fs = std::filesystem;

std::string temp_dir(const std::string& name) {
  const std::string dir = (fs::temp_directory_path() / ("trajaug_stage_graph_" + name)).string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string read(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Waits up to `seconds` for a file to appear.
bool appears(const std::string& path, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (fs::exists(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

StageGraphOptions options_in(const std::string& dir, int jobs) {
  StageGraphOptions o;
  o.jobs = jobs;
  o.cache_dir = dir + "/cache";
  o.log_dir = dir + "/logs";
  o.poll_s = 0.01;
  return o;
}

// A chain a -> b and an independent c: b reads a's output; c and a run at
// once with two jobs (each waits for the other's start file, so with one job
// the first would time out and fail); a second run finds all current; a
// removed output reruns that stage only (keys do not change).
TEST(StageGraph, RunsAfterItsInputsConcurrentlyAndCaches) {
  const std::string dir = temp_dir("order");
  StageGraph g;
  g.add({"a", "ka", {dir + "/a.txt"}, {}, [&] {
           write(dir + "/a.started", "");
           if (!appears(dir + "/c.started", 20.0)) throw std::runtime_error("c never started beside a");
           write(dir + "/a.txt", "A");
         }, {}});
  g.add({"b", "kb", {dir + "/b.txt"}, {"a"}, [&] { write(dir + "/b.txt", read(dir + "/a.txt") + "B"); }, {}});
  g.add({"c", "kc", {dir + "/c.txt"}, {}, [&] {
           write(dir + "/c.started", "");
           if (!appears(dir + "/a.started", 20.0)) throw std::runtime_error("a never started beside c");
           write(dir + "/c.txt", "C");
         }, {}});
  const StageGraphResult r = g.run(options_in(dir, 2));
  EXPECT_EQ(read(dir + "/b.txt"), "AB");
  ASSERT_EQ(r.ran.size(), 3u);
  EXPECT_EQ(r.ran.back(), "b");
  EXPECT_EQ(read(dir + "/cache/b.key"), "kb\n");
  // The stage's own log holds what it printed.
  EXPECT_TRUE(fs::exists(dir + "/logs/a.log"));

  const StageGraphResult again = g.run(options_in(dir, 2));
  EXPECT_TRUE(again.ran.empty());
  EXPECT_EQ(again.current.size(), 3u);

  fs::remove(dir + "/b.txt");
  const StageGraphResult redo = g.run(options_in(dir, 1));
  ASSERT_EQ(redo.ran.size(), 1u);
  EXPECT_EQ(redo.ran[0], "b");
  EXPECT_EQ(read(dir + "/b.txt"), "AB");
}

// One job runs one stage at a time: the two stages that wait for each other
// cannot both start, so the first fails — and says so.
TEST(StageGraph, OneJobRunsOneStageAtATime) {
  const std::string dir = temp_dir("one_job");
  StageGraph g;
  for (const char* name : {"x", "y"}) {
    const std::string other = std::string(name) == "x" ? "y" : "x";
    g.add({name, "k", {dir + "/" + name + ".txt"}, {}, [dir, name, other] {
             write(dir + "/" + name + ".started", "");
             if (appears(dir + "/" + other + ".started", 0.5)) throw std::runtime_error("two stages ran at once");
             fs::remove(dir + "/" + name + ".started");
             write(dir + "/" + name + ".txt", "");
           }, {}});
  }
  const StageGraphResult r = g.run(options_in(dir, 1));
  EXPECT_EQ(r.ran.size(), 2u);
}

// Of the ready stages, the one with the longest estimated path to the end
// starts first: "long" (cheap itself, but an expensive stage follows it) runs
// before "short", which was added first; a cost that throws counts as 1.
TEST(StageGraph, TheLongestPathToTheEndStartsFirst) {
  const std::string dir = temp_dir("priority");
  StageGraph g;
  auto touch = [dir](const std::string& n) { return [dir, n] { write(dir + "/" + n, ""); }; };
  g.add({"short", "k", {dir + "/short"}, {}, touch("short"), [] { return 5.0; }});
  g.add({"long", "k", {dir + "/long"}, {}, touch("long"), [] { return 1.0; }});
  g.add({"tail", "k", {dir + "/tail"}, {"long"}, touch("tail"), []() -> double { throw std::runtime_error("no input yet"); }});
  g.add({"heavy", "k", {dir + "/heavy"}, {"tail"}, touch("heavy"), [] { return 100.0; }});
  const StageGraphResult r = g.run(options_in(dir, 1));
  EXPECT_EQ(r.ran, (std::vector<std::string>{"long", "tail", "heavy", "short"}));
}

// A failing stage stops the graph: the error names the stage, its message and
// its log; a stage running beside it is stopped (it never writes its output or
// its key); stages after it never start; the key of the failed one is absent,
// so a rerun redoes it.
TEST(StageGraph, AFailingStageStopsTheOthersAndNamesItself) {
  const std::string dir = temp_dir("fail");
  StageGraph g;
  g.add({"slow", "ks", {dir + "/slow.txt"}, {}, [&] {
           std::this_thread::sleep_for(std::chrono::seconds(60));
           write(dir + "/slow.txt", "");
         }, {}});
  g.add({"bad", "kb", {dir + "/bad.txt"}, {}, [] { throw std::runtime_error("the input is broken at frame 7"); }, {}});
  g.add({"later", "kl", {dir + "/later.txt"}, {"bad"}, [&] { write(dir + "/later.txt", ""); }, {}});
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of([&] { g.run(options_in(dir, 2)); });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_NE(e.find("stage bad failed (exit status 1)"), std::string::npos) << e;
  EXPECT_NE(e.find("the input is broken at frame 7"), std::string::npos) << e;
  EXPECT_NE(e.find(dir + "/logs/bad.log"), std::string::npos) << e;
  EXPECT_LT(secs, 50.0) << "the slow stage was not stopped";
  EXPECT_FALSE(fs::exists(dir + "/slow.txt"));
  EXPECT_FALSE(fs::exists(dir + "/cache/slow.key"));
  EXPECT_FALSE(fs::exists(dir + "/cache/bad.key"));
  EXPECT_FALSE(fs::exists(dir + "/later.txt"));
}

// A stage that returns without writing an output it promised fails, naming it.
TEST(StageGraph, AMissingOutputIsAFailure) {
  const std::string dir = temp_dir("missing");
  StageGraph g;
  g.add({"lazy", "k", {dir + "/promised.bin"}, {}, [] {}, {}});
  const std::string e = error_of([&] { g.run(options_in(dir, 1)); });
  EXPECT_NE(e.find("lazy"), std::string::npos) << e;
  EXPECT_NE(e.find("promised.bin"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(dir + "/cache/lazy.key"));
}

// Whether a process (this one or another) waits in /proc/locks for a flock
// on `path` (a blocked request is listed with "->" before its type).
bool someone_waits_for(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;
  std::ifstream in("/proc/locks");
  const std::string inode = ":" + std::to_string(st.st_ino) + " ";
  for (std::string line; std::getline(in, line);) {
    if (line.find("->") != std::string::npos && line.find("FLOCK") != std::string::npos &&
        line.find(inode) != std::string::npos) {
      return true;
    }
  }
  return false;
}

bool waiter_appears(const std::string& lock_path, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < until) {
    if (someone_waits_for(lock_path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// run_one (reproduce --stage): a stage whose input is not current is refused,
// naming the input and why; once the input is current it runs and writes its
// key; then it is current and skipped; an input made with another key (another
// config) is refused again; an unknown name lists the stages.
TEST(StageGraph, RunOneNeedsCurrentInputsAndSkipsACurrentStage) {
  const std::string dir = temp_dir("run_one");
  int made_b = 0;
  StageGraph g;
  g.add({"a", "ka", {dir + "/a.txt"}, {}, [&] { write(dir + "/a.txt", "A"); }, {}});
  g.add({"b", "kb", {dir + "/b.txt"}, {"a"}, [&] {
           ++made_b;
           write(dir + "/b.txt", read(dir + "/a.txt") + "B");
         }, {}});
  const StageGraphOptions o = options_in(dir, 1);
  const std::string e = error_of([&] { g.run_one("b", o); });
  EXPECT_NE(e.find("stage b reads the outputs of stage a, which is not current"), std::string::npos) << e;
  EXPECT_NE(e.find(dir + "/cache/a.key is absent"), std::string::npos) << e;
  EXPECT_NE(e.find("--stage a"), std::string::npos) << e;
  EXPECT_EQ(made_b, 0);

  EXPECT_TRUE(g.run_one("a", o).ran);
  const StageRunOneResult b = g.run_one("b", o);
  EXPECT_TRUE(b.ran);
  EXPECT_FALSE(b.waited);
  EXPECT_EQ(read(dir + "/b.txt"), "AB");
  EXPECT_EQ(read(dir + "/cache/b.key"), "kb\n");
  EXPECT_TRUE(fs::exists(dir + "/cache/b.lock"));
  EXPECT_FALSE(g.run_one("b", o).ran);  // current: skipped
  EXPECT_EQ(made_b, 1);
  EXPECT_EQ(g.why_not_current("b", o.cache_dir), "");

  write(dir + "/cache/a.key", "another\n");
  const std::string other = error_of([&] { g.run_one("b", o); });
  EXPECT_NE(other.find("holds key another, but the config and inputs give ka"), std::string::npos) << other;
  fs::remove(dir + "/a.txt");
  EXPECT_NE(g.why_not_current("a", o.cache_dir).find("key another"), std::string::npos);
  write(dir + "/cache/a.key", "ka\n");
  EXPECT_NE(g.why_not_current("a", o.cache_dir).find("its output " + dir + "/a.txt is missing"), std::string::npos);

  const std::string unknown = error_of([&] { g.run_one("c", o); });
  EXPECT_NE(unknown.find("no stage 'c'; the stages are: a, b"), std::string::npos) << unknown;
}

// A stage that throws: run_one names it and its message, and leaves no key.
TEST(StageGraph, RunOneFailureLeavesNoKey) {
  const std::string dir = temp_dir("run_one_fail");
  StageGraph g;
  g.add({"bad", "k", {dir + "/bad.txt"}, {}, [] { throw std::runtime_error("frame 3 is broken"); }, {}});
  g.add({"lazy", "k", {dir + "/lazy.txt"}, {}, [] {}, {}});
  const StageGraphOptions o = options_in(dir, 1);
  const std::string e = error_of([&] { g.run_one("bad", o); });
  EXPECT_NE(e.find("stage bad failed: frame 3 is broken"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(dir + "/cache/bad.key"));
  const std::string lazy = error_of([&] { g.run_one("lazy", o); });
  EXPECT_NE(lazy.find("did not write " + dir + "/lazy.txt"), std::string::npos) << lazy;
  EXPECT_FALSE(fs::exists(dir + "/cache/lazy.key"));
}

// Two writers of one stage (two `--stage a` on two machines): the first runs
// it holding a.lock; the second, started while it runs, waits for the lock
// (seen in /proc/locks), then finds the stage current and skips it. The stage
// ran once.
TEST(StageGraph, TheSecondWriterWaitsForTheLockAndSkips) {
  const std::string dir = temp_dir("two_writers");
  std::atomic<int> made{0};
  StageGraph g;
  g.add({"a", "ka", {dir + "/a.txt"}, {}, [&] {
           ++made;
           write(dir + "/a.started", "");
           if (!appears(dir + "/go", 30.0)) throw std::runtime_error("never told to go on");
           write(dir + "/a.txt", "A");
         }, {}});
  const StageGraphOptions o = options_in(dir, 1);
  StageRunOneResult first, second;
  std::string first_error, second_error;
  std::thread t1([&] {
    try {
      first = g.run_one("a", o);
    } catch (const std::exception& e) {
      first_error = e.what();
    }
  });
  ASSERT_TRUE(appears(dir + "/a.started", 30.0));
  std::thread t2([&] {
    try {
      second = g.run_one("a", o);
    } catch (const std::exception& e) {
      second_error = e.what();
    }
  });
  const bool waiting = waiter_appears(dir + "/cache/a.lock", 30.0);
  write(dir + "/go", "");
  t1.join();
  t2.join();
  ASSERT_TRUE(waiting) << "the second writer never waited for " << dir << "/cache/a.lock";
  EXPECT_EQ(first_error, "");
  EXPECT_EQ(second_error, "");
  EXPECT_TRUE(first.ran);
  EXPECT_FALSE(first.waited);
  EXPECT_FALSE(second.ran);
  EXPECT_TRUE(second.waited);
  EXPECT_EQ(made.load(), 1);
  EXPECT_EQ(read(dir + "/cache/a.key"), "ka\n");
}

// The single-process chain takes the same locks: while another process holds
// a.lock, a's child waits; the other finishes the stage (outputs, then the
// key) and lets go; the chain counts a as current (its make never ran: no
// marker) and runs b after it.
TEST(StageGraph, TheChainWaitsForALockHeldElsewhere) {
  const std::string dir = temp_dir("chain_lock");
  StageGraph g;
  g.add({"a", "ka", {dir + "/a.txt"}, {}, [&] {
           write(dir + "/a.made_by_chain", "");
           write(dir + "/a.txt", "chain");
         }, {}});
  g.add({"b", "kb", {dir + "/b.txt"}, {"a"}, [&] { write(dir + "/b.txt", read(dir + "/a.txt") + "B"); }, {}});
  const StageGraphOptions o = options_in(dir, 1);
  fs::create_directories(o.cache_dir);
  // The other process (forked before the chain, so no child of the chain
  // inherits its lock).
  const pid_t other = ::fork();
  ASSERT_GE(other, 0);
  if (other == 0) {
    int rc = 0;
    {
      const StageLock held(o.cache_dir, "a");
      write(dir + "/held", "");
      if (appears(dir + "/release", 30.0)) {
        write(dir + "/a.txt", "other");
        write_file_atomic(o.cache_dir + "/a.key", "ka\n", 3);
      } else {
        rc = 2;
      }
    }
    _exit(rc);
  }
  ASSERT_TRUE(appears(dir + "/held", 30.0));
  StageGraphResult r;
  std::string error;
  std::thread chain([&] {
    try {
      r = g.run(o);
    } catch (const std::exception& e) {
      error = e.what();
    }
  });
  const bool waiting = waiter_appears(o.cache_dir + "/a.lock", 30.0);
  write(dir + "/release", "");
  int status = 0;
  ::waitpid(other, &status, 0);
  chain.join();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  ASSERT_TRUE(waiting) << "the chain's child never waited for the lock";
  EXPECT_EQ(error, "");
  EXPECT_EQ(r.current, (std::vector<std::string>{"a"}));
  EXPECT_EQ(r.ran, (std::vector<std::string>{"b"}));
  EXPECT_FALSE(fs::exists(dir + "/a.made_by_chain"));
  EXPECT_EQ(read(dir + "/b.txt"), "otherB");
}

TEST(StageGraph, RefusesABadGraph) {
  StageGraph g;
  g.add({"a", "k", {}, {}, [] {}, {}});
  EXPECT_NE(error_of([&] { g.add({"a", "k", {}, {}, [] {}, {}}); }).find("added twice"), std::string::npos);
  EXPECT_NE(error_of([&] { g.add({"b", "k", {}, {"nope"}, [] {}, {}}); }).find("'nope'"), std::string::npos);
  EXPECT_NE(error_of([&] { g.add({"../x", "k", {}, {}, [] {}, {}}); }).find("must be letters"), std::string::npos);
  EXPECT_NE(error_of([&] { g.add({"c", "k", {}, {}, nullptr, {}}); }).find("nothing to run"), std::string::npos);
  StageGraphOptions o;
  o.jobs = 0;
  EXPECT_NE(error_of([&] { g.run(o); }).find("jobs 0"), std::string::npos);
}

}  // namespace
}  // namespace trajaug
