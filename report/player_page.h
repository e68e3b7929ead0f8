#pragma once
// The player page: an HTML file, the player's code beside it in player/
// (three.js, player.js, player.css) and the clips' .js data files, all
// loaded with <script src> so the page works offline from file://.
//
// three.js (three@0.170.0 from npm, installed by scripts/setup.sh into
// third_party/node) is read at run time from $TRAJAUG_THREE_JS, else from the
// source tree this binary was built from (TRAJAUG_THREE_CJS, a compile
// definition), and copied beside the page as a classic script (its CommonJS
// build wrapped to set `self.THREE`): Chromium blocks ES modules from file://.
// player.js and player.css are embedded in the binary at build time
// (cmake/embed_report.cmake).

#include <string>
#include <vector>

namespace trajaug {

struct PlayerPage {
  std::string title;
  std::string body_html;                  // above the player (reproduce: Table 1 and the figures); may be empty
  std::vector<std::string> clip_scripts;  // the clips' .js files relative to the page, in display order
  std::vector<std::string> groups;        // the group selector's order (clips of other groups follow)
  int columns = 0;                        // views per row; 0: one row per group, up to 4 views wide
};

// Where three.js is read from ($TRAJAUG_THREE_JS, else the build's default).
std::string three_js_source_path();

// Writes DIR/player/three.js, player.js and player.css (each atomically).
// Throws Error naming the missing three.js and the command that installs it.
void write_player_assets(const std::string& dir);

// The page. With `player_missing` non-empty the player is left out and that
// text is shown in its place (reproduce writes its table even without
// three.js).
std::string player_page_html(const PlayerPage& page, const std::string& player_missing = "");

// write_player_assets(the page's folder), then the page itself, atomically.
void write_player_page(const std::string& html_path, const PlayerPage& page);

}  // namespace trajaug
