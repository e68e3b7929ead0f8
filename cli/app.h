#pragma once
// The trajaug command line: parses with CLI11 and wires to library functions.
// run_cli returns the process exit code; bad input is logged (one line naming
// file, line or key) and gives exit code 1, a usage error 2.

namespace trajaug {

int run_cli(int argc, char** argv);

}  // namespace trajaug
