#include "motion/file_io.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

namespace trajaug {

namespace {
template <typename Buffer>
Buffer read_whole(const std::string& path, int64_t max_bytes) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail("{}: is a directory, expected a file", path);
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot open for reading: {}", path, std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) fail("{}: cannot determine the file size", path);
  if (size > max_bytes) fail("{}: file is {} bytes, larger than the cap of {}", path, size, max_bytes);
  in.seekg(0, std::ios::beg);
  Buffer buf(static_cast<size_t>(size), 0);
  if (size > 0 && !in.read(reinterpret_cast<char*>(buf.data()), size)) fail("{}: read error", path);
  return buf;
}
}  // namespace

std::string read_text_file(const std::string& path, int64_t max_bytes) {
  return read_whole<std::string>(path, max_bytes);
}

std::vector<uint8_t> read_binary_file(const std::string& path, int64_t max_bytes) {
  return read_whole<std::vector<uint8_t>>(path, max_bytes);
}

namespace {
std::string temporary_name(const std::string& path) { return path + ".tmp." + std::to_string(::getpid()); }

// The process id in NAME when NAME is PREFIX followed by digits only, else 0.
long pid_suffix(const std::string& name, const std::string& prefix) {
  if (name.size() <= prefix.size() || name.compare(0, prefix.size(), prefix) != 0) return 0;
  long pid = 0;
  for (size_t i = prefix.size(); i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9' || pid > (1L << 40)) return 0;
    pid = pid * 10 + (name[i] - '0');
  }
  return pid;
}

// A process that no longer exists (not "one we may not signal").
bool process_is_gone(long pid) { return ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH; }

}  // namespace

void remove_stale_temporaries(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  const std::string prefix = p.filename().string() + ".tmp.";
  const long self = static_cast<long>(::getpid());
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = pid_suffix(it->path().filename().string(), prefix);
    if (pid > 0 && pid != self && process_is_gone(pid)) {
      std::error_code rm;
      fs::remove(it->path(), rm);  // best effort: another cleaner may have been first
    }
  }
}

AtomicFileWriter::AtomicFileWriter(std::string path, size_t buffer_bytes)
    : path_(std::move(path)), buffer_bytes_(buffer_bytes) {
  remove_stale_temporaries(path_);
  temp_ = temporary_name(path_);
  fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd_ < 0) {
    state_ = State::kFailed;
    fail("{}: cannot open for writing: {}", temp_, std::strerror(errno));
  }
}

AtomicFileWriter::~AtomicFileWriter() { discard(); }

void AtomicFileWriter::discard() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (state_ != State::kCommitted && !temp_.empty()) {
    ::unlink(temp_.c_str());  // gone already after a failure: ENOENT is fine
  }
  if (state_ != State::kCommitted) state_ = State::kFailed;
}

void AtomicFileWriter::fail_io(const char* what, int err) {
  discard();
  fail("{}: {}: {}", temp_, what, std::strerror(err));
}

void AtomicFileWriter::require_open(const char* what) const {
  if (state_ != State::kOpen) {
    fail("{}: {} on a file that is {}", path_, what,
         state_ == State::kCommitted ? "committed already" : state_ == State::kClosed ? "closed" : "abandoned after an error");
  }
}

void AtomicFileWriter::write_fd(const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd_, p, std::min(size, size_t{1} << 30));
    if (n < 0) {
      if (errno == EINTR) continue;
      fail_io("write failed", errno);
    }
    p += n;
    size -= static_cast<size_t>(n);
  }
}

void AtomicFileWriter::flush_buffer() {
  if (buffer_.empty()) return;
  write_fd(buffer_.data(), buffer_.size());
  buffer_.clear();
}

void AtomicFileWriter::write(const void* data, size_t size) {
  require_open("write");
  if (size == 0) return;
  if (buffer_.size() + size > buffer_bytes_) flush_buffer();
  if (size >= buffer_bytes_) {
    write_fd(data, size);  // a large piece goes straight through, no copy
  } else {
    if (buffer_.capacity() == 0) buffer_.reserve(std::min(buffer_bytes_, std::max(size, size_t{64} << 10)));
    const auto* p = static_cast<const uint8_t*>(data);
    buffer_.insert(buffer_.end(), p, p + size);
  }
  size_ += size;
}

void AtomicFileWriter::write_at(uint64_t offset, const void* data, size_t size) {
  require_open("write_at");
  if (offset > size_ || size > size_ - offset) {
    fail("{}: write_at: {} bytes at offset {} lie beyond the {} bytes written", path_, size, offset, size_);
  }
  flush_buffer();
  const auto* p = static_cast<const uint8_t*>(data);
  while (size > 0) {
    const ssize_t n = ::pwrite(fd_, p, size, static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) continue;
      fail_io("write failed", errno);
    }
    p += n;
    offset += static_cast<uint64_t>(n);
    size -= static_cast<size_t>(n);
  }
}

