#pragma once
// The .tadb file: trajaug's motion database on disk (layout in docs/FORMATS.md).
//
// Version 4 (written) is a sequence of segments, each
//
//   char[4] tag, uint32 value, uint64 payload size, payload,
//   uint32 CRC-32 of the segment's bytes before it,
//
// a header "TADB" (value: the version; the same first 16 bytes as the shared
// framing of motion/file_io.h), then chunks "CHNK" (value: the chunk's index)
// of `chunk_frames` frames each (the last one shorter) holding the per-frame
// arrays, then a trailer "TEND" (value: the chunk count) with the ranges and
// the feature normalisation. Every byte is covered by exactly one CRC. Chunk
// boundaries depend only on the chunk size, never on how the frames were
// appended, so save_tadb() and a TadbWriter fed the same frames in any pieces
// write the same bytes. The header's frame count and CRC are patched when the
// writer commits.
//
// Everything is written to PATH.tmp.PID and renamed into place on commit. The
// loader reads version 4 chunk by chunk straight into the database's arrays
// (peak memory: the database itself), refusing a file that is short, corrupt
// (a segment's CRC, tag, index or size), of another version, or whose values
// are non-finite or implausible, naming the file, the segment and its offset,
// and the fault; every size is checked against the file's size before anything
// is allocated. Versions 1 to 3 (one framed body) are still read.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "motion/database.h"

namespace trajaug {

class AtomicFileWriter;  // motion/file_io.h

// Version 2 added the feature normalisation, version 3 the phases, version 4
// the chunked layout. Versions 1 to 3 are still read.
constexpr uint32_t kTadbVersion = 4;
// Frames per chunk: ~27 MB for 32 bones, the writer's buffer and the unit the
// reader checks at a time.
constexpr int kTadbChunkFrames = 16384;
constexpr int kTadbMaxChunkFrames = 1 << 24;

// The file's bytes in memory (tests, fingerprints); the same bytes save_tadb writes.
std::vector<uint8_t> serialize_tadb(const MotionDatabase& db, int chunk_frames = kTadbChunkFrames);
// The version-3 layout (one framed body), kept so tests can show old files load.
std::vector<uint8_t> serialize_tadb_v3(const MotionDatabase& db);
// Any version 1 to 4, from memory; errors name `source`.
MotionDatabase deserialize_tadb(const uint8_t* data, size_t size, const std::string& source);

// A TadbWriter over the whole database (so the bytes are the streamed ones).
void save_tadb(const std::string& path, const MotionDatabase& db, int chunk_frames = kTadbChunkFrames);
// Version 4 is streamed chunk by chunk; versions 1 to 3 are read whole (at most 16 GiB).
MotionDatabase load_tadb(const std::string& path);

// True if the file starts with the .tadb magic (used by `trajaug info`).
bool is_tadb_file(const std::string& path);

// Writes a .tadb of any size in pieces, holding at most one chunk of frames:
//
//   TadbWriter out(path, layout);       // skeleton, profile, fps, contact bones, phase channels
//   for (...) out.append(part);          // frames and ranges (shifted) of each part
//   out.commit(features, {&controls});   // trailer, sync, rename (PATH last)
//
// `layout` gives everything but the frames (its frames, ranges and features
// are ignored); every part must have the same skeleton (names, parents,
// offsets, roles, mirror map), frame rate, contact bones and phase channels and
// window (phases present in both or in neither), else append throws an Error
// naming what differs. Each part is validated as MotionDatabase::validate does
// (finite and plausible values, unit rotations, labels and phases in range,
// ranges tiling the part's frames) before any of it is taken; a refused part
// leaves the writer as it was. Destroyed without commit (an error part-way),
// the writer removes its temporary and leaves any previous PATH untouched. A
// kill part-way leaves PATH.tmp.PID, removed by the next write of PATH.
class TadbWriter {
 public:
  // Throws Error for an invalid layout, a chunk size outside
  // 1..kTadbMaxChunkFrames, or a temporary that cannot be created.
  TadbWriter(const std::string& path, const MotionDatabase& layout, int chunk_frames = kTadbChunkFrames);
  ~TadbWriter();
  TadbWriter(const TadbWriter&) = delete;
  TadbWriter& operator=(const TadbWriter&) = delete;

  void append(const MotionDatabase& part);
  int frames() const;  // appended so far
  const std::string& path() const;

  // Writes the rest (the last chunk, the trailer with the ranges and
  // `features`), patches the header, syncs and renames: with companions, as
  // AtomicFileWriter::commit_together with PATH as files[0] (renamed last, the
  // commit mark). The features are validated as MotionDatabase::validate does.
  void commit(const FeatureNormalisation& features = {}, const std::vector<AtomicFileWriter*>& companions = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trajaug
