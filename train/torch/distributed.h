#pragma once
// The data-parallel process group of a training run (docs/DISTRIBUTED.md,
// "Data-parallel training"): PyTorch's c10d ProcessGroupGloo behind a small
// interface, so that no other header sees LibTorch's distributed side.
//
// The group follows torchrun's convention: RANK, WORLD_SIZE, LOCAL_RANK,
// MASTER_ADDR, MASTER_PORT; rank 0 hosts the TCPStore that the ranks meet at.
// With WORLD_SIZE unset or 1 it is a single process and every collective is a
// no-op. TRAJAUG_DIST_TIMEOUT_S (default 60) bounds the rendezvous and every
// collective: a rank that died or hangs makes the others throw Error within it.
//
// Collectives are blocking and must be called by every rank in the same order
// with the same sizes. They throw trajaug::Error naming this rank and `what`
// (e.g. "step 37: gradient all-reduce") when a peer is gone.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace trajaug {

// The environment's settings (validated: a clear Error on a malformed value).
struct DistributedEnv {
  int rank = 0, world_size = 1, local_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  double timeout_s = 60.0;
  // Reads RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT, TRAJAUG_DIST_TIMEOUT_S.
  static DistributedEnv from_environment();
};

class ProcessGroup {
 public:
  // Joins the group (blocks until every rank has arrived, or the timeout).
  explicit ProcessGroup(const DistributedEnv& env);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return env_.rank; }
  int world_size() const { return env_.world_size; }
  bool is_root() const { return env_.rank == 0; }
  bool distributed() const { return env_.world_size > 1; }
  const DistributedEnv& env() const { return env_; }

  // data[0, n) <- the element-wise sum over the ranks.
  void allreduce_sum(float* data, size_t n, const std::string& what);
  // data[0, bytes) <- rank `root`'s bytes.
  void broadcast(void* data, size_t bytes, const std::string& what, int root = 0);
  // A vector whose size only `root` knows: resized on the others.
  void broadcast(std::vector<float>& v, const std::string& what, int root = 0);
  void broadcast(std::string& s, const std::string& what, int root = 0);
  void barrier(const std::string& what);

 private:
  struct Impl;
  DistributedEnv env_;
  std::unique_ptr<Impl> impl_;
};

// The process's group, joined on first use from the environment and kept for
// the life of the process (a rendezvous per trainer would need a port each).
ProcessGroup& process_group();

// The slice of a global batch that this rank trains on: the config's batch is
// the global batch; rank r takes items [begin, begin + size). Throws Error
// when `global` does not split evenly across the ranks.
struct BatchShard {
  int begin = 0, size = 0, global = 0;
};
BatchShard batch_shard(const ProcessGroup& group, int global, const std::string& who);

}  // namespace trajaug
