#include "bench_results.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/config/config.h"
#include "core/data/preprocess.h"
#include "core/util/atomic_file.h"
#include "core/util/progress.h"
#include "core/util/strings.h"
#include "core/weather/fetch.h"

namespace tsrl::bench {

std::string ResultsPath() {
  if (const char* env = std::getenv("TSRL_BENCH_RESULTS")) return env;
  char self[4096];
  ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  std::filesystem::path dir = n > 0 ? std::filesystem::path(std::string(self, n)).parent_path()
                                    : std::filesystem::current_path();
  return (dir / "results.csv").string();
}

void RecordResult(const std::string& name, double value, const std::string& unit) {
  std::string path = ResultsPath();
  std::vector<std::string> lines;
  {
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line != "name,value,unit" && line.rfind(name + ",", 0) != 0)
        lines.push_back(line);
  }
  std::string out = "name,value,unit\n";
  for (const auto& l : lines) out += l + "\n";
  out += name + "," + FormatDouble(value) + "," + unit + "\n";
  WriteFileAtomically(path, out);
  std::printf("%-32s %14.6g %s\n", name.c_str(), value, unit.c_str());
}

std::string SyntheticCityDir() {
  std::string dir = (std::filesystem::path(ResultsPath()).parent_path() / "hangzhou").string();
  if (!FileExists(JoinPath(dir, "weather.csv"))) {
    Progress::SetQuiet(true);
    PreprocessOptions pre;
    pre.synthetic = true;
    pre.out_dir = dir;
    pre.config = LoadConfig({}, {});
    pre.run.command = "preprocess";
    RunPreprocess(pre);
    FetchWeatherOptions w;
    w.synthetic = true;
    w.out_dir = dir;
    w.config = pre.config;
    w.run.command = "fetch-weather";
    RunFetchWeather(w);
  }
  return dir;
}

}  // namespace tsrl::bench