void AtomicFileWriter::close_synced() {
  require_open("commit");
  flush_buffer();
  if (::fsync(fd_) != 0) fail_io("write failed (fsync)", errno);
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) fail_io("write failed (close)", errno);
  buffer_ = std::vector<uint8_t>();
  state_ = State::kClosed;
}

void AtomicFileWriter::rename_into_place() {
  if (std::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    discard();
    fail("{}: cannot rename the temporary file into place: {}", path_, std::strerror(err));
  }
  state_ = State::kCommitted;
}

void AtomicFileWriter::commit() {
  close_synced();
  rename_into_place();
}

void AtomicFileWriter::commit_together(const std::vector<AtomicFileWriter*>& files) {
  if (files.empty()) return;
  try {
    for (AtomicFileWriter* f : files) f->close_synced();
    // The first file is the commit mark: the old one goes before any companion
    // changes, the new one arrives after all of them.
    std::error_code ec;
    std::filesystem::remove(files[0]->path_, ec);
    if (ec) fail("{}: cannot remove the previous file: {}", files[0]->path_, ec.message());
    for (size_t i = files.size(); i-- > 1;) files[i]->rename_into_place();
    files[0]->rename_into_place();
  } catch (...) {
    for (AtomicFileWriter* f : files) f->discard();  // the committed ones keep their files
    throw;
  }
}

void write_file_atomic(const std::string& path, const void* data, size_t size) {
  AtomicFileWriter f(path, 0);  // one write: no buffer
  f.write(data, size);
  f.commit();
}

void write_files_together(const std::vector<FileBytes>& files) {
  std::vector<std::unique_ptr<AtomicFileWriter>> writers;
  std::vector<AtomicFileWriter*> order;
  for (const FileBytes& f : files) {
    writers.push_back(std::make_unique<AtomicFileWriter>(f.path, 0));
    writers.back()->write(f.data, f.size);
    order.push_back(writers.back().get());
  }
  AtomicFileWriter::commit_together(order);
}

StagedDirectory::StagedDirectory(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) fail("{}: cannot create the output directory: {}", dir_, ec.message());
  // Staging folders of runs killed part-way (their process is gone) go first.
  const long self = static_cast<long>(::getpid());
  for (std::filesystem::directory_iterator it(dir_, ec), end; !ec && it != end; it.increment(ec)) {
    const long pid = pid_suffix(it->path().filename().string(), ".staging.");
    if (pid > 0 && pid != self && process_is_gone(pid)) {
      std::error_code rm;
      std::filesystem::remove_all(it->path(), rm);
    }
  }
  ec.clear();
  staging_ = dir_ + "/.staging." + std::to_string(::getpid());
  std::filesystem::remove_all(staging_, ec);
  std::filesystem::create_directories(staging_, ec);
  if (ec) fail("{}: cannot create a staging directory: {}", staging_, ec.message());
}

StagedDirectory::~StagedDirectory() {
  std::error_code ec;
  std::filesystem::remove_all(staging_, ec);
}

std::string StagedDirectory::path(const std::string& name) {
  names_.push_back(name);
  return staging_ + "/" + name;
}

std::vector<std::string> StagedDirectory::commit() {
  std::vector<std::string> out;
  for (const std::string& n : names_) {
    const std::string to = dir_ + "/" + n;
    if (std::rename((staging_ + "/" + n).c_str(), to.c_str()) != 0) {
      fail("{}: cannot move the staged file into place: {}", to, std::strerror(errno));
    }
    out.push_back(to);
  }
  return out;
}

void put_vec3s(BinaryWriter& w, const std::vector<Vec3>& v) {
  for (const Vec3& x : v) {
    w.put(x.x());
    w.put(x.y());
    w.put(x.z());
  }
}

void put_quats_wxyz(BinaryWriter& w, const std::vector<Quat>& v) {
  for (const Quat& q : v) {
    w.put(q.w());
    w.put(q.x());
    w.put(q.y());
    w.put(q.z());
  }
}

std::vector<Vec3> vec3s_from_floats(const std::vector<float>& raw) {
  std::vector<Vec3> out(raw.size() / 3);
  for (size_t i = 0; i < out.size(); ++i) out[i] = Vec3(raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]);
  return out;
}

std::vector<Quat> quats_from_wxyz(const std::vector<float>& raw) {
  std::vector<Quat> out(raw.size() / 4);
  for (size_t i = 0; i < out.size(); ++i) out[i] = Quat(raw[4 * i], raw[4 * i + 1], raw[4 * i + 2], raw[4 * i + 3]);
  return out;
}

