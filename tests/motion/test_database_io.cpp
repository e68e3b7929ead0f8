// File formats of the motion database: .tadb round trip and refusals, Holden
// `database.bin` interop, and BVH export of database ranges. Test databases are
// imported from a real capture (shared/reference/xia-bvh, CMU skeleton, 120 Hz
// -> 60 Hz) with its mirrored copy, so every array holds real values.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "motion/bvh.h"
#include "motion/clip_ops.h"
#include "motion/database.h"
#include "motion/database_builder.h"
#include "motion/database_export.h"
#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/holden_io.h"
#include "motion/plausibility.h"
#include "motion/skeleton_profile.h"
#include "motion/tadb_io.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

namespace fs = std::filesystem;

const std::string kCapture = test_fixture::xia_bvh("neutral_01_000.bvh");

// A fresh directory per test, removed afterwards.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    path_ = fs::temp_directory_path() /
            ("trajaug_test_dbio_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }
  std::vector<std::string> entries() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(path_)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  fs::path path_;
};

const SkeletonProfile& cmu() {
  static const SkeletonProfile p = SkeletonProfile::load("cmu");
  return p;
}

// Imported once: the original clip and its mirror (two ranges).
const MotionDatabase& capture_db() {
  static const MotionDatabase db = [] {
    ImportOptions opts;
    opts.mirror = true;
    return import_bvh({kCapture}, cmu(), opts);
  }();
  return db;
}

void write_bytes(const std::string& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

std::vector<uint8_t> read_bytes(const std::string& path) { return read_binary_file(path, int64_t{1} << 30); }

// Runs fn and checks it throws Error whose text holds every one of `parts`.
void expect_error(const std::function<void()>& fn, const std::vector<std::string>& parts,
                  const std::vector<std::string>& absent = {}) {
  try {
    fn();
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const auto& p : parts) EXPECT_NE(what.find(p), std::string::npos) << "'" << p << "' missing from: " << what;
    for (const auto& p : absent) EXPECT_EQ(what.find(p), std::string::npos) << "'" << p << "' unexpected in: " << what;
    return;
  }
  ADD_FAILURE() << "expected trajaug::Error mentioning " << (parts.empty() ? "" : parts[0]);
}

template <typename T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool same_roles(const SkeletonRoles& a, const SkeletonRoles& b) {
  if (a.hips != b.hips || a.root_position != b.root_position || a.root_direction != b.root_direction ||
      a.left_foot != b.left_foot || a.right_foot != b.right_foot || a.left_toe != b.left_toe ||
      a.right_toe != b.right_toe || a.root_direction_axis != b.root_direction_axis ||
      a.contacts.size() != b.contacts.size()) {
    return false;
  }
  for (size_t i = 0; i < a.contacts.size(); ++i) {
    if (a.contacts[i].joint != b.contacts[i].joint || a.contacts[i].detect != b.contacts[i].detect ||
        std::memcmp(&a.contacts[i].height_threshold_m, &b.contacts[i].height_threshold_m, sizeof(float)) != 0) {
      return false;
    }
  }
  return true;
}

void expect_same_motion(const MotionDatabase& a, const MotionDatabase& b) {
  EXPECT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.num_bones, b.num_bones);
  EXPECT_TRUE(same_bytes(a.bone_positions, b.bone_positions));
  EXPECT_TRUE(same_bytes(a.bone_rotations, b.bone_rotations));
  EXPECT_TRUE(same_bytes(a.bone_velocities, b.bone_velocities));
  EXPECT_TRUE(same_bytes(a.bone_angular_velocities, b.bone_angular_velocities));
  EXPECT_EQ(a.contact_bones, b.contact_bones);
  EXPECT_EQ(a.contacts, b.contacts);
  EXPECT_EQ(a.skeleton.parents, b.skeleton.parents);
  ASSERT_EQ(a.ranges.size(), b.ranges.size());
  for (size_t r = 0; r < a.ranges.size(); ++r) {
    EXPECT_EQ(a.ranges[r].start, b.ranges[r].start) << r;
    EXPECT_EQ(a.ranges[r].stop, b.ranges[r].stop) << r;
  }
}

void expect_identical(const MotionDatabase& a, const MotionDatabase& b) {
  expect_same_motion(a, b);
  EXPECT_EQ(a.profile, b.profile);
  EXPECT_EQ(std::memcmp(&a.fps, &b.fps, sizeof(float)), 0);
  EXPECT_EQ(a.skeleton.names, b.skeleton.names);
  EXPECT_TRUE(same_bytes(a.skeleton.offsets, b.skeleton.offsets));
  EXPECT_TRUE(same_roles(a.skeleton.roles, b.skeleton.roles));
  EXPECT_EQ(a.skeleton.mirror, b.skeleton.mirror);
  EXPECT_EQ(a.skeleton.mirror_local_flip, b.skeleton.mirror_local_flip);
  EXPECT_TRUE(same_bytes(a.gait_speed, b.gait_speed));
  EXPECT_TRUE(same_bytes(a.gait_direction, b.gait_direction));
  for (size_t r = 0; r < std::min(a.ranges.size(), b.ranges.size()); ++r) {
    EXPECT_EQ(a.ranges[r].source, b.ranges[r].source) << r;
    EXPECT_EQ(a.ranges[r].mirrored, b.ranges[r].mirrored) << r;
  }
}

bool has_temporary(const TempDir& dir) {
  for (const auto& name : dir.entries()) {
    if (name.find(".tmp.") != std::string::npos) return true;
  }
  return false;
}

// ---------------------------------------------------------------- .tadb

TEST(TadbIo, TestDatabaseIsRealAndMirrored) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = capture_db();
  ASSERT_EQ(db.ranges.size(), 2u);
  EXPECT_FALSE(db.ranges[0].mirrored);
  EXPECT_TRUE(db.ranges[1].mirrored);
  EXPECT_GT(db.num_frames, 200);
  EXPECT_EQ(db.num_bones, 32);  // simulation bone + 31 CMU joints
  EXPECT_EQ(db.num_contacts(), 2);
}

TEST(TadbIo, SerializeRoundTripIsBitExact) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = capture_db();
  const std::vector<uint8_t> bytes = serialize_tadb(db);
  const MotionDatabase back = deserialize_tadb(bytes.data(), bytes.size(), "memory");
  expect_identical(db, back);
  // Serializing the copy gives the same bytes: nothing was lost or reordered.
  EXPECT_EQ(serialize_tadb(back), bytes);
}

TEST(TadbIo, SaveLoadRoundTripLeavesNoTemporary) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("db.tadb");
  save_tadb(path, capture_db());
  EXPECT_TRUE(is_tadb_file(path));
  expect_identical(capture_db(), load_tadb(path));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"db.tadb"});
  // Overwriting goes through the temporary name too.
  save_tadb(path, capture_db());
  EXPECT_FALSE(has_temporary(dir));
  EXPECT_EQ(read_bytes(path), serialize_tadb(capture_db()));
}

TEST(TadbIo, RefusesTruncatedFile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::vector<uint8_t> bytes = serialize_tadb(capture_db());
  const std::string path = dir.file("cut.tadb");
  // Inside the magic, inside the header, just past it, inside the bone arrays,
  // one byte short of the CRC.
  for (size_t cut : {size_t{3}, size_t{10}, size_t{19}, size_t{40}, bytes.size() / 2, bytes.size() - 1}) {
    write_bytes(path, std::vector<uint8_t>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut)));
    SCOPED_TRACE(cut);
    expect_error([&] { load_tadb(path); }, {path, "truncated"});
  }
}

TEST(TadbIo, RefusesEmptyFile) {
  TempDir dir;
  const std::string path = dir.file("empty.tadb");
  write_bytes(path, {});
  expect_error([&] { load_tadb(path); }, {path, "truncated", "empty (0 bytes)", ".tadb header"});
  EXPECT_FALSE(is_tadb_file(path));
}

// A version-3 .tadb is the shared framing of motion/file_io.h (magic TADB):
// framing its body with write_framed_file gives the same bytes, and the
// framed-file reader reads back its body and version; load_tadb still reads
// it. Version 4 begins with the same 16-byte header (magic, version, the
// size of the header segment's payload).
TEST(TadbIo, Version3IsTheSharedFramingByteForByte) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::vector<uint8_t> bytes = serialize_tadb_v3(capture_db());
  ASSERT_GT(bytes.size(), kFrameHeaderBytes + 4);
  const std::vector<uint8_t> body(bytes.begin() + kFrameHeaderBytes, bytes.end() - 4);
  const std::string framed = dir.file("framed.tadb");
  write_framed_file(framed, "TADB", 3, body);
  EXPECT_EQ(read_bytes(framed), bytes);
  uint32_t version = 0;
  EXPECT_EQ(read_framed_file(framed, "TADB", "trajaug database", 1, 3, &version, int64_t{1} << 30), body);
  EXPECT_EQ(version, 3u);
  expect_identical(capture_db(), load_tadb(framed));
  const std::vector<uint8_t> v4 = serialize_tadb(capture_db());
  uint32_t v4_version = 0;
  std::memcpy(&v4_version, v4.data() + 4, 4);
  EXPECT_EQ(std::string(v4.begin(), v4.begin() + 4), "TADB");
  EXPECT_EQ(v4_version, 4u);
  EXPECT_EQ(kTadbVersion, 4u);
}

TEST(TadbIo, RefusesFlippedByte) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  std::vector<uint8_t> bytes = serialize_tadb(capture_db());
  const std::string path = dir.file("flip.tadb");
  for (size_t at : {size_t{20}, bytes.size() / 2, bytes.size() - 5}) {
    std::vector<uint8_t> bad = bytes;
    bad[at] ^= 0x10;
    write_bytes(path, bad);
    SCOPED_TRACE(at);
    expect_error([&] { load_tadb(path); }, {path, "CRC"});
  }
}

