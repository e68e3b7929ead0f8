#include "report/reproduce_report.h"

#include <algorithm>
#include <filesystem>

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include "motion/error.h"
#include "motion/file_io.h"
#include "report/clip_builder.h"
#include "report/markdown_html.h"
#include "report/player_clip.h"
#include "report/player_page.h"

namespace trajaug {

namespace {

namespace fs = std::filesystem;

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

int index_of(const std::vector<std::string>& v, const std::string& x) {
  const auto it = std::find(v.begin(), v.end(), x);
  return it == v.end() ? static_cast<int>(v.size()) : static_cast<int>(it - v.begin());
}

// The figures in reading order: the test sets, each set's paths, coverage, the learning curve, the losses.
std::string figures_html(const std::string& out_dir, const ReportLayout& layout) {
  const fs::path dir = fs::path(out_dir) / "figures";
  if (!fs::is_directory(dir)) return "<p>No figures (reproduce --no-figures).</p>\n";
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".png") names.push_back(e.path().filename().string());
  }
  auto rank = [&](const std::string& n) {
    if (n == "test_sets.png") return 0;
    if (n.rfind("eval_", 0) == 0) return 1 + index_of(layout.test_sets, n.substr(5, n.size() - 9));
    if (n == "coverage.png") return 1000;
    if (n == "budget.png") return 1001;
    return 1002;
  };
  std::sort(names.begin(), names.end(), [&](const std::string& a, const std::string& b) {
    return std::make_pair(rank(a), a) < std::make_pair(rank(b), b);
  });
  std::string html = "<div class=\"figures\">\n";
  for (const std::string& n : names) {
    const std::string src = html_escape("figures/" + n);
    html += "<figure><a href=\"" + src + "\"><img src=\"" + src + "\" alt=\"" + html_escape(n) + "\"></a><figcaption>" +
            html_escape(n) + "</figcaption></figure>\n";
  }
  return html + "</div>\n";
}

}  // namespace

void save_player_clip(const std::string& stem, const ControllerRecording& rec, const Skeleton& skeleton,
                      const TestSet& set, const Table1Run& run) {
  const std::string path = stem + ".clip.js";
  try {
    PlayerClip c = player_clip_from_run(rec, skeleton, set, run.score, run.dataset + " \u00b7 " + upper(run.controller));
    c.dataset = run.dataset;
    c.controller = run.controller;
    c.source = fmt::format("{}, seed {}", fs::path(stem).filename().string(), run.seed);
    write_player_clip_file(path, c);
  } catch (const Error& e) {
    std::error_code ec;
    fs::remove(path, ec);
    spdlog::warn("reproduce: no player clip {}: {}", path, e.what());
  }
}

void write_reproduce_report(const std::string& out_dir, const ReportLayout& layout) {
  const std::string table_md = read_text_file(out_dir + "/table1.md", int64_t{64} << 20);
  // The clips of the layout's seed, full budget (STEM = DATASET.CONTROLLER.seedS.SET).
  struct Entry {
    int set, row, column;
    std::string script;
  };
  std::vector<Entry> entries;
  const fs::path eval_dir = fs::path(out_dir) / "eval";
  if (fs::is_directory(eval_dir)) {
    for (const auto& e : fs::directory_iterator(eval_dir)) {
      const std::string name = e.path().filename().string();
      const std::string ext = ".clip.js";
      if (name.size() <= ext.size() || name.compare(name.size() - ext.size(), ext.size(), ext) != 0) continue;
      const std::string stem = e.path().string().substr(0, e.path().string().size() - ext.size());
      if (!fs::exists(stem + ".json")) continue;  // that run failed after this clip was written
      const PlayerClip c = read_player_clip_file(e.path().string());
      const std::string tail = fmt::format(".{}.seed{}.{}{}", c.controller, layout.seed, c.group, ext);
      if (name.size() <= tail.size() || name.compare(name.size() - tail.size(), tail.size(), tail) != 0) continue;
      entries.push_back({index_of(layout.test_sets, c.group), index_of(layout.controllers, c.controller),
                         index_of(layout.datasets, c.dataset), "eval/" + name});
    }
  }
  std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
    return std::tie(a.set, a.row, a.column, a.script) < std::tie(b.set, b.row, b.column, b.script);
  });
  PlayerPage page;
  page.title = "trajaug reproduction: " + fs::path(out_dir).lexically_normal().filename().string();
  page.body_html = "<nav><a href=\"#table1\">Table 1</a> \u00b7 <a href=\"#figures\">Figures</a> \u00b7 <a "
                   "href=\"#player\">Player</a></nav>\n<section id=\"table1\">\n" +
                   markdown_to_html(table_md) + "</section>\n<section id=\"figures\"><h2>Figures</h2>\n" +
                   figures_html(out_dir, layout) + "</section>\n<h2>Player</h2>\n<p>Every controller on the selected "
                   "test set (rows: controllers, columns: datasets; seed " + std::to_string(layout.seed) +
                   ", full budget), in sync.</p>\n";
  for (const Entry& e : entries) page.clip_scripts.push_back(e.script);
  page.groups = layout.test_sets;
  page.columns = static_cast<int>(std::max<size_t>(1, layout.datasets.size()));
  const std::string html_path = out_dir + "/report.html";
  std::string missing;  // why the page has no player
  if (entries.empty()) {
    missing = fmt::format("No player clips in {}/eval/ (a run older than the player, or every run of seed {} failed): "
                          "rerun reproduce with this trajaug (cached stages are reused).",
                          out_dir, layout.seed);
  }
  try {
    write_player_assets(out_dir);  // the style sheet comes first, so the page has it even without three.js
  } catch (const Error& e) {
    if (missing.empty()) missing = std::string("The player is missing: ") + e.what();
  }
  if (!missing.empty()) spdlog::warn("report: {} without its player: {}", html_path, missing);
  const std::string html = player_page_html(page, missing);
  write_file_atomic(html_path, html);
  spdlog::info("report: wrote {} ({} player clips)", html_path, entries.size());
}

void write_reproduce_report(const std::string& out_dir, const Table1& t) {
  write_reproduce_report(out_dir, ReportLayout{t.test_sets, t.controllers, t.datasets, t.seeds.empty() ? 0 : t.seeds.front()});
}

void write_reproduce_report(const std::string& out_dir) {
  const std::string path = out_dir + "/table1.json";
  ReportLayout layout;
  try {
    const YAML::Node root = YAML::Load(read_text_file(path, int64_t{256} << 20));  // JSON is YAML
    layout.test_sets = root["test_sets"].as<std::vector<std::string>>();
    layout.controllers = root["controllers"].as<std::vector<std::string>>();
    layout.datasets = root["datasets"].as<std::vector<std::string>>();
    layout.seed = root["seeds"].as<std::vector<uint64_t>>().at(0);
  } catch (const YAML::Exception& e) {
    fail("{}: expected a reproduce folder's table1.json with test_sets, controllers, datasets and seeds: {}", path,
         e.what());
  } catch (const std::out_of_range&) {
    fail("{}: the seeds list is empty", path);
  }
  write_reproduce_report(out_dir, layout);
}

}  // namespace trajaug
