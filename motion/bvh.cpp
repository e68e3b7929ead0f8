#include "motion/bvh.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <set>

#include "motion/error.h"
#include "motion/file_io.h"
#include "motion/math.h"
#include "motion/plausibility.h"

namespace trajaug {

namespace {

// Line-tracking cursor over the file text. Line ends are LF, CRLF or a lone CR.
class Cursor {
 public:
  Cursor(std::string_view text, const std::string& source) : text_(text), source_(source) {
    if (text_.size() >= 3 && static_cast<unsigned char>(text_[0]) == 0xEF &&
        static_cast<unsigned char>(text_[1]) == 0xBB && static_cast<unsigned char>(text_[2]) == 0xBF) {
      pos_ = 3;
    }
  }

  template <typename... Args>
  [[noreturn]] void error(fmt::format_string<Args...> format, Args&&... args) const {
    throw Error(fmt::format("{}:{}: {}", source_, error_line(), fmt::format(format, std::forward<Args>(args)...)));
  }
  // The line to blame: at the end of the text after a final line end, the last line.
  int error_line() const {
    if (pos_ >= text_.size() && line_ > 1 && !text_.empty() && (text_.back() == '\n' || text_.back() == '\r')) {
      return line_ - 1;
    }
    return line_;
  }
  [[noreturn]] void error_at(int line, const std::string& msg) const {
    throw Error(fmt::format("{}:{}: {}", source_, line, msg));
  }

  // Skips spaces, tabs and line ends, counting lines.
  void skip_space() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == ' ' || c == '\t' || c == '\f' || c == '\v') {
        ++pos_;
      } else if (c == '\n') {
        ++pos_;
        ++line_;
      } else if (c == '\r') {
        ++pos_;
        if (pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
        ++line_;
      } else {
        break;
      }
    }
  }
  // Skips spaces and tabs only; returns true at a line end or the end of text.
  bool skip_blank_in_line() {
    while (pos_ < text_.size() && (text_[pos_] == ' ' || text_[pos_] == '\t')) ++pos_;
    return pos_ >= text_.size() || text_[pos_] == '\n' || text_[pos_] == '\r';
  }
  void consume_line_end() {
    if (pos_ >= text_.size()) return;
    if (text_[pos_] == '\r') {
      ++pos_;
      if (pos_ < text_.size() && text_[pos_] == '\n') ++pos_;
    } else if (text_[pos_] == '\n') {
      ++pos_;
    }
    ++line_;
  }

  bool at_end() {
    skip_space();
    return pos_ >= text_.size();
  }

  // Next whitespace-separated token ("{" and "}" stand alone). Empty at the end.
  std::string_view token() {
    skip_space();
    const size_t start = pos_;
    if (pos_ < text_.size() && (text_[pos_] == '{' || text_[pos_] == '}')) {
      ++pos_;
      return text_.substr(start, 1);
    }
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '{' || c == '}' || c == '\f' || c == '\v') break;
      ++pos_;
    }
    return text_.substr(start, pos_ - start);
  }

  std::string_view peek_token() {
    const size_t save_pos = pos_;
    const int save_line = line_;
    const std::string_view t = token();
    pos_ = save_pos;
    line_ = save_line;
    return t;
  }

  void expect(std::string_view want, const char* context) {
    const std::string_view t = token();
    if (t != want) error("expected '{}' {}, found {}", want, context, describe(t));
  }

  double number(const char* what) {
    const std::string_view t = token();
    double v = 0.0;
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (!t.empty() && *b == '+') ++b;
    auto [p, ec] = std::from_chars(b, e, v);
    if (t.empty() || ec != std::errc() || p != e || (b != t.data() && b < e && (*b == '-' || *b == '+'))) error("expected a number for {}, found {}", what, describe(t));
    if (!std::isfinite(v)) error("{} is not finite: {}", what, shorten(t, 40));
    return v;
  }

  int line() const { return line_; }
  size_t pos() const { return pos_; }
  std::string_view text() const { return text_; }
  const std::string& source() const { return source_; }

  static std::string describe(std::string_view t) {
    if (t.empty()) return "the end of the file";
    return "'" + std::string(t.substr(0, 40)) + "'";
  }

 private:
  std::string_view text_;
  const std::string& source_;
  size_t pos_ = 0;
  int line_ = 1;
};

