#pragma once
// The Markdown subset the program's own reports use (table1.md), as HTML, so
// report.html shows Table 1 exactly as table1.md has it: `#`..`####`
// headings, pipe tables (header row, `|---|` row, body rows), `- ` lists,
// paragraphs, and inline **bold** and `code`. Everything else is text; all
// text is HTML-escaped.

#include <string>

namespace trajaug {

std::string html_escape(const std::string& text);
std::string markdown_to_html(const std::string& markdown);

}  // namespace trajaug
