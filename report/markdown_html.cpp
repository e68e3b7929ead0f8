#include "report/markdown_html.h"

#include <sstream>
#include <vector>

namespace trajaug {

namespace {

// Inline markup of one escaped line: **bold** and `code` (an unmatched marker stays text).
std::string inline_html(const std::string& raw) {
  const std::string text = html_escape(raw);
  std::string out;
  bool bold = false, code = false;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '`' && (code || text.find('`', i + 1) != std::string::npos)) {
      out += code ? "</code>" : "<code>";
      code = !code;
    } else if (!code && text.compare(i, 2, "**") == 0 && (bold || text.find("**", i + 2) != std::string::npos)) {
      out += bold ? "</strong>" : "<strong>";
      bold = !bold;
      ++i;
    } else {
      out += text[i];
    }
  }
  return out;
}

// The cells of "| a | b |" (a backslash-escaped pipe stays in its cell).
std::vector<std::string> table_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  const size_t end = line.size() > 1 && line.back() == '|' ? line.size() - 1 : line.size();
  for (size_t i = 1; i < end; ++i) {
    if (line[i] == '\\' && i + 1 < end && line[i + 1] == '|') {
      cell += '|';
      ++i;
    } else if (line[i] == '|') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell += line[i];
    }
  }
  cells.push_back(cell);
  for (std::string& c : cells) {
    const size_t a = c.find_first_not_of(' '), b = c.find_last_not_of(' ');
    c = a == std::string::npos ? "" : c.substr(a, b - a + 1);
  }
  return cells;
}

bool is_separator_row(const std::string& line) { return line.rfind("|-", 0) == 0 || line.rfind("| -", 0) == 0; }

}  // namespace

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string markdown_to_html(const std::string& markdown) {
  std::vector<std::string> lines;
  std::istringstream in(markdown);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  std::string out, paragraph;
  auto end_paragraph = [&] {
    if (!paragraph.empty()) out += "<p>" + paragraph + "</p>\n";
    paragraph.clear();
  };
  for (size_t i = 0; i < lines.size(); ++i) {
    const std::string& line = lines[i];
    size_t level = 0;
    while (level < line.size() && line[level] == '#') ++level;
    if (level >= 1 && level <= 4 && line.size() > level && line[level] == ' ') {
      end_paragraph();
      out += "<h" + std::to_string(level) + ">" + inline_html(line.substr(level + 1)) + "</h" + std::to_string(level) + ">\n";
    } else if (line.rfind('|', 0) == 0) {
      end_paragraph();
      out += "<table>\n";
      bool header = i + 1 < lines.size() && is_separator_row(lines[i + 1]);
      for (; i < lines.size() && lines[i].rfind('|', 0) == 0; ++i) {
        if (is_separator_row(lines[i])) continue;
        const char* tag = header ? "th" : "td";
        out += "<tr>";
        for (const std::string& c : table_cells(lines[i])) out += std::string("<") + tag + ">" + inline_html(c) + "</" + tag + ">";
        out += "</tr>\n";
        header = false;
      }
      --i;
      out += "</table>\n";
    } else if (line.rfind("- ", 0) == 0) {
      end_paragraph();
      out += "<ul>\n";
      for (; i < lines.size() && lines[i].rfind("- ", 0) == 0; ++i) out += "<li>" + inline_html(lines[i].substr(2)) + "</li>\n";
      --i;
      out += "</ul>\n";
    } else if (line.find_first_not_of(' ') == std::string::npos) {
      end_paragraph();
    } else {
      paragraph += (paragraph.empty() ? "" : " ") + inline_html(line);
    }
  }
  end_paragraph();
  return out;
}

}  // namespace trajaug