bool parse_channel(std::string_view t, BvhChannel* out) {
  static const std::pair<const char*, BvhChannel> kNames[] = {
      {"Xposition", BvhChannel::kXposition}, {"Yposition", BvhChannel::kYposition},
      {"Zposition", BvhChannel::kZposition}, {"Xrotation", BvhChannel::kXrotation},
      {"Yrotation", BvhChannel::kYrotation}, {"Zrotation", BvhChannel::kZrotation}};
  for (const auto& [name, ch] : kNames) {
    if (t == name) {
      *out = ch;
      return true;
    }
  }
  return false;
}

const char* channel_name(BvhChannel c) {
  switch (c) {
    case BvhChannel::kXposition: return "Xposition";
    case BvhChannel::kYposition: return "Yposition";
    case BvhChannel::kZposition: return "Zposition";
    case BvhChannel::kXrotation: return "Xrotation";
    case BvhChannel::kYrotation: return "Yrotation";
    case BvhChannel::kZrotation: return "Zrotation";
  }
  return "?";
}

Vec3 read_offset(Cursor& c, const std::string& joint, const char* what) {
  c.expect("OFFSET", "to open the joint body");
  Vec3 o;
  for (int i = 0; i < 3; ++i) {
    const double v = c.number("OFFSET");
    if (std::abs(v) > kBvhMaxAbsLength) {
      c.error("joint '{}': {} component {} is {:g}, beyond the plausible +-{:g} file units", shorten(joint), what,
              "xyz"[i], v, kBvhMaxAbsLength);
    }
    o[i] = static_cast<float>(v);
  }
  return o;
}

void parse_joint(Cursor& c, BvhFile& bvh, int parent, int depth, std::set<std::string>& names) {
  if (depth > kBvhMaxDepth) c.error("hierarchy nested deeper than {} levels", kBvhMaxDepth);
  if (static_cast<int>(bvh.joints.size()) >= kBvhMaxJoints) c.error("more than {} joints", kBvhMaxJoints);
  const int name_line = c.line();
  std::string_view name = c.token();
  if (name.empty() || name == "{" || name == "}") c.error("expected a joint name, found {}", Cursor::describe(name));
  BvhJoint joint;
  joint.name = std::string(name);
  // Names may contain spaces in some exporters; join the tokens up to the brace
  // or the end of the name's line.
  while (!c.skip_blank_in_line() && c.peek_token() != "{") {
    const std::string_view more = c.token();
    if (more == "OFFSET" || more == "CHANNELS" || more == "JOINT") {
      c.error("expected '{{' after joint name '{}'", shorten(joint.name));
    }
    joint.name += " " + std::string(more);
    if (joint.name.size() > kBvhMaxNameBytes) break;
  }
  if (joint.name.size() > kBvhMaxNameBytes) {
    c.error_at(name_line, fmt::format("joint name '{}' is longer than the cap of {} bytes", shorten(joint.name),
                                      kBvhMaxNameBytes));
  }
  if (!names.insert(joint.name).second) c.error_at(name_line, "duplicate joint name '" + shorten(joint.name) + "'");
  joint.parent = parent;
  c.expect("{", "after the joint name");
  joint.offset = read_offset(c, joint.name, "OFFSET");
  const std::string_view ch = c.token();
  if (ch != "CHANNELS") c.error("expected 'CHANNELS' for joint '{}', found {}", shorten(joint.name), Cursor::describe(ch));
  const double count = c.number("the CHANNELS count");
  if (count != 3 && count != 6) c.error("joint '{}': expected 3 or 6 channels, found {}", shorten(joint.name), count);
  bool seen[6] = {false, false, false, false, false, false};
  for (int i = 0; i < static_cast<int>(count); ++i) {
    const std::string_view t = c.token();
    BvhChannel channel;
    if (!parse_channel(t, &channel)) {
      c.error("joint '{}': unknown channel name {}; expected Xposition, Yposition, Zposition, "
              "Xrotation, Yrotation or Zrotation", shorten(joint.name), Cursor::describe(t));
    }
    if (seen[static_cast<int>(channel)]) c.error("joint '{}': channel '{}' listed twice", shorten(joint.name), t);
    seen[static_cast<int>(channel)] = true;
    joint.channels.push_back(channel);
  }
  int rotations = 0;
  for (BvhChannel cch : joint.channels) rotations += cch >= BvhChannel::kXrotation ? 1 : 0;
  if (rotations != 3) {
    c.error("joint '{}': expected exactly 3 rotation channels, found {}", shorten(joint.name), rotations);
  }
  const int index = static_cast<int>(bvh.joints.size());
  bvh.num_channels += static_cast<int>(joint.channels.size());
  bvh.joints.push_back(std::move(joint));

  for (;;) {
    const std::string_view t = c.token();
    if (t == "}") return;
    if (t == "JOINT") {
      parse_joint(c, bvh, index, depth + 1, names);
    } else if (t == "End") {
      const std::string_view site = c.token();
      if (site != "Site" && site != "site") c.error("expected 'Site' after 'End', found {}", Cursor::describe(site));
      c.expect("{", "after 'End Site'");
      bvh.joints[index].has_end_site = true;
      bvh.joints[index].end_site = read_offset(c, bvh.joints[index].name, "End Site OFFSET");
      c.expect("}", "to close the End Site (unbalanced braces)");
    } else if (t.empty() || t == "MOTION") {
      c.error("unbalanced braces: joint '{}' is not closed before {}", shorten(bvh.joints[index].name),
              Cursor::describe(t));
    } else {
      c.error("expected 'JOINT', 'End Site' or '}}' in joint '{}', found {}", shorten(bvh.joints[index].name),
              Cursor::describe(t));
    }
  }
}

