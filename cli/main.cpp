#include <malloc.h>

#include "cli/app.h"

int main(int argc, char** argv) {
  // glibc's defaults mmap and unmap every large temporary, and the page faults
  // dominate small-batch training (Adam's step ~13 ms instead of ~1 ms on a
  // 0.7 M parameter net here): keep freed memory in the heap instead.
  mallopt(M_MMAP_THRESHOLD, 256 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
  return trajaug::run_cli(argc, argv);
}
