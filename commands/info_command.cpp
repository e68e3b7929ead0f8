// `trajaug info`.

#include <iostream>

#include "commands/commands.h"
#include "commands/info.h"

namespace trajaug {

void run_info(const InfoArgs& a, const Config&) { std::cout << describe_file(a.file, a.profile, a.contact_thresholds); }

}  // namespace trajaug
