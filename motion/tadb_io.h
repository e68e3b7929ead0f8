#pragma once
// The .tadb file: trajaug's motion database on disk.
//
//   offset 0  char[4]  "TADB"
//          4  uint32   format version (kTadbVersion)
//          8  uint64   body size in bytes
//         16  body     (little-endian; layout in docs/FORMATS.md)
//   16+size   uint32   CRC-32 of every byte before it
//
// (the shared framing of motion/file_io.h: begin_frame/end_frame, unframe).
// Written to a temporary name and renamed. The loader refuses a file that is
// short, corrupt (CRC or inner sizes), of another version, or whose values are
// non-finite, naming the file and the fault.

#include <cstdint>
#include <string>
#include <vector>

#include "motion/database.h"

namespace trajaug {

// Version 2 adds the optional feature normalisation after the ranges; version 1
// files (without it) are still read.
constexpr uint32_t kTadbVersion = 3;

std::vector<uint8_t> serialize_tadb(const MotionDatabase& db);
MotionDatabase deserialize_tadb(const uint8_t* data, size_t size, const std::string& source);

void save_tadb(const std::string& path, const MotionDatabase& db);
MotionDatabase load_tadb(const std::string& path);

// True if the file starts with the .tadb magic (used by `trajaug info`).
bool is_tadb_file(const std::string& path);

}  // namespace trajaug
