// tsrl replay: a static web page replaying the traces of `eval --trace` (docs/replay.md).

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/replay/replay.h"

namespace tsrl::cli {

void AddReplay(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    ReplayOptions options;
  };
  auto s = std::make_shared<State>();
  auto* app = root.add_subcommand(
      "replay", "write a web page replaying an eval trace (open index.html from disk)");
  ReplayOptions& o = s->options;
  app->add_option("--trace", o.trace_dir, "trace folder written by tsrl eval --trace")->required();
  app->add_option("--data", o.data_dir,
                  "the city folder the trace was evaluated on (its box and depot; default: the "
                  "trace's extent)");
  app->add_option("--tiles", o.tiles,
                  "map tile URL template, or none for the lng/lat grid only (default "
                  "OpenStreetMap)");
  app->add_option("--leaflet", o.leaflet_dir,
                  "Leaflet folder with leaflet.js, leaflet.css, images/ (default Debian's "
                  "libjs-leaflet)");
  app->add_option("--leaflet-licence", o.leaflet_licence, "Leaflet's licence file to copy");
  AddCommonOptions(app, &s->common, "output folder for the site");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("replay", s->common);
      ReplayOptions& o = s->options;
      o.config = ResolveConfig(s->common, o.data_dir);
      o.out_dir = s->common.out;
      o.run = MakeRunInfo("replay", s->common);
      ReplayResult r = RunReplay(o);
      std::printf(
          "%d trace(s) x %d day(s), %lld UAV steps in %.1f s -> %s (open it in a browser)\n",
          r.traces, r.days, static_cast<long long>(r.uav_steps), r.seconds, r.index_html.c_str());
    };
  });
}

}  // namespace tsrl::cli