uint32_t crc32(const void* data, size_t size, uint32_t crc) {
  // Slicing-by-8 (eight bytes per step through eight tables): the same CRC as
  // the bytewise loop, ~4x its speed, which matters for multi-GB databases.
  // Little-endian, like every format of ours.
  using Table = std::array<std::array<uint32_t, 256>, 8>;
  static const Table kTables = [] {
    Table t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (uint32_t i = 0; i < 256; ++i) {
      for (int k = 1; k < 8; ++k) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
    }
    return t;
  }();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  for (; size >= 8; p += 8, size -= 8) {
    uint32_t lo, hi;
    std::memcpy(&lo, p, 4);
    std::memcpy(&hi, p + 4, 4);
    lo ^= crc;
    crc = kTables[7][lo & 0xFFu] ^ kTables[6][(lo >> 8) & 0xFFu] ^ kTables[5][(lo >> 16) & 0xFFu] ^
          kTables[4][lo >> 24] ^ kTables[3][hi & 0xFFu] ^ kTables[2][(hi >> 8) & 0xFFu] ^
          kTables[1][(hi >> 16) & 0xFFu] ^ kTables[0][hi >> 24];
  }
  for (; size > 0; ++p, --size) crc = kTables[0][(crc ^ *p) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

void begin_frame(BinaryWriter& w, const char magic[4], uint32_t version) {
  w.put_bytes(magic, 4);
  w.put<uint32_t>(version);
  w.put<uint64_t>(0);  // the body size, patched by end_frame()
}

void end_frame(BinaryWriter& w) {
  std::vector<uint8_t>& bytes = w.bytes();
  if (bytes.size() < kFrameHeaderBytes) fail("end_frame: {} bytes, no frame header (begin_frame first)", bytes.size());
  const uint64_t body = bytes.size() - kFrameHeaderBytes;
  std::memcpy(bytes.data() + 8, &body, sizeof(body));
  w.put<uint32_t>(crc32(bytes.data(), bytes.size()));
}

FramedBody unframe(const uint8_t* data, size_t size, const std::string& source, const FrameSpec& spec) {
  constexpr size_t kMin = kFrameHeaderBytes + 4;
  if (size == 0) fail("{}: truncated: the file is empty (0 bytes), shorter than a {} header", source, spec.what);
  if (size < kMin) fail("{}: truncated: {} bytes is shorter than a {} header", source, size, spec.what);
  if (std::memcmp(data, spec.magic, 4) != 0) {
    fail("{}: not a {} (magic '{}' missing)", source, spec.what, std::string(spec.magic, 4));
  }
  FramedBody b;
  uint64_t body;
  std::memcpy(&b.version, data + 4, 4);
  std::memcpy(&body, data + 8, 8);
  if (b.version < spec.min_version || b.version > spec.max_version) {
    fail("{}: {} format version {}, this build reads versions {} to {}{}{}", source, spec.what, b.version,
         spec.min_version, spec.max_version, spec.version_fix ? "; " : "", spec.version_fix ? spec.version_fix : "");
  }
  if (body != size - kMin) {
    fail("{}: truncated or padded: header says {} body bytes, the file holds {}", source, body, size - kMin);
  }
  uint32_t stored;
  std::memcpy(&stored, data + size - 4, 4);
  const uint32_t actual = crc32(data, size - 4);
  if (stored != actual) fail("{}: corrupt: CRC-32 {:08x} does not match the stored {:08x}", source, actual, stored);
  b.data = data + kFrameHeaderBytes;
  b.size = static_cast<size_t>(body);
  return b;
}

void write_framed_file(const std::string& path, const char magic[4], uint32_t version, const std::vector<uint8_t>& body) {
  BinaryWriter w;
  begin_frame(w, magic, version);
  w.put_array(body);
  end_frame(w);
  write_file_atomic(path, w.bytes().data(), w.bytes().size());
}

std::vector<uint8_t> read_framed_file(const std::string& path, const char magic[4], const char* what,
                                      uint32_t min_version, uint32_t max_version, uint32_t* version,
                                      int64_t max_bytes) {
  const std::vector<uint8_t> bytes = read_binary_file(path, max_bytes);
  FrameSpec spec;
  spec.magic = magic;
  spec.what = what;
  spec.min_version = min_version;
  spec.max_version = max_version;
  const FramedBody b = unframe(bytes.data(), bytes.size(), path, spec);
  if (version) *version = b.version;
  return std::vector<uint8_t>(b.data, b.data + b.size);
}

}  // namespace trajaug