// Parses the frame lines: one frame per non-blank line, exactly num_channels numbers.
void parse_frames(Cursor& c, BvhFile& bvh, int frames_line) {
  const std::string_view text = c.text();
  const char* const base = text.data();
  const size_t n = text.size();
  size_t pos = c.pos();
  int line = c.line();
  const int nch = bvh.num_channels;
  bvh.values.resize(static_cast<size_t>(bvh.num_frames) * nch);
  float* out = bvh.values.data();
  // Per column: its joint and channel, for the plausibility bound and the message.
  std::vector<std::pair<int, BvhChannel>> columns;
  columns.reserve(nch);
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    for (BvhChannel ch : bvh.joints[j].channels) columns.emplace_back(static_cast<int>(j), ch);
  }
  int frame = 0;
  // Finish the "Frame Time:" line.
  while (pos < n && (base[pos] == ' ' || base[pos] == '\t')) ++pos;
  if (pos < n && base[pos] != '\n' && base[pos] != '\r') {
    c.error_at(line, fmt::format("unexpected text after the frame time: '{}'",
                                 std::string(text.substr(pos, std::min<size_t>(20, n - pos)))));
  }
  auto end_line = [&]() {
    if (pos < n && base[pos] == '\r') {
      ++pos;
      if (pos < n && base[pos] == '\n') ++pos;
    } else if (pos < n) {
      ++pos;
    }
    ++line;
  };
  end_line();
  while (pos < n) {
    // Skip blanks at line start; a blank line is allowed (not a frame).
    while (pos < n && (base[pos] == ' ' || base[pos] == '\t')) ++pos;
    if (pos >= n) break;
    if (base[pos] == '\n' || base[pos] == '\r') {
      end_line();
      continue;
    }
    if (frame >= bvh.num_frames) {
      c.error_at(line, fmt::format("more frame lines than the {} declared by 'Frames:'", bvh.num_frames));
    }
    float* row = out + static_cast<size_t>(frame) * nch;
    int count = 0;
    for (;;) {
      while (pos < n && (base[pos] == ' ' || base[pos] == '\t')) ++pos;
      if (pos >= n || base[pos] == '\n' || base[pos] == '\r') break;
      const char* b = base + pos;
      const char* e = b;
      while (e < base + n && *e != ' ' && *e != '\t' && *e != '\n' && *e != '\r') ++e;
      if (count >= nch) {
        c.error_at(line, fmt::format("frame {} has too many numbers: expected {}", frame + 1, nch));
      }
      const char* start = (*b == '+') ? b + 1 : b;
      float v;
      auto [p, ec] = std::from_chars(start, e, v);
      if (ec != std::errc() || p != e || (start != b && start < e && (*start == '-' || *start == '+'))) {
        if (ec == std::errc::result_out_of_range) {
          c.error_at(line, fmt::format("frame {} value {} is out of range: '{}'", frame + 1, count + 1,
                                       shorten(std::string_view(b, static_cast<size_t>(e - b)), 40)));
        }
        c.error_at(line, fmt::format("frame {} value {}: expected a number, found '{}'", frame + 1,
                                     count + 1, std::string(b, std::min<const char*>(e, b + 40))));
      }
      if (!std::isfinite(v)) {
        c.error_at(line, fmt::format("frame {} value {} is not finite: '{}'", frame + 1, count + 1,
                                     shorten(std::string_view(b, static_cast<size_t>(e - b)), 40)));
      }
      const BvhChannel ch = columns[count].second;
      const double bound = ch >= BvhChannel::kXrotation ? kBvhMaxAbsAngleDeg : kBvhMaxAbsLength;
      if (std::abs(v) > bound) {
        c.error_at(line, fmt::format("frame {} value {} (joint '{}' {}) is {:g}, beyond the plausible +-{:g} {}",
                                     frame + 1, count + 1, shorten(bvh.joints[columns[count].first].name),
                                     channel_name(ch), v, bound,
                                     ch >= BvhChannel::kXrotation ? "degrees" : "file units"));
      }
      row[count++] = v;
      pos = static_cast<size_t>(e - base);
    }
    if (count != nch) {
      c.error_at(line, fmt::format("frame {} has too few numbers: expected {}, found {}", frame + 1, nch, count));
    }
    ++frame;
    end_line();
  }
  if (frame != bvh.num_frames) {
    c.error_at(frames_line, fmt::format("fewer frame lines than declared: 'Frames:' says {}, found {}", bvh.num_frames, frame));
  }
}

}  // namespace

