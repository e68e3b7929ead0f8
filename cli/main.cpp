#include "cli/app.h"

int main(int argc, char** argv) { return trajaug::run_cli(argc, argv); }
