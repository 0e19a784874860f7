#include "support/test_support.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/config/config.h"
#include "core/data/preprocess.h"
#include "core/util/csv.h"
#include "core/util/progress.h"
#include "core/util/strings.h"
#include "core/weather/fetch.h"

namespace tsrl::testing {

TempDir::TempDir() {
  char tmpl[] = "/tmp/tsrl_test_XXXXXX";
  char* p = mkdtemp(tmpl);
  if (!p) std::abort();
  path_ = p;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string SourceDir() { return TSRL_SOURCE_DIR; }

std::string SharedDataDir() {
  std::string dir = SourceDir() + "/../shared/data";
  return std::filesystem::is_directory(dir) ? dir : "";
}

std::string FixturePath(const std::string& name) { return SourceDir() + "/tests/fixtures/" + name; }

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::vector<std::string>> ReadCsvRows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  CsvReader csv(path);
  while (csv.Next()) {
    std::vector<std::string> row;
    for (auto f : csv.fields()) row.emplace_back(f);
    rows.push_back(std::move(row));
  }
  return rows;
}

void MakeSyntheticCity(const std::string& dir, int days, const std::string& preset,
                       std::vector<std::string> sets) {
  Progress::SetQuiet(true);
  Config base = LoadConfig({preset}, {});
  sets.push_back("city.end_date=" + FormatIsoDate(base.city.start_date + (days - 1)));
  PreprocessOptions pre;
  pre.synthetic = true;
  pre.out_dir = dir;
  pre.config = LoadConfig({preset}, sets);
  pre.run.command = "preprocess";
  RunPreprocess(pre);
  FetchWeatherOptions weather;
  weather.synthetic = true;
  weather.out_dir = dir;
  weather.config = LoadConfigOver(dir + "/config.yaml", {}, {});
  weather.run.command = "fetch-weather";
  RunFetchWeather(weather);
}

CommandResult RunTsrl(const std::vector<std::string>& args) {
  TempDir tmp;
  std::string cmd = ShellQuote(std::string(TSRL_BINARY_DIR) + "/tsrl");
  for (const auto& a : args) cmd += " " + ShellQuote(a);
  cmd += " >" + tmp.File("out") + " 2>" + tmp.File("err");
  int status = std::system(("TSRL_QUIET=1 " + cmd).c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = ReadText(tmp.File("out"));
  r.err = ReadText(tmp.File("err"));
  return r;
}

}  // namespace tsrl::testing