TEST(TadbIo, RefusesOtherVersionBeforeCrc) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  std::vector<uint8_t> bytes = serialize_tadb(capture_db());
  const uint32_t other = kTadbVersion + 1;
  std::memcpy(bytes.data() + 4, &other, 4);  // the CRC is now wrong too: the version must be reported first
  const std::string path = dir.file("v2.tadb");
  write_bytes(path, bytes);
  expect_error([&] { load_tadb(path); }, {path, "version " + std::to_string(other)}, {"CRC"});
}

TEST(TadbIo, RefusesBadMagic) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  std::vector<uint8_t> bytes = serialize_tadb(capture_db());
  bytes[0] = 'X';
  const std::string path = dir.file("magic.tadb");
  write_bytes(path, bytes);
  expect_error([&] { load_tadb(path); }, {path, "magic"});
  EXPECT_FALSE(is_tadb_file(path));
}

// Recomputes the CRC of every segment of version-4 bytes (docs/FORMATS.md:
// tag, value, uint64 payload size, payload, CRC of the segment before it).
void fix_v4_crcs(std::vector<uint8_t>& bytes) {
  size_t pos = 0;
  while (pos + 16 <= bytes.size()) {
    uint64_t payload;
    std::memcpy(&payload, bytes.data() + pos + 8, 8);
    const size_t end = pos + 16 + static_cast<size_t>(payload);
    ASSERT_LE(end + 4, bytes.size());
    const uint32_t crc = crc32(bytes.data() + pos, end - pos);
    std::memcpy(bytes.data() + end, &crc, 4);
    pos = end + 4;
  }
  ASSERT_EQ(pos, bytes.size());
}

// Bytes of `db` (version 4, or 3) with the one float equal to `sentinel`
// replaced by `value` and the CRCs fixed, so only the content checks can refuse it.
std::vector<uint8_t> planted(const MotionDatabase& db, float sentinel, float value, uint32_t version = 4) {
  std::vector<uint8_t> bytes = version == 3 ? serialize_tadb_v3(db) : serialize_tadb(db);
  size_t found = 0, at = 0;
  for (size_t i = 16; i + 4 <= bytes.size() - 4; ++i) {
    if (std::memcmp(bytes.data() + i, &sentinel, 4) == 0) {
      ++found;
      at = i;
    }
  }
  EXPECT_EQ(found, 1u);
  std::memcpy(bytes.data() + at, &value, 4);
  if (version == 3) {
    const uint32_t crc = crc32(bytes.data(), bytes.size() - 4);
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  } else {
    fix_v4_crcs(bytes);
  }
  return bytes;
}

TEST(TadbIo, RefusesNonFiniteValueWithValidCrc) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("nan.tadb");
  const float sentinel = 12345.678f;
  for (uint32_t version : {4u, 3u}) {
    for (float poison : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
      // Plant a sentinel in one velocity and replace it with the poison (CRC
      // fixed), so only validation can catch it.
      MotionDatabase db = capture_db();
      db.bone_velocities[db.index(db.num_frames / 2, 7)].y() = sentinel;
      write_bytes(path, planted(db, sentinel, poison, version));
      SCOPED_TRACE(std::to_string(version) + " " + std::to_string(poison));
      expect_error([&] { load_tadb(path); }, {path, "non-finite", "frame " + std::to_string(db.num_frames / 2)},
                   {"CRC"});
    }
  }
}

TEST(TadbIo, FailedSaveLeavesNoFile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  // The directory does not exist: the write fails and nothing appears.
  const std::string missing = dir.file("no_such_dir/db.tadb");
  EXPECT_THROW(save_tadb(missing, capture_db()), Error);
  EXPECT_FALSE(fs::exists(missing));
  EXPECT_FALSE(fs::exists(dir.file("no_such_dir")));
  // An invalid database is refused before anything is written.
  MotionDatabase bad = capture_db();
  bad.bone_positions[3].x() = std::numeric_limits<float>::quiet_NaN();
  const std::string path = dir.file("bad.tadb");
  EXPECT_THROW(save_tadb(path, bad), Error);
  EXPECT_TRUE(dir.entries().empty());
  // A failed overwrite keeps the old file intact.
  save_tadb(path, capture_db());
  EXPECT_THROW(save_tadb(path, bad), Error);
  EXPECT_EQ(read_bytes(path), serialize_tadb(capture_db()));
  EXPECT_FALSE(has_temporary(dir));
}

// ---------------------------------------------------------------- Holden database.bin

TEST(HoldenIo, ExportLoadRoundTripIsBitExact) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const MotionDatabase& db = capture_db();
  const std::string path = dir.file("database.bin");
  save_holden_database(path, db);
  EXPECT_FALSE(has_temporary(dir));

  // The layout is the reference's: four F,B-prefixed bone blocks, parents,
  // starts, stops, contacts; quaternions w first.
  const std::vector<uint8_t> bytes = read_bytes(path);
  const size_t nf = db.num_frames, nb = db.num_bones, nr = db.ranges.size(), nc = db.num_contacts();
  EXPECT_EQ(bytes.size(), 4 * 8 + nf * nb * (3 + 3 + 4 + 3) * 4 + 4 + 4 * nb + 2 * (4 + 4 * nr) + 8 + nf * nc);
  uint32_t head[2];
  std::memcpy(head, bytes.data(), 8);
  EXPECT_EQ(head[0], nf);
  EXPECT_EQ(head[1], nb);
  float w0;
  const size_t rot_at = 2 * (8 + nf * nb * 12) + 8;
  std::memcpy(&w0, bytes.data() + rot_at, 4);
  EXPECT_EQ(w0, db.bone_rotations[0].w());

  const MotionDatabase back = load_holden_database(path, db.skeleton.names, &cmu(), 60.0f);
  expect_same_motion(db, back);
  EXPECT_EQ(back.skeleton.names, db.skeleton.names);
  EXPECT_TRUE(same_roles(back.skeleton.roles, db.skeleton.roles));
  EXPECT_EQ(back.skeleton.mirror, db.skeleton.mirror);
  EXPECT_EQ(back.skeleton.mirror_local_flip, db.skeleton.mirror_local_flip);
  EXPECT_EQ(back.profile, "cmu");
  EXPECT_EQ(back.fps, 60.0f);
  // Labels are re-inferred with the same rule and thresholds as the importer.
  EXPECT_TRUE(same_bytes(back.gait_speed, db.gait_speed));
  EXPECT_TRUE(same_bytes(back.gait_direction, db.gait_direction));
  ASSERT_EQ(back.ranges.size(), 2u);
  EXPECT_EQ(back.ranges[0].source, "database_r0");
  EXPECT_EQ(back.ranges[1].source, "database_r1");
  // Offsets come from frame 0; exact for joints without translation channels.
  for (int j = 2; j < db.num_bones; ++j) EXPECT_LT((back.skeleton.offsets[j] - db.skeleton.offsets[j]).norm(), 1e-5f);
  // And the copy exports to the same bytes.
  const std::string again = dir.file("again.bin");
  save_holden_database(again, back);
  EXPECT_EQ(read_bytes(again), bytes);
}

TEST(HoldenIo, ContactsNeedAProfile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("database.bin");
  save_holden_database(path, capture_db());
  expect_error([&] { load_holden_database(path, {}, nullptr, 60.0f); }, {path, "contact", "profile"});
  // Without contacts and names the file still loads, with numbered bones and no roles.
  MotionDatabase no_contacts = capture_db();
  no_contacts.contact_bones.clear();
  no_contacts.contacts.clear();
  no_contacts.skeleton.roles.contacts.clear();  // the database's contacts are its skeleton's detect joints
  save_holden_database(path, no_contacts);
  const MotionDatabase back = load_holden_database(path, {}, nullptr, 30.0f);
  expect_same_motion(no_contacts, back);
  EXPECT_EQ(back.skeleton.names[0], "bone0");
  EXPECT_EQ(back.skeleton.names[31], "bone31");
  EXPECT_EQ(back.skeleton.roles.hips, -1);
  EXPECT_EQ(back.fps, 30.0f);
  // A profile whose joints are not among the names is refused, naming the file.
  expect_error([&] { load_holden_database(path, {}, &cmu(), 60.0f); }, {path, "Hips"});
  // So is a name list of the wrong length.
  expect_error([&] { load_holden_database(path, {"Simulation", "Hips"}, nullptr, 60.0f); }, {path, "names"});
}

TEST(HoldenIo, RefusesTruncatedFile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string good = dir.file("database.bin");
  save_holden_database(good, capture_db());
  const std::vector<uint8_t> bytes = read_bytes(good);
  const std::string path = dir.file("cut.bin");
  for (size_t cut : {size_t{0}, size_t{6}, size_t{100}, bytes.size() / 2, bytes.size() - 50, bytes.size() - 1}) {
    write_bytes(path, std::vector<uint8_t>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut)));
    SCOPED_TRACE(cut);
    expect_error([&] { load_holden_database(path, capture_db().skeleton.names, &cmu(), 60.0f); }, {path, "truncated"});
  }
}

// A small hand-made database.bin: 3 frames, 2 bones (simulation + one joint),
// no contacts. Each test breaks one field.
struct HoldenSpec {
  uint32_t pos_f = 3, pos_b = 2, vel_f = 3, vel_b = 2, rot_f = 3, rot_b = 2, ang_f = 3, ang_b = 2;
  std::vector<int32_t> parents{-1, 0};
  std::vector<int32_t> starts{0}, stops{3};
  uint32_t contact_f = 3, contact_c = 0;
  std::vector<uint8_t> contacts;
  float first_position = 0.5f;
  float first_w = 1.0f;
  size_t trailing = 0;

