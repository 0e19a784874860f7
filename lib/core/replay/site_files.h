#pragma once
// The replay page's own files (lib/core/replay/site/), embedded at build time by
// cmake/embed_replay_site.cmake so that `tsrl replay` works without the source tree.

#include <string_view>
#include <vector>

namespace tsrl {

struct SiteFile {
  const char* name;  // path inside the site, e.g. "replay.js"
  std::string_view content;
};

const std::vector<SiteFile>& ReplaySiteFiles();

}  // namespace tsrl
