#pragma once
// File plumbing shared by every format: bounded whole-file reads, atomic writes
// (PATH.tmp.PID then rename, so a crash never leaves a half-written file under
// the real name; stale temporaries of killed runs are cleaned by the next
// write), files committed together, files streamed in pieces (AtomicFileWriter),
// CRC-32, and little-endian binary writer/reader whose reader
// checks every size against what is left and names the file and the fault.

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "motion/error.h"
#include "motion/math.h"

namespace trajaug {

std::string read_text_file(const std::string& path, int64_t max_bytes);
std::vector<uint8_t> read_binary_file(const std::string& path, int64_t max_bytes);
// Writes PATH.tmp.PID, syncs it and renames it to PATH. On an error the
// temporary is removed; one left by a killed run (PATH.tmp.PID whose process no
// longer exists) is removed by the next write of PATH (remove_stale_temporaries).
void write_file_atomic(const std::string& path, const void* data, size_t size);
inline void write_file_atomic(const std::string& path, const std::string& text) {
  write_file_atomic(path, text.data(), text.size());
}

// Removes PATH.tmp.PID files beside PATH whose process PID no longer exists
// (kill -9 part-way through a write). Best effort; never throws. A live
// process's temporary, or this process's own, is left alone.
void remove_stale_temporaries(const std::string& path);

// Files that belong together, e.g. AUG.tadb and AUG.tadb.controls.csv.
struct FileBytes {
  std::string path;
  const void* data = nullptr;
  size_t size = 0;
};
// Writes files[0] and its companions so that a reader who finds files[0] finds
// the companions of the same run beside it: every file goes to PATH.tmp.PID
// first (all written and synced before anything is renamed); then the old
// files[0] is removed, the companions are renamed into place, and files[0] is
// renamed last, as the commit mark. An error or a kill part-way leaves no
// files[0] (companions of this run may stand alone; the next write replaces
// them); temporaries are removed on an error and by the next write after a kill.
void write_files_together(const std::vector<FileBytes>& files);

// A file written in pieces and renamed into place when complete: the bytes go
// to PATH.tmp.PID (the naming of write_file_atomic, so a killed run's temporary
// is removed by the next write of PATH: remove_stale_temporaries runs in the
// constructor), commit() flushes, fsyncs, closes and renames it to PATH.
// Destroyed without commit (an error part-way), it removes the temporary and
// leaves any previous PATH alone. Writes are buffered (`buffer_bytes`; larger
// writes go straight through), so memory stays bounded whatever the file's
// size. Every failure is an Error naming the file and the errno text; after
// one, the writer removes its temporary and refuses further use.
class AtomicFileWriter {
 public:
  static constexpr size_t kDefaultBufferBytes = size_t{4} << 20;
  explicit AtomicFileWriter(std::string path, size_t buffer_bytes = kDefaultBufferBytes);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  // Appends `size` bytes.
  void write(const void* data, size_t size);
  // Overwrites `size` bytes at `offset`, all within what was written already
  // (a header whose counts are known only at the end).
  void write_at(uint64_t offset, const void* data, size_t size);
  uint64_t size() const { return size_; }  // bytes written so far
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }
  bool committed() const { return state_ == State::kCommitted; }

  // Flush, fsync, close, rename PATH.tmp.PID to PATH.
  void commit();
  // Commits files[0] and its companions with the semantics of
  // write_files_together: every file is flushed, synced and closed before
  // anything is renamed; then the old files[0] is removed, the companions are
  // renamed (last to first), and files[0] last, as the commit mark. On an error
  // the writers not yet renamed remove their temporaries (no files[0] stands).
  static void commit_together(const std::vector<AtomicFileWriter*>& files);

 private:
  enum class State { kOpen, kClosed, kCommitted, kFailed };
  void require_open(const char* what) const;
  void flush_buffer();
  void write_fd(const void* data, size_t size);
  void close_synced();    // flush, fsync, close (kOpen -> kClosed); removes the temporary and throws on an error
  void rename_into_place();  // kClosed -> kCommitted
  [[noreturn]] void fail_io(const char* what, int err);
  void discard() noexcept;

  std::string path_, temp_;
  int fd_ = -1;
  size_t buffer_bytes_;
  std::vector<uint8_t> buffer_;
  uint64_t size_ = 0;
  State state_ = State::kOpen;
};

// CRC-32 (IEEE 802.3, as zlib's crc32), continued from `crc` (0 to start):
// crc32(b, n, crc32(a, m)) is the CRC of a followed by b.
uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

// A set of files that appear in `dir` together or not at all: each is written
// under DIR/.staging.PID/ and commit() renames them all into DIR. Destroyed
// without commit (an error part-way), it removes what it staged; the staging
// folder of a killed run (its PID no longer exists) is removed by the next one.
class StagedDirectory {
 public:
  explicit StagedDirectory(std::string dir);  // creates DIR if missing; throws Error
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;
  // Where to write the file `name` (a plain file name).
  std::string path(const std::string& name);
  // Moves every staged file into DIR; returns their final paths.
  std::vector<std::string> commit();

