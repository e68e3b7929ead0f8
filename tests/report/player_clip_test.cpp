// The player clip format (report/player_clip.h): base64, the round trip, the
// checks a reader makes, and the skating flags against eval/foot_skating.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "eval/foot_skating.h"
#include "motion/file_io.h"
#include "report/base64.h"
#include "report/clip_builder.h"
#include "report/markdown_html.h"
#include "report/player_clip.h"
#include "tests/error_of.h"
#include "tests/fixtures.h"

namespace trajaug {
namespace {

using test_fixture::error_of;
using test_fixture::has;

// A three-joint chain (root on the ground, hip, toe) whose toe walks at 1 m/s
// below its 5 cm threshold for the first half and swings above it after.
PlayerClip small_clip() {
  PlayerClip c;
  c.label = "small";
  c.group = "walk";
  c.dataset = "Original";
  c.controller = "mm";
  c.source = "test";
  c.follow = "follows";
  c.fps = 60.0f;
  c.frames = 40;
  c.joint_names = {"Simulation", "Hips", "Toe"};
  c.parents = {-1, 0, 1};
  c.contact_joints = {2};
  c.contact_thresholds_m = {0.05f};
  for (int f = 0; f < c.frames; ++f) {
    const float x = f / 60.0f;
    c.positions.push_back(Vec3(x, 0.0f, 0.0f));
    c.positions.push_back(Vec3(x, 0.9f, 0.01f * f));
    c.positions.push_back(Vec3(x + 0.1f, f < 20 ? 0.02f : 0.2f, -123.4567f));
    c.below.push_back(f < 20 ? 1 : 0);
    c.skate_mps.push_back(f < 20 ? 1.0f : 0.0f);
    const float a = 0.1f * f;
    c.stick.push_back(Vec3(std::sin(a), 0.0f, std::cos(a)));
  }
  c.fs_m_per_frame_30hz = 0.0123;
  c.responsiveness_s = std::numeric_limits<double>::quiet_NaN();
  c.turns = 3;
  c.turns_completed = 0;
  return c;
}

TEST(Base64, KnownVectorsAndRoundTrip) {
  const std::string text = "foobar";
  const auto* p = reinterpret_cast<const uint8_t*>(text.data());
  EXPECT_EQ(base64_encode(p, 0), "");
  EXPECT_EQ(base64_encode(p, 1), "Zg==");
  EXPECT_EQ(base64_encode(p, 2), "Zm8=");
  EXPECT_EQ(base64_encode(p, 6), "Zm9vYmFy");
  std::vector<uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[i] = static_cast<uint8_t>(i);
  EXPECT_EQ(base64_decode(base64_encode(all.data(), all.size()), "t"), all);
  EXPECT_EQ(base64_decode("Zm8=", "t"), std::vector<uint8_t>({'f', 'o'}));
}

TEST(Base64, RefusesBadText) {
  EXPECT_TRUE(has(error_of([] { base64_decode("Zm9", "F"); }), "F: base64 of 3 characters; expected a multiple of 4"));
  EXPECT_TRUE(has(error_of([] { base64_decode("Zm*v", "F"); }), "outside the alphabet"));
  EXPECT_TRUE(has(error_of([] { base64_decode("Zm=v", "F"); }), "offset 2"));
  EXPECT_TRUE(has(error_of([] { base64_decode("Zg==Zg==", "F"); }), "outside the alphabet"));
}

TEST(PlayerClip, RoundTripIsQuantizedToTheFormatsUnits) {
  const PlayerClip a = small_clip();
  const PlayerClip b = decode_player_clip(encode_player_clip(a), "mem");
  EXPECT_EQ(b.label, a.label);
  EXPECT_EQ(b.group, a.group);
  EXPECT_EQ(b.dataset, a.dataset);
  EXPECT_EQ(b.controller, a.controller);
  EXPECT_EQ(b.source, a.source);
  EXPECT_EQ(b.follow, a.follow);
  EXPECT_EQ(b.fps, a.fps);
  EXPECT_EQ(b.frames, a.frames);
  EXPECT_EQ(b.joint_names, a.joint_names);
  EXPECT_EQ(b.parents, a.parents);
  EXPECT_EQ(b.contact_joints, a.contact_joints);
  EXPECT_EQ(b.contact_thresholds_m, a.contact_thresholds_m);
  EXPECT_EQ(b.fs_m_per_frame_30hz, a.fs_m_per_frame_30hz);
  EXPECT_TRUE(std::isnan(b.responsiveness_s));
  EXPECT_EQ(b.turns, 3);
  EXPECT_EQ(b.skate_display_mps, a.skate_display_mps);
  ASSERT_EQ(b.positions.size(), a.positions.size());
  for (size_t i = 0; i < a.positions.size(); ++i) {
    EXPECT_LE((b.positions[i] - a.positions[i]).cwiseAbs().maxCoeff(), 0.0005f + 1e-5f) << i;
  }
  EXPECT_EQ(b.below, a.below);
  for (size_t i = 0; i < a.skate_mps.size(); ++i) EXPECT_NEAR(b.skate_mps[i], a.skate_mps[i], 0.0005f);
  ASSERT_EQ(b.stick.size(), a.stick.size());
  for (size_t i = 0; i < a.stick.size(); ++i) EXPECT_LE((b.stick[i] - a.stick[i]).norm(), 1e-4f);
  // Once quantized, a clip codes to the same bytes again.
  EXPECT_EQ(encode_player_clip(b), encode_player_clip(decode_player_clip(encode_player_clip(b), "mem")));
}

TEST(PlayerClip, SameClipSameBytesAndNoStickIsKept) {
  PlayerClip a = small_clip();
  EXPECT_EQ(encode_player_clip(a), encode_player_clip(small_clip()));
  a.stick.clear();
  EXPECT_TRUE(decode_player_clip(encode_player_clip(a), "mem").stick.empty());
}

TEST(PlayerClip, SmoothMotionCodesSmall) {
  // 20 joints x 3600 frames of smooth motion: about a byte per value before zlib, much less after.
  PlayerClip c = small_clip();
  c.frames = 3600;
  c.joint_names.clear();
  c.parents.clear();
  for (int j = 0; j < 20; ++j) {
    c.joint_names.push_back("j" + std::to_string(j));
    c.parents.push_back(j - 1);
  }
  c.contact_joints = {19};
  c.positions.clear();
  c.below.assign(c.frames, 0);
  c.skate_mps.assign(c.frames, 0.0f);
  c.stick.assign(c.frames, Vec3(0.0f, 0.0f, 1.0f));
  for (int f = 0; f < c.frames; ++f) {
    for (int j = 0; j < 20; ++j) c.positions.push_back(Vec3(1.5f * f / 60.0f + 0.1f * std::sin(0.1f * f + j), 0.05f * j, 0.0f));
  }
  const size_t bytes = encode_player_clip(c).size();
  EXPECT_LT(bytes, size_t{3600} * 20 * 3 / 2) << bytes;  // under half a byte per value, base64 included
}

std::string reframed(const std::string& text, uint32_t version) {
  // Decode the base64, set the version, fix the CRC, encode again.
  const std::string prefix = "push(\"";
  const size_t a = text.find(prefix) + prefix.size(), b = text.rfind("\");");
  std::vector<uint8_t> bytes = base64_decode(text.substr(a, b - a), "t");
  std::memcpy(bytes.data() + 4, &version, 4);
  const uint32_t crc = crc32(bytes.data(), bytes.size() - 4);
  std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  return text.substr(0, a) + base64_encode(bytes.data(), bytes.size()) + text.substr(b);
}

TEST(PlayerClip, ReaderRefusesCorruptShortOtherVersionAndOtherText) {
  const std::string good = encode_player_clip(small_clip());
  // One base64 character changed in the middle of the body: the CRC catches it.
  std::string bad = good;
  const size_t mid = good.find("push(\"") + 200;
  bad[mid] = bad[mid] == 'A' ? 'B' : 'A';
  EXPECT_TRUE(has(error_of([&] { decode_player_clip(bad, "C.clip.js"); }), "C.clip.js"));
  EXPECT_TRUE(has(error_of([&] { decode_player_clip(bad, "C.clip.js"); }), "CRC"));
  // Cut short by four characters (three bytes): the body size disagrees.
  std::string cut = good;
  cut.erase(mid, 4);
  EXPECT_TRUE(has(error_of([&] { decode_player_clip(cut, "C.clip.js"); }), "truncated"));
  EXPECT_TRUE(has(error_of([&] { decode_player_clip(reframed(good, 2), "C.clip.js"); }), "version 2"));
  EXPECT_TRUE(has(error_of([&] { decode_player_clip("var x = 1;\n", "C.clip.js"); }), "not a trajaug player clip"));
  EXPECT_NO_THROW(decode_player_clip(reframed(good, 1), "C.clip.js"));
}

TEST(PlayerClip, ValidateNamesTheFault) {
  PlayerClip c = small_clip();
  c.positions[3 * 5 + 2].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(has(error_of([&] { encode_player_clip(c); }), "frame 5 joint 2 (Toe): position y nan"));
  c = small_clip();
  c.positions[1].x() = 2.0e5f;
  EXPECT_TRUE(has(error_of([&] { encode_player_clip(c); }), "within +-100000 m"));
  c = small_clip();
  c.parents[1] = 2;
  EXPECT_TRUE(has(error_of([&] { encode_player_clip(c); }), "joint 1 (Hips) has parent 2"));
  c = small_clip();
  c.stick[7] = Vec3(1.0f, 0.0f, 1.0f);
  EXPECT_TRUE(has(error_of([&] { encode_player_clip(c); }), "frame 7: stick"));
  c = small_clip();
  c.below.pop_back();
  EXPECT_TRUE(has(error_of([&] { encode_player_clip(c); }), "contact flags"));
  c = small_clip();
  c.contact_joints[0] = 3;
  EXPECT_TRUE(has(error_of([&] { encode_player_clip(c); }), "contact 0 is joint 3"));
}

TEST(PlayerClip, FileRoundTrip) {
  const std::string path = ::testing::TempDir() + "/trajaug_player_clip_test_" + std::to_string(::getpid()) + ".clip.js";
  write_player_clip_file(path, small_clip());
  EXPECT_EQ(read_player_clip_file(path).frames, 40);
  EXPECT_TRUE(has(error_of([&] { read_player_clip_file(path + ".missing"); }), ".missing"));
}

TEST(FootSkatingTerms, MatchEvalFootSkatingOnADatabase) {
  // Eq. (5) per frame as eval/foot_skating scores it: the mean over frames of
  // the terms' sum is its FS, on a real range of the procedural capture.
  const MotionDatabase db = test_fixture::procedural_database(0.3, 2.0);
  const ClipRange& r = db.ranges.front();
  const PlayerClip c = player_clip_from_database(db, r.start, r.length(), "range 0");
  std::vector<Vec3> wp(static_cast<size_t>(r.length()) * db.num_bones), v(db.num_bones), av(db.num_bones);
  std::vector<Quat> rot(db.num_bones);
  for (int f = 0; f < r.length(); ++f) database_world(db, r.start + f, &wp[static_cast<size_t>(f) * db.num_bones], rot.data(), v.data(), av.data());
  const FootSkating fs = foot_skating(db.skeleton, wp, r.length(), db.fps);
  const FootSkatingTerms t = foot_skating_terms(db.skeleton, wp, r.length(), db.fps);
  EXPECT_NEAR(t.mean_sum_mps(), fs.metres_per_second, 1e-12 * std::max(1.0, fs.metres_per_second));
  EXPECT_GT(fs.metres_per_second, 0.0);
  EXPECT_EQ(c.fs_m_per_frame_30hz, fs.metres_per_frame_30hz);
  // Flags: below exactly where the joint is under its threshold; a speed only there.
  int below = 0, above = 0;
  for (int f = 0; f < r.length(); ++f) {
    for (int k = 0; k < c.num_contacts(); ++k) {
      const ContactJoint& cj = db.skeleton.roles.contacts[k];
      const bool under = wp[static_cast<size_t>(f) * db.num_bones + cj.joint].y() < cj.height_threshold_m;
      const size_t i = static_cast<size_t>(f) * c.num_contacts() + k;
      EXPECT_EQ(c.below[i] != 0, under);
      if (!under) {
        EXPECT_EQ(c.skate_mps[i], 0.0f);
      }
      (under ? below : above) += 1;
    }
  }
  EXPECT_GT(below, 0);
  EXPECT_GT(above, 0);
  // And the whole database: the clips of its ranges sum to foot_skating(db).
  double sum = 0.0;
  for (const ClipRange& range : db.ranges) {
    for (float x : player_clip_from_database(db, range.start, range.length(), "r").skate_mps) sum += x;
  }
  EXPECT_NEAR(sum / db.num_frames, foot_skating(db).metres_per_second, 1e-5 * foot_skating(db).metres_per_second);
}

TEST(FootSkatingTerms, HandCase) {
  // One contact joint at 1 m/s: below the threshold for frames 0-4, above after.
  Skeleton s;
  s.names = {"Simulation", "Toe"};
  s.parents = {-1, 0};
  s.offsets = {Vec3::Zero(), Vec3::Zero()};
  s.roles.contacts = {ContactJoint{1, 0.05f, true}};
  std::vector<Vec3> wp;
  for (int f = 0; f < 10; ++f) {
    wp.push_back(Vec3::Zero());
    wp.push_back(Vec3(f / 10.0f, f < 5 ? 0.01f : 0.3f, 0.0f));
  }
  const FootSkatingTerms t = foot_skating_terms(s, wp, 10, 10.0f);
  for (int f = 0; f < 10; ++f) {
    EXPECT_EQ(t.below[f], f < 5 ? 1 : 0) << f;
    EXPECT_NEAR(t.speed_mps[f], f < 5 ? (f == 4 ? std::hypot(0.2, 0.29) / 0.2 : 1.0) : 0.0, 1e-6) << f;
  }
  EXPECT_NEAR(t.mean_sum_mps(), foot_skating(s, wp, 10, 10.0f).metres_per_second, 1e-12);
  s.roles.contacts.clear();
  EXPECT_TRUE(has(error_of([&] { foot_skating_terms(s, wp, 10, 10.0f); }), "no contact joints"));
}

TEST(PlayerClipFromDatabase, RefusesFramesAcrossARange) {
  const MotionDatabase db = test_fixture::procedural_database(0.3, 2.0);
  ASSERT_GE(db.ranges.size(), 2u);
  const ClipRange& r = db.ranges.front();
  EXPECT_TRUE(has(error_of([&] { player_clip_from_database(db, r.stop - 5, 10, "x"); }), "cross a range boundary"));
  EXPECT_TRUE(has(error_of([&] { player_clip_from_database(db, db.num_frames - 1, 5, "x"); }), "frames"));
}

TEST(MarkdownHtml, TablesHeadingsListsAndInline) {
  const std::string html = markdown_to_html(
      "# Table 1\n\nFS in **m** and `x<y`.\nmore\n\n| A | B |\n|---|---|\n| 1 ✗ | a \\| b |\n\n- one\n- two\n");
  EXPECT_TRUE(has(html, "<h1>Table 1</h1>"));
  EXPECT_TRUE(has(html, "<p>FS in <strong>m</strong> and <code>x&lt;y</code>. more</p>"));
  EXPECT_TRUE(has(html, "<tr><th>A</th><th>B</th></tr>"));
  EXPECT_TRUE(has(html, "<tr><td>1 ✗</td><td>a | b</td></tr>"));
  EXPECT_TRUE(has(html, "<ul>\n<li>one</li>\n<li>two</li>\n</ul>"));
  EXPECT_EQ(html_escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
}

}  // namespace
}  // namespace trajaug
