#pragma once
// Base64 (RFC 4648, the standard alphabet, '=' padding, no line breaks): how
// the player's clip data travels inside a .js file that a page loads with
// <script src> (file:// pages may not fetch() local files).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace trajaug {

std::string base64_encode(const uint8_t* data, size_t size);
// Throws Error naming `source` and the offset of the first character outside
// the alphabet, a length that is not a multiple of 4, or misplaced padding.
std::vector<uint8_t> base64_decode(std::string_view text, const std::string& source);

}  // namespace trajaug