  std::vector<uint8_t> bytes() const {
    BinaryWriter w;
    auto block = [&](uint32_t f, uint32_t b, int dims, float first, float fill, bool quat) {
      w.put(f);
      w.put(b);
      for (size_t i = 0; i < static_cast<size_t>(f) * b * dims; ++i) {
        const float identity_w = (quat && i % 4 == 0) ? 1.0f : fill;
        w.put(i == 0 ? first : identity_w);
      }
    };
    block(pos_f, pos_b, 3, first_position, 0.5f, false);
    block(vel_f, vel_b, 3, 0.0f, 0.0f, false);
    block(rot_f, rot_b, 4, first_w, 0.0f, true);
    block(ang_f, ang_b, 3, 0.0f, 0.0f, false);
    auto ints = [&](const std::vector<int32_t>& v) {
      w.put(static_cast<uint32_t>(v.size()));
      for (int32_t x : v) w.put(x);
    };
    ints(parents);
    ints(starts);
    ints(stops);
    w.put(contact_f);
    w.put(contact_c);
    w.put_array(contacts);
    for (size_t i = 0; i < trailing; ++i) w.put<uint8_t>(0);
    return w.bytes();
  }
};

void expect_holden_refused(const HoldenSpec& spec, const std::vector<std::string>& parts) {
  TempDir dir;
  const std::string path = dir.file("tiny.bin");
  write_bytes(path, spec.bytes());
  std::vector<std::string> all{path};
  all.insert(all.end(), parts.begin(), parts.end());
  expect_error([&] { load_holden_database(path, {}, nullptr, 60.0f); }, all);
}

TEST(HoldenIo, TinyFileLoads) {
  TempDir dir;
  const std::string path = dir.file("tiny.bin");
  write_bytes(path, HoldenSpec{}.bytes());
  const MotionDatabase db = load_holden_database(path, {"Simulation", "Hips"}, nullptr, 60.0f);
  EXPECT_EQ(db.num_frames, 3);
  EXPECT_EQ(db.num_bones, 2);
  EXPECT_EQ(db.skeleton.parents, (std::vector<int>{-1, 0}));
  EXPECT_EQ(db.skeleton.offsets[1], Vec3(0.5f, 0.5f, 0.5f));
  EXPECT_EQ(db.skeleton.offsets[0], Vec3::Zero());
  ASSERT_EQ(db.ranges.size(), 1u);
  EXPECT_EQ(db.ranges[0].source, "tiny_r0");
  EXPECT_EQ(db.gait_speed[1], GaitSpeed::kIdle);
}

TEST(HoldenIo, RefusesInconsistentCounts) {
  {
    HoldenSpec s;
    s.vel_f = 4;
    expect_holden_refused(s, {"inconsistent", "bone velocities"});
  }
  {
    HoldenSpec s;
    s.rot_b = 3;
    expect_holden_refused(s, {"inconsistent", "bone rotations"});
  }
  {
    HoldenSpec s;
    s.ang_f = 2;
    expect_holden_refused(s, {"inconsistent", "bone angular velocities"});
  }
  {
    HoldenSpec s;
    s.parents = {-1, 0, 1};
    expect_holden_refused(s, {"inconsistent", "parents"});
  }
  {
    HoldenSpec s;
    s.starts = {0, 1};
    expect_holden_refused(s, {"inconsistent", "range"});
  }
  {
    HoldenSpec s;
    s.contact_f = 2;
    expect_holden_refused(s, {"inconsistent", "contact"});
  }
  {
    HoldenSpec s;  // more contact joints than bones
    s.contact_c = 3;
    s.contacts.assign(9, 0);
    expect_holden_refused(s, {"contact joints"});
  }
  {
    HoldenSpec s;
    s.pos_f = 0;
    s.vel_f = s.rot_f = s.ang_f = s.contact_f = 0;
    s.starts.clear();
    s.stops.clear();
    expect_holden_refused(s, {"0 frames"});
  }
}

TEST(HoldenIo, RefusesBadContent) {
  {
    HoldenSpec s;
    s.parents = {-1, 1};  // a bone cannot be its own parent
    expect_holden_refused(s, {"bone 1 has parent 1"});
  }
  {
    HoldenSpec s;
    s.parents = {0, 0};  // bone 0 is the simulation bone, a root
    expect_holden_refused(s, {"bone 0 has parent 0"});
  }
  {
    HoldenSpec s;
    s.stops = {2};  // ranges must cover every frame
    expect_holden_refused(s, {"ranges cover 2 frames of 3"});
  }
  {
    HoldenSpec s;
    s.starts = {0, 2};
    s.stops = {1, 3};  // a gap at frame 1
    expect_holden_refused(s, {"range 1"});
  }
  {
    HoldenSpec s;
    s.first_position = std::numeric_limits<float>::quiet_NaN();
    expect_holden_refused(s, {"bone positions", "not finite"});
  }
  {
    HoldenSpec s;
    s.first_w = 2.0f;  // non-unit rotation: refused by validation
    expect_holden_refused(s, {"invalid content", "non-unit"});
  }
  {
    HoldenSpec s;
    s.contact_c = 1;
    s.contacts = {0, 7, 1};
    // The 0/1 check comes before the question of which joints the columns are.
    expect_holden_refused(s, {"not 0 or 1"});
  }
  {
    HoldenSpec s;
    s.trailing = 3;
    expect_holden_refused(s, {"3 unexpected bytes"});
  }
}

// ---------------------------------------------------------------- BVH export

TEST(DatabaseExport, CaptureSkeletonDropsSimulationBone) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = capture_db();
  const Skeleton s = capture_skeleton(db);
  ASSERT_EQ(s.num_bones(), db.num_bones - 1);
  s.validate();
  for (int j = 0; j < s.num_bones(); ++j) {
    EXPECT_EQ(s.names[j], db.skeleton.names[j + 1]);
    EXPECT_EQ(s.parents[j], db.skeleton.parents[j + 1] - 1 < 0 ? -1 : db.skeleton.parents[j + 1] - 1);
    EXPECT_EQ(s.mirror[j], db.skeleton.mirror[j + 1] - 1);
  }
  EXPECT_EQ(s.parents[0], -1);
  EXPECT_EQ(s.names[s.roles.hips], "Hips");
  EXPECT_EQ(s.names[s.roles.root_position], "Spine1");
  EXPECT_EQ(s.names[s.roles.left_toe], "LeftToeBase");
  EXPECT_EQ(s.names[s.mirror[s.roles.left_toe]], "RightToeBase");
  ASSERT_EQ(s.roles.contacts.size(), 4u);
  EXPECT_EQ(s.names[s.roles.contacts[1].joint], "RightToeBase");
  EXPECT_EQ(s.detect_contact_joints().size(), 2u);
}

TEST(DatabaseExport, RangeClipIsWorldSpace) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = capture_db();
  const Skeleton skel = capture_skeleton(db);
  const int nb = db.num_bones;
  std::vector<Vec3> p(nb), v(nb), av(nb);
  std::vector<Quat> r(nb);
  for (int range = 0; range < 2; ++range) {
    const Clip clip = range_clip(db, range);
    EXPECT_EQ(clip.name, db.ranges[range].source);
    EXPECT_EQ(clip.mirrored, db.ranges[range].mirrored);
    EXPECT_EQ(clip.fps, db.fps);
    ASSERT_EQ(clip.num_frames, db.ranges[range].length());
    clip.validate(skel);
    std::vector<Vec3> wp;
    std::vector<Quat> wr;
    clip_world(skel, clip, wp, wr);
    for (int f = 0; f < clip.num_frames; ++f) {
      database_world(db, db.ranges[range].start + f, p.data(), r.data(), v.data(), av.data());
      for (int j = 1; j < nb; ++j) {
        ASSERT_LT((wp[static_cast<size_t>(f) * (nb - 1) + j - 1] - p[j]).norm(), 1e-5f) << f << " " << j;
        ASSERT_LT(wr[static_cast<size_t>(f) * (nb - 1) + j - 1].angularDistance(r[j]), 1e-4f) << f << " " << j;
      }
    }
  }
  EXPECT_THROW(range_clip(db, 2), Error);
}

TEST(DatabaseExport, BvhReimportMatchesWorldPositions) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const MotionDatabase& db = capture_db();
  const std::string out = (dir.path() / "bvh" / "nested").string();  // created by the export
  const std::vector<std::string> paths = export_database_bvh(db, out, cmu().units_to_m);
  ASSERT_EQ(paths.size(), 2u);
  EXPECT_EQ(fs::path(paths[0]).filename().string(), "neutral_01_000_r0.bvh");
  EXPECT_EQ(fs::path(paths[1]).filename().string(), "neutral_01_000_mirror_r1.bvh");
  for (const auto& e : fs::directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos);
  }

  const int nb = db.num_bones;
  std::vector<Vec3> p0(nb), v0(nb), a0(nb), p1(nb), v1(nb), a1(nb);
  std::vector<Quat> r0(nb), r1(nb);
  for (size_t range = 0; range < paths.size(); ++range) {
    SCOPED_TRACE(paths[range]);
    const MotionDatabase re = import_bvh({paths[range]}, cmu(), ImportOptions{});
    ASSERT_EQ(re.num_frames, db.ranges[range].length());
    ASSERT_EQ(re.skeleton.names, db.skeleton.names);
    EXPECT_EQ(re.ranges[0].source, fs::path(paths[range]).stem().string());
    float worst_m = 0.0f, worst_rad = 0.0f;
    for (int f = 0; f < re.num_frames; ++f) {
      database_world(db, db.ranges[range].start + f, p0.data(), r0.data(), v0.data(), a0.data());
      database_world(re, f, p1.data(), r1.data(), v1.data(), a1.data());
      // Bones >= 1 in world space do not depend on how the re-import splits
      // the root from the (re-smoothed) simulation bone.
      for (int j = 1; j < nb; ++j) {
        worst_m = std::max(worst_m, (p0[j] - p1[j]).norm());
        worst_rad = std::max(worst_rad, r0[j].angularDistance(r1[j]));
      }
    }
    EXPECT_LT(worst_m, 1e-3f);
    EXPECT_LT(worst_rad, 1e-3f);
  }
}