BvhFile parse_bvh(std::string_view text, const std::string& source) {
  Cursor c(text, source);
  if (c.at_end()) c.error("empty file; expected 'HIERARCHY'");
  BvhFile bvh;
  const std::string_view head = c.token();
  if (head != "HIERARCHY") c.error("expected 'HIERARCHY' at the start, found {}", Cursor::describe(head));
  const std::string_view root = c.token();
  if (root != "ROOT") c.error("expected 'ROOT', found {}", Cursor::describe(root));
  std::set<std::string> names;
  parse_joint(c, bvh, -1, 0, names);
  const std::string_view motion = c.token();
  if (motion == "}") c.error("unbalanced braces: an extra '}}' after the root joint");
  if (motion == "ROOT") c.error("more than one ROOT joint; expected 'MOTION'");
  if (motion != "MOTION") c.error("expected 'MOTION' after the hierarchy, found {}", Cursor::describe(motion));

  const std::string_view frames_kw = c.token();
  if (frames_kw != "Frames:") c.error("expected 'Frames:', found {}", Cursor::describe(frames_kw));
  const int frames_line = c.line();
  const std::string_view frames_tok = c.token();
  int64_t frames = -1;
  {
    auto [p, ec] = std::from_chars(frames_tok.data(), frames_tok.data() + frames_tok.size(), frames);
    if (frames_tok.empty() || ec != std::errc() || p != frames_tok.data() + frames_tok.size()) {
      c.error_at(frames_line, "'Frames:' expects a whole number, found " + Cursor::describe(frames_tok));
    }
  }
  if (frames <= 0) c.error_at(frames_line, fmt::format("'Frames:' must be positive, found {}", frames));
  if (frames > kBvhMaxFrames) c.error_at(frames_line, fmt::format("'Frames:' {} exceeds the cap of {}", frames, kBvhMaxFrames));
  // Each number needs at least two bytes ("0 "): refuse a count the file cannot hold
  // before allocating for it.
  if (frames * bvh.num_channels * 2 > static_cast<int64_t>(text.size())) {
    c.error_at(frames_line, fmt::format("'Frames:' declares {} frames of {} channels, more than the file can hold "
                                        "(fewer frame lines than declared)", frames, bvh.num_channels));
  }
  bvh.num_frames = static_cast<int>(frames);
  const std::string_view ft1 = c.token();
  const std::string_view ft2 = c.token();
  if (ft1 != "Frame" || ft2 != "Time:") c.error("expected 'Frame Time:', found {}", Cursor::describe(ft1));
  // The number must be on the same line.
  if (c.skip_blank_in_line()) c.error("'Frame Time:' has no value; expected seconds per frame");
  bvh.frame_time_s = c.number("'Frame Time:'");
  if (!(bvh.frame_time_s > 0.0)) c.error("'Frame Time:' must be positive, found {}", bvh.frame_time_s);
  if (bvh.frame_time_s < kBvhMinFrameTime || bvh.frame_time_s > kBvhMaxFrameTime) {
    c.error("'Frame Time:' {} s is outside the supported [{}, {}] s per frame", bvh.frame_time_s, kBvhMinFrameTime,
            kBvhMaxFrameTime);
  }
  parse_frames(c, bvh, frames_line);
  return bvh;
}

