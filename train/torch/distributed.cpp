// ProcessGroup on c10d's TCPStore + ProcessGroupGloo (train/torch/distributed.h).

#include "train/torch/distributed.h"

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <limits>

#include <spdlog/spdlog.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/torch.h>

#include "motion/error.h"

namespace trajaug {

namespace {

// An integer environment variable in [lo, hi]; `fallback` when unset or empty.
int64_t env_int(const char* name, int64_t fallback, int64_t lo, int64_t hi) {
  const char* s = std::getenv(name);
  if (s == nullptr || *s == '\0') return fallback;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s, &end, 10);
  if (errno != 0 || end == s || *end != '\0' || v < lo || v > hi) {
    fail("environment: {}='{}': expected an integer in [{}, {}]", name, shorten(s), lo, hi);
  }
  return v;
}

}  // namespace

DistributedEnv DistributedEnv::from_environment() {
  DistributedEnv e;
  e.world_size = static_cast<int>(env_int("WORLD_SIZE", 1, 1, 1 << 20));
  e.rank = static_cast<int>(env_int("RANK", 0, 0, 1 << 20));
  e.local_rank = static_cast<int>(env_int("LOCAL_RANK", e.rank, 0, 1 << 20));
  if (e.rank >= e.world_size) fail("environment: RANK={} is not below WORLD_SIZE={}", e.rank, e.world_size);
  if (e.world_size > 1 && std::getenv("RANK") == nullptr) {
    fail("environment: WORLD_SIZE={} but RANK is unset (torchrun's convention: every process gets RANK, WORLD_SIZE, "
         "MASTER_ADDR, MASTER_PORT; or run under `trajaug launch`)", e.world_size);
  }
  if (const char* a = std::getenv("MASTER_ADDR"); a != nullptr && *a != '\0') e.master_addr = a;
  e.master_port = static_cast<int>(env_int("MASTER_PORT", 29500, 1, 65535));
  if (const char* t = std::getenv("TRAJAUG_DIST_TIMEOUT_S"); t != nullptr && *t != '\0') {
    char* end = nullptr;
    const double v = std::strtod(t, &end);
    if (end == t || *end != '\0' || !std::isfinite(v) || v < 1.0 || v > 86400.0) {
      fail("environment: TRAJAUG_DIST_TIMEOUT_S='{}': expected seconds in [1, 86400]", shorten(t));
    }
    e.timeout_s = v;
  }
  return e;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

namespace {

[[noreturn]] void lost(const DistributedEnv& e, const std::string& what, const std::exception& x) {
  fail("distributed training, rank {} of {}: {} failed: {}\n  Another rank has probably exited or stopped responding "
       "(collective timeout {:.0f} s, TRAJAUG_DIST_TIMEOUT_S). Rank 0 writes the checkpoints atomically: the last one "
       "is intact; rerun with --resume (any world size).",
       e.rank, e.world_size, what, x.what(), e.timeout_s);
}

}  // namespace

ProcessGroup::ProcessGroup(const DistributedEnv& env) : env_(env) {
  if (env_.world_size <= 1) return;
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(env_.timeout_s * 1000.0));
  impl_ = std::make_unique<Impl>();
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(env_.master_port);
    so.isServer = env_.rank == 0;
    so.numWorkers = static_cast<size_t>(env_.world_size);
    so.waitWorkers = true;
    so.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(env_.master_addr, so);
    auto opts = c10d::ProcessGroupGloo::Options::create(timeout);
    opts->threads = 1;  // one collective at a time: no worker to spare the cores for
    // The transport binds to this machine: the interface GLOO_SOCKET_IFNAME
    // names, loopback when the master is local, else the host name's address.
    const char* ifname = std::getenv("GLOO_SOCKET_IFNAME");
    if (ifname != nullptr && *ifname != '\0') {
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    } else if (env_.master_addr == "127.0.0.1" || env_.master_addr == "localhost") {
      opts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      opts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env_.rank, env_.world_size, opts);
  } catch (const std::exception& x) {
    fail("distributed training, rank {} of {}: cannot join the group at {}:{} within {:.0f} s: {}\n  Every rank needs "
         "the same MASTER_ADDR, MASTER_PORT and WORLD_SIZE, and rank 0 must be running (it hosts the store).",
         env_.rank, env_.world_size, env_.master_addr, env_.master_port, env_.timeout_s, x.what());
  }
  spdlog::info("distributed training: rank {} of {} (local rank {}), store {}:{}, Gloo, timeout {:.0f} s", env_.rank,
               env_.world_size, env_.local_rank, env_.master_addr, env_.master_port, env_.timeout_s);
}

ProcessGroup::~ProcessGroup() = default;

void ProcessGroup::allreduce_sum(float* data, size_t n, const std::string& what) {
  if (!impl_ || n == 0) return;
  std::vector<at::Tensor> t{torch::from_blob(data, {static_cast<int64_t>(n)}, torch::kFloat32)};
  try {
    impl_->group->allreduce(t)->wait();
  } catch (const std::exception& x) {
    lost(env_, what, x);
  }
}

void ProcessGroup::broadcast(void* data, size_t bytes, const std::string& what, int root) {
  if (!impl_ || bytes == 0) return;
  std::vector<at::Tensor> t{torch::from_blob(data, {static_cast<int64_t>(bytes)}, torch::kUInt8)};
  c10d::BroadcastOptions o;
  o.rootRank = root;
  try {
    impl_->group->broadcast(t, o)->wait();
  } catch (const std::exception& x) {
    lost(env_, what, x);
  }
}

void ProcessGroup::broadcast(std::vector<float>& v, const std::string& what, int root) {
  if (!impl_) return;
  uint64_t n = v.size();
  broadcast(&n, sizeof n, what, root);
  v.resize(static_cast<size_t>(n));
  broadcast(v.data(), v.size() * sizeof(float), what, root);
}

void ProcessGroup::broadcast(std::string& s, const std::string& what, int root) {
  if (!impl_) return;
  uint64_t n = s.size();
  broadcast(&n, sizeof n, what, root);
  s.resize(static_cast<size_t>(n));
  broadcast(s.data(), s.size(), what, root);
}

void ProcessGroup::barrier(const std::string& what) {
  if (!impl_) return;
  try {
    impl_->group->barrier()->wait();
  } catch (const std::exception& x) {
    lost(env_, what, x);
  }
}

ProcessGroup& process_group() {
  static ProcessGroup group(DistributedEnv::from_environment());
  return group;
}

BatchShard batch_shard(const ProcessGroup& group, int global, const std::string& who) {
  const int w = group.world_size();
  if (global % w != 0) {
    fail("{}: the batch of {} does not split evenly across {} ranks (WORLD_SIZE); the config's batch is the global "
         "batch: use a multiple of {}",
         who, global, w, w);
  }
  BatchShard s;
  s.global = global;
  s.size = global / w;
  s.begin = group.rank() * s.size;
  return s;
}

}  // namespace trajaug