TEST(DatabaseExport, SanitizesSourceNamesAndRefusesBadUnits) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  MotionDatabase db = capture_db();
  db.ranges[0].source = "../escape/me";
  const std::vector<std::string> paths = export_database_bvh(db, dir.file("out"), 0.01f);
  ASSERT_EQ(paths.size(), 2u);
  EXPECT_EQ(fs::path(paths[0]).parent_path(), fs::path(dir.file("out")));
  EXPECT_EQ(fs::path(paths[0]).filename().string(), ".._escape_me_r0.bvh");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out"});
  expect_error([&] { export_database_bvh(db, dir.file("out2"), 0.0f); }, {"out2", "unit"});
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

// Byte offset of the seven role indices in a serialized .tadb (docs/FORMATS.md):
// version 3 (profile, fps, frames, bones, names, parents, offsets) or version 4
// (frames, chunk size, profile, fps, bones, names, parents, offsets).
size_t roles_offset(const MotionDatabase& db, uint32_t version) {
  size_t at = version == 3 ? 16 + 4 + db.profile.size() + 4 + 4 + 4 : 16 + 8 + 4 + 4 + db.profile.size() + 4 + 4;
  for (const auto& n : db.skeleton.names) at += 4 + n.size();
  return at + 4 * db.skeleton.names.size() + 12 * db.skeleton.names.size();
}

void rewrite_crc(std::vector<uint8_t>& bytes, uint32_t version) {
  if (version == 4) return fix_v4_crcs(bytes);
  const uint32_t crc = crc32(bytes.data(), bytes.size() - 4);
  std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
}

TEST(TadbIo, RefusesOutOfRangeRolesAndNonFiniteSkeletonValuesWithValidCrc) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  for (uint32_t version : {4u, 3u}) {
    SCOPED_TRACE(version);
    TempDir dir;
    const MotionDatabase& db = capture_db();
    const size_t roles = roles_offset(db, version);
    int32_t check;
    std::vector<uint8_t> good = version == 3 ? serialize_tadb_v3(db) : serialize_tadb(db);
    std::memcpy(&check, good.data() + roles + 5 * 4, 4);
    ASSERT_EQ(check, db.skeleton.roles.left_toe);  // the offset arithmetic is right
    const std::string path = dir.file("roles.tadb");
    for (int32_t bad : {999, -7}) {
      std::vector<uint8_t> bytes = good;
      std::memcpy(bytes.data() + roles + 5 * 4, &bad, 4);
      rewrite_crc(bytes, version);
      write_bytes(path, bytes);
      expect_error([&] { load_tadb(path); }, {path, "left_toe"}, {"CRC"});
    }
    // The root direction axis follows the roles: a NaN there is refused too.
    std::vector<uint8_t> bytes = good;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(bytes.data() + roles + 7 * 4, &nan, 4);
    rewrite_crc(bytes, version);
    write_bytes(path, bytes);
    expect_error([&] { load_tadb(path); }, {path, "root direction axis"}, {"CRC"});
  }
}

TEST(StagedDirectory, FilesAppearOnlyOnCommit) {
  TempDir dir;
  const std::string out = dir.file("out");
  {
    StagedDirectory staged(out);
    const std::string a = staged.path("a.txt");
    write_file_atomic(a, "x", 1);
    EXPECT_FALSE(std::filesystem::exists(out + "/a.txt"));
  }  // dropped without commit: nothing under the real names, no staging left
  EXPECT_TRUE(std::filesystem::is_empty(out));
  StagedDirectory staged(out);
  write_file_atomic(staged.path("a.txt"), "x", 1);
  write_file_atomic(staged.path("b.txt"), "y", 1);
  const auto paths = staged.commit();
  EXPECT_EQ(paths.size(), 2u);
  EXPECT_TRUE(std::filesystem::exists(out + "/a.txt"));
  EXPECT_TRUE(std::filesystem::exists(out + "/b.txt"));
}

}  // namespace
}  // namespace trajaug

namespace trajaug {
namespace {

TEST(TadbIo, FeatureNormalisationRoundTripsAndVersion1StillLoads) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  MotionDatabase db = capture_db();
  db.features.blocks = {0, 4};
  db.features.weights = {0.75f, 1.5f};
  db.features.trajectory_offsets = {20, 40, 60};
  db.features.offset = {0.1f, -0.2f, 0.3f};
  db.features.scale = {1.0f, 2.0f, 0.5f};
  const std::string path = dir.file("f.tadb");
  save_tadb(path, db);
  const MotionDatabase back = load_tadb(path);
  EXPECT_EQ(back.features.blocks, db.features.blocks);
  EXPECT_EQ(back.features.weights, db.features.weights);
  EXPECT_EQ(back.features.trajectory_offsets, db.features.trajectory_offsets);
  EXPECT_EQ(back.features.offset, db.features.offset);
  EXPECT_EQ(back.features.scale, db.features.scale);
  // A version-2 file is a version-3 file without the trailing phase flag, a
  // version-1 file one without the feature flag as well.
  const std::vector<uint8_t> v3 = serialize_tadb_v3(capture_db());
  for (uint32_t version : {2u, 1u}) {
    std::vector<uint8_t> old_bytes(v3.begin(), v3.end() - 4 - (3 - version));  // drop flag bytes (0) and CRC
    std::memcpy(old_bytes.data() + 4, &version, 4);
    const uint64_t body = old_bytes.size() - 16;
    std::memcpy(old_bytes.data() + 8, &body, 8);
    old_bytes.resize(old_bytes.size() + 4);
    const uint32_t crc = crc32(old_bytes.data(), old_bytes.size() - 4);
    std::memcpy(old_bytes.data() + old_bytes.size() - 4, &crc, 4);
    write_bytes(dir.file("old.tadb"), old_bytes);
    const MotionDatabase old = load_tadb(dir.file("old.tadb"));
    expect_identical(capture_db(), old);
    EXPECT_TRUE(old.features.empty());
    EXPECT_TRUE(old.phases.empty());
  }
  // A bad stored scale is refused.
  db.features.scale[1] = 0.0f;
  expect_error([&] { save_tadb(path, db); }, {"feature normalisation"});
}

TEST(TadbIo, PhasesRoundTripAndInconsistentPhasesAreRefused) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  MotionDatabase db = capture_db();
  PhaseData& p = db.phases;
  p.channels = 2;
  p.window_s = 2.0f;
  const size_t m = static_cast<size_t>(db.num_frames) * 2;
  for (size_t i = 0; i < m; ++i) {
    p.phase.push_back(static_cast<float>((i * 37) % 100) / 100.0f);
    p.frequency.push_back(1.9f);
    p.amplitude.push_back(0.5f + 0.01f * static_cast<float>(i % 7));
    p.offset.push_back(-0.1f);
  }
  p.compute_manifold();
  const std::string path = dir.file("p.tadb");
  save_tadb(path, db);
  const MotionDatabase back = load_tadb(path);
  EXPECT_EQ(back.phases.channels, 2);
  EXPECT_EQ(back.phases.window_s, 2.0f);
  EXPECT_EQ(back.phases.phase, p.phase);
  EXPECT_EQ(back.phases.manifold, p.manifold);
  // Appending clears phases: two autoencoders' phases do not describe the whole.
  MotionDatabase both = back;
  both.append(back);
  EXPECT_TRUE(both.phases.empty());
  db.phases.phase[3] = 1.5f;
  expect_error([&] { save_tadb(path, db); }, {"phase"});
  db.phases.phase[3] = 0.25f;  // now the manifold disagrees
  expect_error([&] { save_tadb(path, db); }, {"manifold"});
}

}  // namespace
}  // namespace trajaug

// ---------------------------------------------------------------- hardening (issue 12)

namespace trajaug {
namespace {

// 3e38 is finite: without the bound it loads and turns into inf downstream.
TEST(Plausibility, AbsurdPositionInATadbIsRefusedNamingFileFrameAndBone) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("huge.tadb");
  MotionDatabase db = capture_db();
  const int frame = db.num_frames / 3;
  db.bone_positions[db.index(frame, 5)].z() = 4321.125f;
  write_bytes(path, planted(db, 4321.125f, 3.0e38f));
  expect_error([&] { load_tadb(path); },
               {path, "frame " + std::to_string(frame), "'" + db.skeleton.names[5] + "'", "position", "plausible"},
               {"CRC"});
}

TEST(Plausibility, AbsurdVelocitiesInATadbAreRefused) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("fast.tadb");
  MotionDatabase db = capture_db();
  db.bone_velocities[db.index(4, 2)].x() = 4321.125f;
  write_bytes(path, planted(db, 4321.125f, 1.0e30f));
  expect_error([&] { load_tadb(path); }, {path, "frame 4", "velocity", "plausible"});
  db = capture_db();
  db.bone_angular_velocities[db.index(6, 3)].y() = 4321.125f;
  write_bytes(path, planted(db, 4321.125f, 1.0e30f));
  expect_error([&] { load_tadb(path); }, {path, "frame 6", "angular velocity", "plausible"});
}

TEST(Plausibility, AbsurdFrameRateInATadbIsRefusedNamingTheFile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("fps.tadb");
  MotionDatabase db = capture_db();
  db.fps = 4321.125f;  // the only float of this value: fps sits before the frames
  // The bone arrays hold other floats; a fresh sentinel search must find one.
  write_bytes(path, planted(db, 4321.125f, 1.0e30f));
  expect_error([&] { load_tadb(path); }, {path, "frame rate", "1e+30", "plausible"});
  // The in-memory check says the same.
  db.fps = 0.5f;
  expect_error([&] { db.validate(); }, {"frame rate", "plausible"});
}

TEST(Plausibility, AbsurdSkeletonOffsetIsRefused) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  MotionDatabase db = capture_db();
  db.skeleton.offsets[3].y() = 3.0e38f;
  expect_error([&] { db.validate(); }, {"offset", "'" + db.skeleton.names[3] + "'", "plausible"});
}