 private:
  std::string dir_, staging_;
  std::vector<std::string> names_;
};

class BinaryWriter {
 public:
  template <typename T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void put_bytes(const void* data, size_t size) {
    const auto* p = static_cast<const uint8_t*>(data);
    bytes_.insert(bytes_.end(), p, p + size);
  }
  template <typename T>
  void put_array(const std::vector<T>& v) {
    put_bytes(v.data(), v.size() * sizeof(T));
  }
  void put_string(const std::string& s) {
    put<uint32_t>(static_cast<uint32_t>(s.size()));
    put_bytes(s.data(), s.size());
  }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

class BinaryReader {
 public:
  BinaryReader(const uint8_t* data, size_t size, std::string source)
      : data_(data), size_(size), source_(std::move(source)) {}

  template <typename T>
  T get(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <typename T>
  void get_array(std::vector<T>& out, size_t count, const char* what) {
    if (count > (size_ - pos_) / sizeof(T)) {
      fail("{}: truncated or corrupt: {} needs {} bytes at offset {}, only {} remain", source_, what,
           count * sizeof(T), pos_, size_ - pos_);
    }
    out.resize(count);
    if (count == 0) return;  // memcpy to an empty vector's null data() is UB
    std::memcpy(out.data(), data_ + pos_, count * sizeof(T));
    pos_ += count * sizeof(T);
  }
  std::string get_string(const char* what, uint32_t max_len = 1 << 20) {
    const uint32_t n = get<uint32_t>(what);
    if (n > max_len) fail("{}: corrupt: {} has length {} (cap {})", source_, what, n, max_len);
    need(n, what);
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }
  size_t pos() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  const std::string& source() const { return source_; }

 private:
  void need(size_t n, const char* what) const {
    if (n > size_ - pos_) {
      fail("{}: truncated: {} needs {} bytes at offset {}, only {} remain", source_, what, n, pos_, size_ - pos_);
    }
  }
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string source_;
};

// The framing of our own binary formats (.tadb, .ckpt, mann.bin):
//
//   offset 0  char[4]  magic
//          4  uint32   format version
//          8  uint64   body size in bytes
//         16  body
//   16+size   uint32   CRC-32 of every byte before it
constexpr size_t kFrameHeaderBytes = 16;

// Framing in memory, for a body written straight into `w` (no copy of it):
// begin_frame() puts the header with a body size of 0 into an empty `w`;
// end_frame() patches the size to what `w` holds past the header and appends
// the CRC.
void begin_frame(BinaryWriter& w, const char magic[4], uint32_t version);
void end_frame(BinaryWriter& w);

// What a reader expects of a framed file, for its checks and messages.
struct FrameSpec {
  const char* magic = nullptr;  // 4 characters
  const char* what = nullptr;   // the format in messages, e.g. "trajaug checkpoint", ".tadb"
  uint32_t min_version = 1, max_version = 1;
  const char* version_fix = nullptr;  // appended to the version refusal, e.g. "re-import the source"
};

// The body of framed bytes (a view into `data`) and its version. Checks, in
// this order: an empty or shorter-than-a-header input (both "truncated"; an
// empty one is named so), the magic, the version (before the CRC, so another
// version is reported as such), the body size against the size (truncated or
// padded), the CRC; each refusal is an Error naming `source` and the fault.
struct FramedBody {
  const uint8_t* data = nullptr;
  size_t size = 0;
  uint32_t version = 0;
};
FramedBody unframe(const uint8_t* data, size_t size, const std::string& source, const FrameSpec& spec);

// Framed files on disk: written atomically (write_file_atomic); read whole
// (at most `max_bytes`) and checked by unframe(). read_framed_file returns a
// copy of the body and its version (one of `min_version`..`max_version`).
void write_framed_file(const std::string& path, const char magic[4], uint32_t version, const std::vector<uint8_t>& body);
std::vector<uint8_t> read_framed_file(const std::string& path, const char magic[4], const char* what,
                                      uint32_t min_version, uint32_t max_version, uint32_t* version,
                                      int64_t max_bytes);

// Vectors as float triples and quaternions as w, x, y, z (every format of ours
// and Holden's; Eigen's coeffs() order is x, y, z, w).
void put_vec3s(BinaryWriter& w, const std::vector<Vec3>& v);
void put_quats_wxyz(BinaryWriter& w, const std::vector<Quat>& v);
std::vector<Vec3> vec3s_from_floats(const std::vector<float>& raw);  // raw.size() / 3 vectors
std::vector<Quat> quats_from_wxyz(const std::vector<float>& raw);     // raw.size() / 4 quaternions

}  // namespace trajaug