BvhFile read_bvh(const std::string& path) {
  const std::string text = read_text_file(path, kBvhMaxFileBytes);
  return parse_bvh(text, path);
}

std::string format_bvh(const BvhFile& bvh) {
  fmt::memory_buffer out;
  out.reserve(static_cast<size_t>(bvh.num_frames) * bvh.num_channels * 11 + 4096);
  // Children lists in file order.
  std::vector<std::vector<int>> children(bvh.joints.size());
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    if (bvh.joints[j].parent >= 0) children[bvh.joints[j].parent].push_back(static_cast<int>(j));
  }
  fmt::format_to(std::back_inserter(out), "HIERARCHY\n");
  // Writes a joint and its subtree, depth-first in file order.
  struct Writer {
    const BvhFile& bvh;
    const std::vector<std::vector<int>>& children;
    fmt::memory_buffer& out;
    void joint(int j, int d) {
      const BvhJoint& jt = bvh.joints[j];
      tabs(d);
      fmt::format_to(std::back_inserter(out), "{} {}\n", jt.parent < 0 ? "ROOT" : "JOINT", jt.name);
      tabs(d);
      out.push_back('{');
      out.push_back('\n');
      tabs(d + 1);
      fmt::format_to(std::back_inserter(out), "OFFSET {:.6f} {:.6f} {:.6f}\n", jt.offset.x(), jt.offset.y(), jt.offset.z());
      tabs(d + 1);
      fmt::format_to(std::back_inserter(out), "CHANNELS {}", jt.channels.size());
      for (BvhChannel c : jt.channels) fmt::format_to(std::back_inserter(out), " {}", channel_name(c));
      out.push_back('\n');
      for (int c : children[j]) joint(c, d + 1);
      if (jt.has_end_site) {
        tabs(d + 1);
        fmt::format_to(std::back_inserter(out), "End Site\n");
        tabs(d + 1);
        fmt::format_to(std::back_inserter(out), "{{\n");
        tabs(d + 2);
        fmt::format_to(std::back_inserter(out), "OFFSET {:.6f} {:.6f} {:.6f}\n", jt.end_site.x(), jt.end_site.y(), jt.end_site.z());
        tabs(d + 1);
        fmt::format_to(std::back_inserter(out), "}}\n");
      }
      tabs(d);
      fmt::format_to(std::back_inserter(out), "}}\n");
    }
    void tabs(int d) {
      for (int i = 0; i < d; ++i) out.push_back('\t');
    }
  };
  Writer w{bvh, children, out};
  if (!bvh.joints.empty()) w.joint(0, 0);
  fmt::format_to(std::back_inserter(out), "MOTION\nFrames: {}\nFrame Time: {:.9g}\n", bvh.num_frames, bvh.frame_time_s);
  for (int f = 0; f < bvh.num_frames; ++f) {
    const float* row = bvh.values.data() + static_cast<size_t>(f) * bvh.num_channels;
    for (int c = 0; c < bvh.num_channels; ++c) {
      if (c) out.push_back(' ');
      fmt::format_to(std::back_inserter(out), "{:.6f}", row[c]);
    }
    out.push_back('\n');
  }
  return std::string(out.data(), out.size());
}

void write_bvh(const std::string& path, const BvhFile& bvh) {
  const std::string text = format_bvh(bvh);
  write_file_atomic(path, text);
}

Skeleton bvh_skeleton(const BvhFile& bvh, float units_to_m) {
  Skeleton s;
  for (const BvhJoint& j : bvh.joints) {
    s.names.push_back(j.name);
    s.parents.push_back(j.parent);
    s.offsets.push_back(j.offset * units_to_m);
  }
  s.validate();
  return s;
}