// ---------------------------------------------------------------- temporaries

// The pid of a process that has exited and been reaped.
pid_t dead_pid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return pid;
}

TEST(FileIo, StaleTemporaryOfADeadProcessIsRemovedByTheNextWrite) {
  TempDir dir;
  const std::string path = dir.file("out.bin");
  const std::string stale = path + ".tmp." + std::to_string(dead_pid());
  const std::string live = path + ".tmp.1";                      // init: alive
  const std::string other = dir.file("other.bin.tmp.") + std::to_string(dead_pid());  // another file's
  const std::string odd = path + ".tmp.12ab";                    // not ours
  for (const std::string& p : {stale, live, other, odd}) write_bytes(p, {1, 2, 3});
  write_file_atomic(path, "x", 1);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(other));
  EXPECT_TRUE(fs::exists(odd));
  EXPECT_EQ(read_bytes(path), std::vector<uint8_t>{'x'});
}

TEST(FileIo, FailedWriteRemovesItsTemporary) {
  TempDir dir;
  // The rename fails: a directory stands under the real name.
  const std::string path = dir.file("blocked");
  fs::create_directories(path + "/inside");
  expect_error([&] { write_file_atomic(path, "x", 1); }, {path, "rename"});
  EXPECT_FALSE(has_temporary(dir));
}

TEST(StagedDirectory, StagingFolderOfADeadProcessIsRemoved) {
  TempDir dir;
  const std::string stale = dir.file(".staging." + std::to_string(dead_pid()));
  const std::string live = dir.file(".staging.1");
  fs::create_directories(stale);
  fs::create_directories(live);
  write_bytes(stale + "/a.bvh", {1});
  {
    StagedDirectory staged(dir.path().string());
    write_file_atomic(staged.path("b.txt"), "y", 1);
    staged.commit();
  }
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(dir.file("b.txt")));
}

// ---------------------------------------------------------------- files together

TEST(FileIo, FilesWrittenTogetherAppearTogether) {
  TempDir dir;
  const std::string a = dir.file("a.tadb"), b = dir.file("a.tadb.controls.csv");
  write_files_together({{a, "new-a", 5}, {b, "new-b", 5}});
  EXPECT_EQ(read_bytes(a).size(), 5u);
  EXPECT_EQ(read_bytes(b).size(), 5u);
  EXPECT_FALSE(has_temporary(dir));
}

// The companion cannot be renamed into place: the main file must not stand
// without it (nor the previous run's main file beside the wrong companion).
TEST(FileIo, FailedCompanionLeavesNoMainFile) {
  TempDir dir;
  const std::string a = dir.file("a.tadb"), b = dir.file("a.tadb.controls.csv");
  write_file_atomic(a, "old-a", 5);
  fs::create_directories(b + "/blocker");
  expect_error([&] { write_files_together({{a, "new-a", 5}, {b, "new-b", 5}}); }, {b});
  EXPECT_FALSE(fs::exists(a));
  EXPECT_FALSE(has_temporary(dir));
}

}  // namespace
}  // namespace trajaug

// ---------------------------------------------------------------- .tadb version 4: chunks and streaming (issue 14)

namespace trajaug {
namespace {

// Frames [f0, f1) of `db` as a database of their own, with the ranges
// [r0, r1) of `db` (which must tile those frames) shifted to start at 0.
MotionDatabase slice_frames(const MotionDatabase& db, int f0, int f1, std::vector<ClipRange> ranges) {
  MotionDatabase p;
  p.skeleton = db.skeleton;
  p.profile = db.profile;
  p.fps = db.fps;
  p.num_bones = db.num_bones;
  p.contact_bones = db.contact_bones;
  p.num_frames = f1 - f0;
  const size_t nb = static_cast<size_t>(db.num_bones), nc = db.contact_bones.size();
  auto cut = [](const auto& v, size_t a, size_t b) { return std::decay_t<decltype(v)>(v.begin() + a, v.begin() + b); };
  p.bone_positions = cut(db.bone_positions, f0 * nb, f1 * nb);
  p.bone_rotations = cut(db.bone_rotations, f0 * nb, f1 * nb);
  p.bone_velocities = cut(db.bone_velocities, f0 * nb, f1 * nb);
  p.bone_angular_velocities = cut(db.bone_angular_velocities, f0 * nb, f1 * nb);
  p.contacts = cut(db.contacts, f0 * nc, f1 * nc);
  p.gait_speed = cut(db.gait_speed, f0, f1);
  p.gait_direction = cut(db.gait_direction, f0, f1);
  if (!db.phases.empty()) {
    const PhaseData& a = db.phases;
    PhaseData& b = p.phases;
    const size_t np = static_cast<size_t>(a.channels);
    b.channels = a.channels;
    b.window_s = a.window_s;
    b.phase = cut(a.phase, f0 * np, f1 * np);
    b.frequency = cut(a.frequency, f0 * np, f1 * np);
    b.amplitude = cut(a.amplitude, f0 * np, f1 * np);
    b.offset = cut(a.offset, f0 * np, f1 * np);
    b.manifold = cut(a.manifold, 2 * f0 * np, 2 * f1 * np);
  }
  for (ClipRange& r : ranges) {
    r.start -= f0;
    r.stop -= f0;
  }
  p.ranges = std::move(ranges);
  return p;
}

// The ranges [r0, r1) of `db` as a database of their own.
MotionDatabase slice_ranges(const MotionDatabase& db, size_t r0, size_t r1) {
  const int f0 = r0 < db.ranges.size() ? db.ranges[r0].start : db.num_frames;
  const int f1 = r1 > r0 ? db.ranges[r1 - 1].stop : f0;
  return slice_frames(db, f0, f1, std::vector<ClipRange>(db.ranges.begin() + r0, db.ranges.begin() + r1));
}

void add_phases(MotionDatabase& db) {
  PhaseData& p = db.phases;
  p = PhaseData{};
  p.channels = 3;
  p.window_s = 1.5f;
  const size_t m = static_cast<size_t>(db.num_frames) * 3;
  for (size_t i = 0; i < m; ++i) {
    p.phase.push_back(static_cast<float>((i * 37) % 100) / 100.0f);
    p.frequency.push_back(1.5f + 0.001f * static_cast<float>(i % 11));
    p.amplitude.push_back(0.25f + 0.01f * static_cast<float>(i % 7));
    p.offset.push_back(-0.1f * static_cast<float>(i % 3));
  }
  p.compute_manifold();
}

void add_features(MotionDatabase& db) {
  db.features.blocks = {0, 3, 4};
  db.features.weights = {0.75f, 1.5f, 1.0f};
  db.features.trajectory_offsets = {20, 40, 60};
  db.features.offset = {0.1f, -0.2f, 0.3f, 0.4f};
  db.features.scale = {1.0f, 2.0f, 0.5f, 0.25f};
}

// 210 frames (2 * 3 * 5 * 7) of the capture in 13 ranges of uneven lengths
// (1 to 40 frames, some mirrored), with phases and a feature normalisation:
// every array of the format holds real, distinct values.
const MotionDatabase& chunk_db() {
  static const MotionDatabase db = [] {
    const MotionDatabase& cap = capture_db();
    MotionDatabase d = slice_frames(cap, 0, 210, {});
    const int lengths[] = {1, 2, 13, 5, 40, 7, 1, 30, 17, 64, 3, 11, 16};
    int at = 0;
    for (size_t i = 0; i < std::size(lengths); ++i) {
      ClipRange r;
      r.start = at;
      r.stop = at + lengths[i];
      r.source = "take_" + std::to_string(i);
      r.mirrored = i % 3 == 1;
      d.ranges.push_back(r);
      at = r.stop;
    }
    EXPECT_EQ(at, 210);
    add_phases(d);
    add_features(d);
    d.validate();
    return d;
  }();
  return db;
}

void expect_same_extras(const MotionDatabase& a, const MotionDatabase& b) {
  EXPECT_EQ(a.features.blocks, b.features.blocks);
  EXPECT_EQ(a.features.weights, b.features.weights);
  EXPECT_EQ(a.features.trajectory_offsets, b.features.trajectory_offsets);
  EXPECT_EQ(a.features.offset, b.features.offset);
  EXPECT_EQ(a.features.scale, b.features.scale);
  EXPECT_EQ(a.phases.channels, b.phases.channels);
  EXPECT_EQ(a.phases.window_s, b.phases.window_s);
  EXPECT_TRUE(same_bytes(a.phases.phase, b.phases.phase));
  EXPECT_TRUE(same_bytes(a.phases.frequency, b.phases.frequency));
  EXPECT_TRUE(same_bytes(a.phases.amplitude, b.phases.amplitude));
  EXPECT_TRUE(same_bytes(a.phases.offset, b.phases.offset));
  EXPECT_TRUE(same_bytes(a.phases.manifold, b.phases.manifold));
}

// The segments of version-4 bytes: (tag, value, payload size) in file order.
struct Segment {
  std::string tag;
  uint32_t value = 0;
  uint64_t payload = 0;
};
std::vector<Segment> segments(const std::vector<uint8_t>& bytes) {
  std::vector<Segment> out;
  size_t pos = 0;
  while (pos + 16 <= bytes.size()) {
    Segment s;
    s.tag.assign(reinterpret_cast<const char*>(bytes.data() + pos), 4);
    std::memcpy(&s.value, bytes.data() + pos + 4, 4);
    std::memcpy(&s.payload, bytes.data() + pos + 8, 8);
    out.push_back(s);
    pos += 16 + s.payload + 4;
  }
  EXPECT_EQ(pos, bytes.size());
  return out;
}

TEST(TadbV4, RoundTripsAtEveryChunkSize) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const MotionDatabase& db = chunk_db();
  const int nf = db.num_frames;
  const size_t frame_bytes = db.num_bones * 52 + db.contact_bones.size() + 2 + 3 * 24;
  // One frame per chunk; exact divisors of 210 (7, 30, 105, 210); non-divisors
  // (16, 64, 209, 211); the default (one short chunk).
  for (int chunk : {1, 7, 16, 30, 64, 105, 209, nf, nf + 1, kTadbChunkFrames}) {
    SCOPED_TRACE(chunk);
    const std::vector<uint8_t> bytes = serialize_tadb(db, chunk);
    const MotionDatabase back = deserialize_tadb(bytes.data(), bytes.size(), "memory");
    expect_identical(db, back);
    expect_same_extras(db, back);
    EXPECT_EQ(serialize_tadb(back, chunk), bytes);
    // Header, ceil(F / chunk) chunks of `chunk` frames (the last the rest), trailer.
    const std::vector<Segment> seg = segments(bytes);
    const size_t nchunks = static_cast<size_t>((nf + chunk - 1) / chunk);
    ASSERT_EQ(seg.size(), nchunks + 2);
    EXPECT_EQ(seg[0].tag, "TADB");
    EXPECT_EQ(seg[0].value, 4u);
    for (size_t k = 0; k < nchunks; ++k) {
      EXPECT_EQ(seg[1 + k].tag, "CHNK");
      EXPECT_EQ(seg[1 + k].value, k);
      const size_t frames = std::min<size_t>(chunk, nf - k * chunk);
      EXPECT_EQ(seg[1 + k].payload, frames * frame_bytes) << k;
    }
    EXPECT_EQ(seg.back().tag, "TEND");
    EXPECT_EQ(seg.back().value, nchunks);
    // The same bytes through the file, and back.
    const std::string path = dir.file("db.tadb");
    save_tadb(path, db, chunk);
    EXPECT_EQ(read_bytes(path), bytes);
    const MotionDatabase loaded = load_tadb(path);
    expect_identical(db, loaded);
    expect_same_extras(db, loaded);
  }
  // The plain overloads are the default chunk size.
  EXPECT_EQ(serialize_tadb(db), serialize_tadb(db, kTadbChunkFrames));
}

TEST(TadbV4, EmptyAndOneFrameDatabasesRoundTrip) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("small.tadb");
  for (int frames : {0, 1}) {
    for (int chunk : {1, 2, kTadbChunkFrames}) {
      SCOPED_TRACE(std::to_string(frames) + " frames, chunk " + std::to_string(chunk));
      MotionDatabase db = slice_ranges(chunk_db(), 0, static_cast<size_t>(frames));  // range 0 is one frame
      ASSERT_EQ(db.num_frames, frames);
      db.features = chunk_db().features;
      save_tadb(path, db, chunk);
      const MotionDatabase back = load_tadb(path);
      expect_identical(db, back);
      expect_same_extras(db, back);
      EXPECT_EQ(segments(read_bytes(path)).size(), static_cast<size_t>(frames + 2));
      EXPECT_EQ(read_bytes(path), serialize_tadb(db, chunk));
    }
  }
}

