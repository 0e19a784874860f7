// tsrl fetch-weather: hourly 100 m wind (Open-Meteo, a file, or synthetic) -> weather.csv.

#include <cstdio>
#include <memory>

#include "commands.h"
#include "core/weather/fetch.h"

namespace tsrl::cli {

void AddFetchWeather(CLI::App& root, RunFn* run) {
  struct State {
    CommonOptions common;
    FetchWeatherOptions options;
    std::string base_url;
  };
  auto s = std::make_shared<State>();
  auto* app =
      root.add_subcommand("fetch-weather", "hourly 100 m wind -> weather.csv in the city folder");
  app->add_option("--base-url", s->base_url,
                  "Open-Meteo archive base URL (default weather.base_url)");
  app->add_option("--from-file", s->options.from_file, "a downloaded Open-Meteo JSON or CSV");
  app->add_flag("--synthetic", s->options.synthetic, "write the seeded synthetic series");
  app->add_flag("--refresh", s->options.refresh, "ignore the cached raw response");
  AddCommonOptions(app, &s->common, "city folder");
  app->callback([run, s] {
    *run = [s] {
      StartCommand("fetch-weather", s->common);
      CommonOptions resolved = s->common;
      if (!s->base_url.empty()) resolved.sets.push_back("weather.base_url=" + s->base_url);
      s->options.config = ResolveConfig(resolved, s->common.out, CityFolder::kOptional);
      s->options.out_dir = s->common.out;
      s->options.run = MakeRunInfo("fetch-weather", resolved);
      FetchWeatherResult r = RunFetchWeather(s->options);
      std::printf("weather: %d hours (%d filled) from %s%s, mean wind %.2f m/s -> %s/weather.csv\n",
                  r.hours, r.filled, r.source.c_str(), r.from_cache ? " (cached)" : "",
                  r.mean_speed_ms, s->options.out_dir.c_str());
    };
  });
}

}  // namespace tsrl::cli
