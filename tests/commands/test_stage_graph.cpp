// reproduce's stage graph (commands/stage_graph.h): order, concurrency, the
// cache, and a failing stage that stops the others and names itself.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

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