// Parts of chunk_db() grouping its ranges by the cut points `cuts` (range
// indices), with an empty part at every cut.
std::vector<MotionDatabase> parts_at(const std::vector<size_t>& cuts) {
  const MotionDatabase& db = chunk_db();
  std::vector<MotionDatabase> out;
  size_t from = 0;
  for (size_t c : cuts) {
    out.push_back(slice_ranges(db, from, c));
    from = c;
  }
  out.push_back(slice_ranges(db, from, db.ranges.size()));
  return out;
}

TEST(TadbWriter, StreamedPartsGiveTheBytesOfSaveTadb) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const MotionDatabase& db = chunk_db();
  const size_t nr = db.ranges.size();
  // Range starts 0 1 3 16 21 61 68 69 99 116 180 183 194: with chunks of 7 or
  // 16 frames most cuts fall inside a chunk, some on a boundary.
  std::vector<std::vector<size_t>> splittings = {
      {},                                // the whole database in one part
      {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12},  // one part per range
      {3},                               // 16 | 194
      {5, 9},                            // 61 | 38 | 111
      {0, 0, 4, 4, 13},                  // empty parts at the start, in the middle and at the end
      {2, 6, 7, 11},
  };
  // A few more, drawn with a fixed seed.
  uint32_t seed = 12345;
  for (int s = 0; s < 4; ++s) {
    std::vector<size_t> cuts;
    for (size_t r = 1; r < nr; ++r) {
      seed = seed * 1103515245u + 12345u;
      if ((seed >> 16) % 3 == 0) cuts.push_back(r);
    }
    splittings.push_back(cuts);
  }
  // The layout's frames are ignored: a one-range slice serves.
  const MotionDatabase layout = slice_ranges(db, 4, 5);
  const std::string path = dir.file("stream.tadb");
  for (int chunk : {1, 7, 16, 64, kTadbChunkFrames}) {
    const std::vector<uint8_t> expect = serialize_tadb(db, chunk);
    for (size_t s = 0; s < splittings.size(); ++s) {
      SCOPED_TRACE("chunk " + std::to_string(chunk) + ", splitting " + std::to_string(s));
      fs::remove(path);
      TadbWriter out(path, layout, chunk);
      int frames = 0;
      for (const MotionDatabase& part : parts_at(splittings[s])) {
        out.append(part);
        frames += part.num_frames;
        EXPECT_EQ(out.frames(), frames);
      }
      EXPECT_FALSE(fs::exists(path));  // nothing under the real name before commit
      out.commit(db.features);
      EXPECT_EQ(read_bytes(path), expect);
      EXPECT_EQ(dir.entries(), std::vector<std::string>{"stream.tadb"});
    }
  }
  // The last one, loaded, is the database.
  const MotionDatabase back = load_tadb(path);
  expect_identical(db, back);
  expect_same_extras(db, back);
}

TEST(TadbWriter, RefusedPartsLeaveTheWriterAsItWas) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const MotionDatabase& db = chunk_db();
  const std::string path = dir.file("refuse.tadb");
  const std::vector<MotionDatabase> parts = parts_at({3, 9});
  TadbWriter out(path, db, 16);
  out.append(parts[0]);
  const std::string at = "at frame " + std::to_string(parts[0].num_frames);
  MotionDatabase bad = parts[1];
  bad.fps = 30.0f;
  expect_error([&] { out.append(bad); }, {path, at, "'take_3'", "frame rate is 30 Hz, the layout's 60 Hz"});
  bad = parts[1];
  bad.skeleton.names[3] = "Elsewhere";
  expect_error([&] { out.append(bad); }, {path, at, "bone 3 is 'Elsewhere'"});
  bad = parts[1];
  bad.skeleton.offsets[2].x() += 0.5f;
  expect_error([&] { out.append(bad); }, {path, at, "rest offsets"});
  bad = parts[1];
  bad.phases = PhaseData{};
  expect_error([&] { out.append(bad); }, {path, at, "no phases", "3 phase channels (window 1.5 s)"});
  bad = parts[1];
  bad.contact_bones.pop_back();
  expect_error([&] { out.append(bad); }, {path, at, "contact bones"});
  bad = parts[1];
  bad.bone_rotations[bad.index(2, 4)] = Quat(2.0f, 0.0f, 0.0f, 0.0f);
  expect_error([&] { out.append(bad); }, {path, at, "invalid", "frame 2", "non-unit"});
  bad = parts[1];
  bad.bone_velocities[bad.index(5, 1)].z() = std::numeric_limits<float>::quiet_NaN();
  expect_error([&] { out.append(bad); }, {path, at, "invalid", "frame 5", "non-finite"});
  bad = parts[1];
  bad.gait_speed[1] = static_cast<GaitSpeed>(7);
  expect_error([&] { out.append(bad); }, {path, at, "invalid", "frame 1", "gait label"});
  bad = parts[1];
  bad.ranges.back().stop -= 1;  // the ranges no longer tile the part
  expect_error([&] { out.append(bad); }, {path, at, "invalid", "ranges cover"});
  bad = parts[1];
  bad.phases.phase[4] = 1.25f;
  expect_error([&] { out.append(bad); }, {path, at, "invalid", "phase"});
  EXPECT_EQ(out.frames(), parts[0].num_frames);
  // None of that was taken: the good parts give the bytes of the whole.
  out.append(parts[1]);
  out.append(parts[2]);
  // Bad features are refused at commit, and the writer can still commit.
  FeatureNormalisation features = db.features;
  features.scale[2] = -1.0f;
  expect_error([&] { out.commit(features); }, {path, "feature normalisation"});
  EXPECT_FALSE(fs::exists(path));
  out.commit(db.features);
  EXPECT_EQ(read_bytes(path), serialize_tadb(db, 16));
  expect_error([&] { out.append(parts[0]); }, {path, "after the file was committed"});
  expect_error([&] { out.commit(db.features); }, {path, "after the file was committed"});
}

TEST(TadbWriter, RefusesABadLayoutOrChunkSizeBeforeCreatingAnything) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("layout.tadb");
  MotionDatabase layout = slice_ranges(chunk_db(), 0, 1);
  expect_error([&] { TadbWriter out(path, layout, 0); }, {path, "chunk of 0 frames", "outside 1 to"});
  expect_error([&] { TadbWriter out(path, layout, kTadbMaxChunkFrames + 1); }, {path, "chunk of"});
  layout.fps = 0.5f;
  expect_error([&] { TadbWriter out(path, layout); }, {path, "layout is invalid", "frame rate"});
  layout.fps = 60.0f;
  layout.phases.window_s = 0.0f;
  expect_error([&] { TadbWriter out(path, layout); }, {path, "layout is invalid", "phase window"});
  EXPECT_TRUE(dir.entries().empty());
  // serialize_tadb and save_tadb refuse an invalid database as validate() does.
  MotionDatabase bad = chunk_db();
  bad.bone_positions[7].y() = std::numeric_limits<float>::infinity();
  expect_error([&] { serialize_tadb(bad); }, {"non-finite", "frame 0"});
  expect_error([&] { save_tadb(path, bad); }, {path, "non-finite", "frame 0"});
  EXPECT_TRUE(dir.entries().empty());
}

