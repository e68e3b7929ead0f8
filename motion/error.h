#pragma once
// trajaug::Error: the one exception type for bad input (files, YAML, command line,
// data). Its message says what failed, where, what was expected and what was found.
// main() catches it, logs it and exits non-zero.

#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>

namespace trajaug {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Throws Error with a fmt-formatted message.
template <typename... Args>
[[noreturn]] void fail(fmt::format_string<Args...> format, Args&&... args) {
  throw Error(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace trajaug