Clip bvh_to_clip(const BvhFile& bvh, float units_to_m, const std::string& name) {
  Clip clip;
  clip.name = name;
  // Exporters print the frame time rounded (LaFAN1: 0.033333, Xia: 0.008333); take
  // the whole rate it stands for, or resampling would drop the last frame.
  const double rate = 1.0 / bvh.frame_time_s;
  const double whole = std::round(rate);
  clip.fps = static_cast<float>(whole > 0.0 && std::abs(rate - whole) < 1e-3 * whole ? whole : rate);
  const int nb = static_cast<int>(bvh.joints.size());
  clip.resize(bvh.num_frames, nb);
  // Per joint: the channel column of each position axis (-1: from the offset),
  // the Euler order of its rotation channels and their columns.
  struct Layout {
    int pos_col[3] = {-1, -1, -1};
    int rot_col[3] = {-1, -1, -1};
    EulerOrder order;
  };
  std::vector<Layout> layout(nb);
  int col = 0;
  for (int j = 0; j < nb; ++j) {
    int r = 0;
    for (BvhChannel c : bvh.joints[j].channels) {
      const int k = static_cast<int>(c);
      if (k < 3) {
        layout[j].pos_col[k] = col;
      } else {
        layout[j].order.axes[r] = k - 3;
        layout[j].rot_col[r++] = col;
      }
      ++col;
    }
  }
  for (int f = 0; f < bvh.num_frames; ++f) {
    const float* row = bvh.values.data() + static_cast<size_t>(f) * bvh.num_channels;
    for (int j = 0; j < nb; ++j) {
      const Layout& L = layout[j];
      Vec3 p = bvh.joints[j].offset;
      for (int a = 0; a < 3; ++a) {
        if (L.pos_col[a] >= 0) p[a] = row[L.pos_col[a]];
      }
      clip.pos(f, j) = p * units_to_m;
      const Vec3 angles(static_cast<float>(row[L.rot_col[0]] * kDegToRad), static_cast<float>(row[L.rot_col[1]] * kDegToRad),
                        static_cast<float>(row[L.rot_col[2]] * kDegToRad));
      clip.rot(f, j) = quat_from_euler(angles, L.order);
    }
  }
  return clip;
}

BvhFile clip_to_bvh(const Skeleton& skeleton, const Clip& clip, float units_to_m, const EulerOrder& order) {
  BvhFile bvh;
  const int nb = skeleton.num_bones();
  std::vector<bool> has_child(nb, false);
  for (int j = 0; j < nb; ++j) {
    if (skeleton.parents[j] >= 0) has_child[skeleton.parents[j]] = true;
  }
  for (int j = 0; j < nb; ++j) {
    BvhJoint jt;
    jt.name = skeleton.names[j];
    jt.parent = skeleton.parents[j];
    jt.offset = skeleton.offsets[j] / units_to_m;
    if (jt.parent < 0) {
      jt.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    }
    for (int a : order.axes) jt.channels.push_back(static_cast<BvhChannel>(3 + a));
    // The database keeps no End Sites, so a leaf's tip is the bone continued by
    // its own offset (a zero-length leaf: 5 cm along its local +Y). Zero End Sites
    // make viewers warn "zero length node" for every end joint (docs/FORMATS.md).
    jt.has_end_site = !has_child[j];
    if (jt.has_end_site) {
      jt.end_site = skeleton.offsets[j].norm() > 1e-6f ? jt.offset : Vec3(0.0f, 0.05f / units_to_m, 0.0f);
    }
    bvh.num_channels += static_cast<int>(jt.channels.size());
    bvh.joints.push_back(std::move(jt));
  }
  bvh.num_frames = clip.num_frames;
  bvh.frame_time_s = 1.0 / clip.fps;
  bvh.values.resize(static_cast<size_t>(clip.num_frames) * bvh.num_channels);
  for (int f = 0; f < clip.num_frames; ++f) {
    float* row = bvh.values.data() + static_cast<size_t>(f) * bvh.num_channels;
    int col = 0;
    for (int j = 0; j < nb; ++j) {
      if (skeleton.parents[j] < 0) {
        const Vec3 p = clip.pos(f, j) / units_to_m;
        row[col++] = p.x();
        row[col++] = p.y();
        row[col++] = p.z();
      }
      const Vec3 e = quat_to_euler(clip.rot(f, j), order);
      for (int a = 0; a < 3; ++a) row[col++] = static_cast<float>(e[a] * kRadToDeg);
    }
  }
  return bvh;
}

}  // namespace trajaug