TEST(TadbWriter, DestroyedWithoutCommitLeavesNoFileAndKeepsAPreviousOne) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("drop.tadb");
  {
    TadbWriter out(path, chunk_db(), 7);
    out.append(chunk_db());  // 30 chunks written, trailer missing
    EXPECT_TRUE(has_temporary(dir));
  }
  EXPECT_TRUE(dir.entries().empty());
  save_tadb(path, capture_db());
  const std::vector<uint8_t> old = read_bytes(path);
  {
    TadbWriter out(path, chunk_db(), 7);
    out.append(chunk_db());
  }
  EXPECT_EQ(read_bytes(path), old);
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"drop.tadb"});
}

TEST(TadbWriter, CommitsCompanionsTogetherWithTheDatabaseLast) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const MotionDatabase& db = chunk_db();
  const std::string path = dir.file("aug.tadb"), controls = path + ".controls.csv";
  {
    AtomicFileWriter csv(controls);
    csv.write("frame,x\n", 8);
    csv.write("0,1.5\n", 6);
    TadbWriter out(path, db);
    out.append(db);
    out.commit(db.features, {&csv});
    EXPECT_TRUE(csv.committed());
  }
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"aug.tadb", "aug.tadb.controls.csv"}));
  EXPECT_EQ(read_bytes(controls).size(), 14u);
  EXPECT_EQ(read_bytes(path), serialize_tadb(db));
  // A companion that cannot be renamed: no database stands (not the old one
  // beside the wrong controls either) and no temporary is left.
  fs::remove(controls);
  fs::create_directories(controls + "/blocker");
  {
    AtomicFileWriter csv(controls);
    csv.write("frame,x\n", 8);
    TadbWriter out(path, db);
    out.append(db);
    expect_error([&] { out.commit(db.features, {&csv}); }, {controls, "rename"});
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(has_temporary(dir));
}

// A child writing a large database is killed (SIGKILL) once it reports that
// chunks are on disk: the real name never appears (or the previous file stands
// intact), the dead child's temporary remains, and the next write removes it.
TEST(TadbWriter, KilledMidWriteLeavesNoFileAndTheNextWriteCleansUp) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const MotionDatabase& db = chunk_db();
  for (bool previous : {false, true}) {
    SCOPED_TRACE(previous ? "over a previous file" : "no previous file");
    TempDir dir;
    const std::string path = dir.file("big.tadb");
    std::vector<uint8_t> old;
    if (previous) {
      save_tadb(path, capture_db());
      old = read_bytes(path);
    }
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(fds[0]);
      try {
        TadbWriter out(path, db, 64);
        for (int i = 0; i < 60; ++i) {
          out.append(db);
          if (i == 30) {  // ~6300 frames, ~98 chunks, ~11 MB: past the file buffer, on disk
            const char c = 'w';
            if (::write(fds[1], &c, 1) != 1) ::_exit(2);
          }
        }
        for (;;) ::pause();  // mid-write: no commit, waiting for the kill
      } catch (...) {
      }
      ::_exit(3);
    }
    ::close(fds[1]);
    char c = 0;
    const ssize_t got = ::read(fds[0], &c, 1);
    ::kill(child, SIGKILL);  // before any assertion, so the child never outlives the test
    int status = 0;
    ::waitpid(child, &status, 0);
    ::close(fds[0]);
    ASSERT_EQ(got, 1) << "the child died before writing its chunks";
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
    const std::string temp = path + ".tmp." + std::to_string(child);
    ASSERT_TRUE(fs::exists(temp));
    EXPECT_GT(fs::file_size(temp), size_t{4} << 20);
    if (previous) {
      EXPECT_EQ(read_bytes(path), old);
    } else {
      EXPECT_FALSE(fs::exists(path));
    }
    // What the dead writer left is not a database: the header's frame count
    // was never written.
    expect_error([&] { load_tadb(temp); }, {temp, "truncated", "frame count was never written"});
    // The next write of the same path removes the dead child's temporary.
    save_tadb(path, db);
    EXPECT_EQ(dir.entries(), std::vector<std::string>{"big.tadb"});
    expect_identical(db, load_tadb(path));
  }
}

// A small file (5 frames in 3 chunks, phases, features) cut at every length.
TEST(TadbV4, EveryTruncationIsRefusedNamingTheFile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  MotionDatabase tiny = slice_ranges(chunk_db(), 0, 2);  // frames 0..2: ranges of 1 and 2
  tiny.append(slice_ranges(chunk_db(), 0, 2));           // (append drops phases and features)
  add_phases(tiny);
  add_features(tiny);
  ASSERT_EQ(tiny.num_frames, 6);
  const std::vector<uint8_t> bytes = serialize_tadb(tiny, 4);  // chunks of 4 and 2 frames
  ASSERT_EQ(segments(bytes).size(), 4u);
  const std::string path = dir.file("cut.tadb");
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    SCOPED_TRACE(cut);
    const std::vector<uint8_t> part(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(cut));
    expect_error([&] { deserialize_tadb(part.data(), part.size(), "memory.tadb"); }, {"memory.tadb", "truncated"});
    if (cut < 64 || cut % 11 == 0 || cut + 64 > bytes.size()) {  // and through the file reader (files are slow here)
      write_bytes(path, part);
      expect_error([&] { load_tadb(path); }, {path, "truncated"});
    }
    if (HasFailure()) break;
  }
  // Where: a cut in the chunks is found from the header's counts, before any
  // chunk is read or an array reserved; one in the trailer names the trailer.
  const std::vector<Segment> seg = segments(bytes);
  const size_t chunk1 = 16 + seg[0].payload + 4 + 16 + seg[1].payload + 4;
  const size_t trailer = chunk1 + 16 + seg[2].payload + 4;
  write_bytes(path, std::vector<uint8_t>(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(chunk1 + 40)));
  expect_error([&] { load_tadb(path); }, {path, "truncated", "promises 6 frames", "in 2 chunks"});
  write_bytes(path, std::vector<uint8_t>(bytes.begin(), bytes.end() - 1));
  expect_error([&] { load_tadb(path); }, {path, "truncated", "trailer at offset " + std::to_string(trailer)});
  // Padding after the trailer is refused too.
  std::vector<uint8_t> padded = bytes;
  padded.push_back(0);
  write_bytes(path, padded);
  expect_error([&] { load_tadb(path); }, {path, "1 unexpected bytes after the trailer"});
}

TEST(TadbV4, EveryFlippedByteIsRefusedNamingTheFile) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  MotionDatabase tiny = slice_ranges(chunk_db(), 0, 3);  // 16 frames
  add_phases(tiny);
  add_features(tiny);
  const std::vector<uint8_t> bytes = serialize_tadb(tiny, 5);  // chunks of 5, 5, 5, 1
  const std::vector<Segment> seg = segments(bytes);
  ASSERT_EQ(seg.size(), 6u);
  const std::string path = dir.file("flip.tadb");
  for (size_t at = 0; at < bytes.size(); ++at) {
    std::vector<uint8_t> bad = bytes;
    bad[at] ^= static_cast<uint8_t>(1u << (at % 8));
    SCOPED_TRACE(at);
    try {
      deserialize_tadb(bad.data(), bad.size(), "memory.tadb");
      ADD_FAILURE() << "a flipped bit loaded";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("memory.tadb: ", 0), 0u) << what;
      const bool named = what.find("CRC") != std::string::npos || what.find("corrupt") != std::string::npos ||
                         what.find("truncated") != std::string::npos || what.find("version") != std::string::npos ||
                         what.find("magic") != std::string::npos;
      EXPECT_TRUE(named) << what;
    }
    if (at % 41 == 0) {  // and through the file reader
      write_bytes(path, bad);
      expect_error([&] { load_tadb(path); }, {path});
    }
    if (HasFailure()) break;
  }
  // Which segment: the header, a chunk (its index, frames and offset), the trailer.
  auto flipped = [&](size_t at) {
    std::vector<uint8_t> bad = bytes;
    bad[at] ^= 0x40;
    write_bytes(path, bad);
  };
  const size_t chunk2 = 16 + seg[0].payload + 4 + 2 * (16 + seg[1].payload + 4);
  flipped(30);
  expect_error([&] { load_tadb(path); }, {path, "corrupt", "the header", "CRC-32"});
  flipped(chunk2 + 16 + 100);
  expect_error([&] { load_tadb(path); },
               {path, "corrupt", "chunk 2 of 4 (frames 10 to 14) at offset " + std::to_string(chunk2), "CRC-32"});
  flipped(bytes.size() - 6);
  expect_error([&] { load_tadb(path); }, {path, "corrupt", "the trailer at offset", "CRC-32"});
  // A chunk's index or size does not match what the header implies (CRC fixed).
  std::vector<uint8_t> bad = bytes;
  bad[chunk2 + 4] = 3;
  fix_v4_crcs(bad);
  write_bytes(path, bad);
  expect_error([&] { load_tadb(path); }, {path, "chunk 2 of 4", "expected tag 'CHNK', index 2", "found 'CHNK', 3"});
}

