// The LibTorch commands in a build without LibTorch: each refuses the same way.

#include "commands/commands.h"
#include "motion/error.h"

namespace trajaug {

namespace {

[[noreturn]] void needs_libtorch(const char* command) {
  fail("{}: this build has no LibTorch (configure with -DTRAJAUG_WITH_TORCH=ON)", command);
}

}  // namespace

void run_phases(const PhasesArgs&, const Config&) { needs_libtorch("phases"); }
void run_train_mann(const TrainArgs&, const Config&) { needs_libtorch("train mann"); }
void run_train_lmm(const TrainArgs&, const Config&) { needs_libtorch("train lmm"); }
void run_reproduce_command(const ReproduceArgs&, const Config&) { needs_libtorch("reproduce"); }

}  // namespace trajaug
