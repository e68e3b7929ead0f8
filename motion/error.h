#pragma once
// trajaug::Error: the one exception type for bad input (files, YAML, command line,
// data). Its message says what failed, where, what was expected and what was found.
// main() catches it, logs it and exits non-zero.

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>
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

// A name or token as it may appear in a message: at most `max_bytes` bytes (cut
// at a UTF-8 character boundary), longer ones followed by "... (N bytes)", so a
// hostile 10 MB joint name gives a short message.
inline std::string shorten(std::string_view text, size_t max_bytes = 64) {
  if (text.size() <= max_bytes) return std::string(text);
  size_t cut = max_bytes;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0u) == 0x80u) --cut;
  return fmt::format("{}... ({} bytes)", text.substr(0, cut), text.size());
}

}  // namespace trajaug