// The content checks run on streamed chunks too (CRCs fixed, so only they can refuse).
TEST(TadbV4, RefusesBadContentInAChunkWithValidCrcs) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("content.tadb");
  const MotionDatabase& db = chunk_db();
  const std::vector<uint8_t> good = serialize_tadb(db, 16);
  const std::vector<Segment> seg = segments(good);
  const size_t nb = db.num_bones, nc = db.contact_bones.size();
  // Frame 37 is frame 5 of chunk 2: its gait speed label and a contact value.
  const size_t chunk2 = 16 + seg[0].payload + 4 + 2 * (16 + seg[1].payload + 4) + 16;
  const size_t labels = chunk2 + 16 * nb * 52 + 16 * nc;
  std::vector<uint8_t> bytes = good;
  bytes[labels + 5] = 9;
  fix_v4_crcs(bytes);
  write_bytes(path, bytes);
  expect_error([&] { load_tadb(path); }, {path, "invalid content", "frame 37", "gait label"}, {"CRC"});
  bytes = good;
  bytes[chunk2 + 16 * nb * 52 + 5 * nc + 1] = 2;
  fix_v4_crcs(bytes);
  write_bytes(path, bytes);
  expect_error([&] { load_tadb(path); }, {path, "invalid content", "not 0 or 1"}, {"CRC"});
  // A non-unit rotation (w of frame 37, bone 0, scaled).
  bytes = good;
  const size_t w = chunk2 + 16 * nb * 12 + 5 * nb * 16;
  const float two = 2.0f;
  std::memcpy(bytes.data() + w, &two, 4);
  fix_v4_crcs(bytes);
  write_bytes(path, bytes);
  expect_error([&] { load_tadb(path); }, {path, "invalid content", "frame 37", "non-unit"}, {"CRC"});
}

TEST(TadbIo, Version3FilesWithPhasesAndFeaturesStillLoad) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  TempDir dir;
  const std::string path = dir.file("v3.tadb");
  write_bytes(path, serialize_tadb_v3(chunk_db()));
  const MotionDatabase back = load_tadb(path);
  expect_identical(chunk_db(), back);
  expect_same_extras(chunk_db(), back);
  // Saved again, it is version 4 and the same database.
  save_tadb(path, back);
  EXPECT_EQ(read_bytes(path), serialize_tadb(chunk_db()));
}

// ---------------------------------------------------------------- AtomicFileWriter, CRC-32

TEST(AtomicFileWriter, PiecesAppearUnderTheRealNameOnlyOnCommit) {
  TempDir dir;
  const std::string path = dir.file("out.bin");
  {
    AtomicFileWriter f(path, 8);  // a tiny buffer: small pieces buffered, large ones straight through
    EXPECT_EQ(f.temp_path(), path + ".tmp." + std::to_string(::getpid()));
    f.write("abc", 3);
    f.write("0123456789abcdef", 16);
    f.write("x", 1);
    f.write("", 0);
    f.write_at(1, "B", 1);   // on disk already
    f.write_at(19, "X", 1);  // still in the buffer
    EXPECT_EQ(f.size(), 20u);
    EXPECT_FALSE(fs::exists(path));
    EXPECT_TRUE(fs::exists(f.temp_path()));
    expect_error([&] { f.write_at(19, "yz", 2); }, {path, "beyond the 20 bytes written"});
    f.commit();
    EXPECT_TRUE(f.committed());
    expect_error([&] { f.write("y", 1); }, {path, "committed already"});
    expect_error([&] { f.commit(); }, {path, "committed already"});
  }
  const std::vector<uint8_t> got = read_bytes(path);
  EXPECT_EQ(std::string(got.begin(), got.end()), "aBc0123456789abcdefX");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"out.bin"});
}

TEST(AtomicFileWriter, DestroyedWithoutCommitRemovesItsTemporaryAndKeepsTheOldFile) {
  TempDir dir;
  const std::string path = dir.file("keep.bin");
  {
    AtomicFileWriter f(path);
    f.write("new", 3);
  }
  EXPECT_TRUE(dir.entries().empty());
  write_file_atomic(path, "old", 3);
  {
    AtomicFileWriter f(path);
    f.write(std::vector<uint8_t>(size_t{5} << 20, 7).data(), size_t{5} << 20);  // past the buffer: on disk
  }
  EXPECT_EQ(read_bytes(path), (std::vector<uint8_t>{'o', 'l', 'd'}));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"keep.bin"});
}

TEST(AtomicFileWriter, ErrorsNameTheFileAndTheCause) {
  TempDir dir;
  const std::string missing = dir.file("no_such_dir/out.bin");
  expect_error([&] { AtomicFileWriter f(missing); }, {missing + ".tmp.", "cannot open for writing", "No such file"});
  const std::string blocked = dir.file("blocked");
  fs::create_directories(blocked + "/inside");
  {
    AtomicFileWriter f(blocked);
    f.write("x", 1);
    expect_error([&] { f.commit(); }, {blocked, "cannot rename"});
    expect_error([&] { f.write("y", 1); }, {blocked, "abandoned after an error"});
  }
  EXPECT_FALSE(has_temporary(dir));
}

TEST(AtomicFileWriter, CommitTogetherPutsEveryFileInPlace) {
  TempDir dir;
  const std::string a = dir.file("a.tadb"), b = dir.file("a.tadb.controls.csv"), c = dir.file("a.tadb.log");
  write_file_atomic(a, "old", 3);
  {
    AtomicFileWriter fa(a), fb(b), fc(c);
    fa.write("new-a", 5);
    fb.write("new-b", 5);
    fc.write("new-c", 5);
    AtomicFileWriter::commit_together({&fa, &fb, &fc});
    EXPECT_TRUE(fa.committed() && fb.committed() && fc.committed());
  }
  EXPECT_EQ(dir.entries(), (std::vector<std::string>{"a.tadb", "a.tadb.controls.csv", "a.tadb.log"}));
  EXPECT_EQ(read_bytes(a), (std::vector<uint8_t>{'n', 'e', 'w', '-', 'a'}));
  // One companion blocked: the old main file is gone, the new one never came.
  fs::remove(c);
  fs::create_directories(c + "/blocker");
  {
    AtomicFileWriter fa(a), fb(b), fc(c);
    fa.write("newer", 5);
    expect_error([&] { AtomicFileWriter::commit_together({&fa, &fb, &fc}); }, {c, "rename"});
    EXPECT_FALSE(fa.committed());
  }
  EXPECT_FALSE(fs::exists(a));
  EXPECT_FALSE(has_temporary(dir));
}

uint32_t bytewise_crc32(const uint8_t* p, size_t n) {
  uint32_t crc = ~0u;
  for (size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? 0xEDB88320u ^ (crc >> 1) : crc >> 1;
  }
  return ~crc;
}

TEST(FileIo, Crc32IsTheIeeeCrcAndContinues) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);  // the standard check value
  EXPECT_EQ(crc32(nullptr, 0), 0u);
  std::vector<uint8_t> data(300);
  uint32_t seed = 7;
  for (uint8_t& b : data) {
    seed = seed * 1103515245u + 12345u;
    b = static_cast<uint8_t>(seed >> 24);
  }
  for (size_t start : {0, 1, 3, 7}) {
    for (size_t n = 0; n + start <= data.size(); n += 13) {
      EXPECT_EQ(crc32(data.data() + start, n), bytewise_crc32(data.data() + start, n)) << start << " " << n;
      const size_t half = n / 3;
      EXPECT_EQ(crc32(data.data() + start + half, n - half, crc32(data.data() + start, half)),
                crc32(data.data() + start, n));
    }
  }
}

// ---------------------------------------------------------------- by hand: throughput and peak memory
//
// Not run by default (no timing in a pass/fail). For docs and issue 14:
//   export TRAJAUG_TADB_BENCH=/tmp/big.tadb TRAJAUG_TADB_BENCH_FRAMES=600000  # [TRAJAUG_TADB_BENCH_VERSION=3]
//   /usr/bin/time -v test_motion --gtest_also_run_disabled_tests --gtest_filter='TadbBench.DISABLED_Save'
//   /usr/bin/time -v test_motion --gtest_also_run_disabled_tests --gtest_filter='TadbBench.DISABLED_Load'
double seconds_since(const std::chrono::steady_clock::time_point& t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

TEST(TadbBench, DISABLED_Save) {
  TRAJAUG_SKIP_WITHOUT_SHARED(test_fixture::kXiaCaptures);
  const char* path = std::getenv("TRAJAUG_TADB_BENCH");
  const char* frames_text = std::getenv("TRAJAUG_TADB_BENCH_FRAMES");
  const char* version_text = std::getenv("TRAJAUG_TADB_BENCH_VERSION");
  ASSERT_NE(path, nullptr) << "set TRAJAUG_TADB_BENCH to the file to write";
  const int frames = frames_text ? std::atoi(frames_text) : 600000;
  const int version = version_text ? std::atoi(version_text) : 4;
  const MotionDatabase& cap = capture_db();
  MotionDatabase big;
  big.reserve_frames(frames + cap.num_frames, cap.num_bones, cap.num_contacts());
  while (big.num_frames < frames) big.append(cap);
  const size_t bytes = big.bone_positions.size() * 52 + big.contacts.size() + 2 * big.gait_speed.size();
  auto t0 = std::chrono::steady_clock::now();
  if (version == 3) {
    const std::vector<uint8_t> v3 = serialize_tadb_v3(big);
    write_file_atomic(path, v3.data(), v3.size());
  } else {
    save_tadb(path, big);
  }
  const double s = seconds_since(t0);
  std::printf("save v%d: %d frames x %d bones, %.1f MB of arrays, %.2f s, %.0f MB/s\n", version, big.num_frames,
              big.num_bones, bytes / 1e6, s, bytes / 1e6 / s);
}

TEST(TadbBench, DISABLED_Load) {
  const char* path = std::getenv("TRAJAUG_TADB_BENCH");
  ASSERT_NE(path, nullptr) << "set TRAJAUG_TADB_BENCH to the file to read";
  auto t0 = std::chrono::steady_clock::now();
  const MotionDatabase db = load_tadb(path);
  const double s = seconds_since(t0);
  const double mb = static_cast<double>(fs::file_size(path)) / 1e6;
  std::printf("load: %d frames x %d bones, %.1f MB file, %.2f s, %.0f MB/s\n", db.num_frames, db.num_bones, mb, s,
              mb / s);
}

}  // namespace
}  // namespace trajaug
