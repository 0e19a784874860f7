// Preprocessing throughput and peak memory on a 1.8 M-row LaDe-format file (the size of the real
// Hangzhou file), measured on the real command: `tsrl preprocess --lade big.csv` in a child
// process, whose peak RSS comes from getrusage(RUSAGE_CHILDREN).

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "bench_results.h"
#include "core/config/config.h"
#include "core/data/synthetic.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(tsrl::bench::ResultsPath()).parent_path();
  fs::path tsrl_bin = argc > 1 ? fs::path(argv[1]) : dir.parent_path() / "tsrl";
  fs::path csv = dir / "lade_1p8m.csv";
  constexpr int kDays = 92;
  constexpr int kRowsPerDay = 19566;  // 92 x 19566 = 1.8 M rows
  if (!fs::exists(csv)) {
    std::fprintf(stderr, "generating %s (1.8 M rows)...\n", csv.c_str());
    tsrl::Config c = tsrl::LoadConfig({}, {"data.orders_per_day=" + std::to_string(kRowsPerDay)});
    tsrl::WriteSyntheticLade(c, csv.string());
  }
  int64_t rows = 0;
  {
    std::FILE* f = std::fopen(csv.c_str(), "rb");
    int ch;
    while ((ch = std::fgetc(f)) != EOF) rows += ch == '\n';
    std::fclose(f);
    rows -= 1;  // header
  }
  fs::path out = dir / "preprocess_out";
  auto t0 = std::chrono::steady_clock::now();
  pid_t pid = fork();
  if (pid == 0) {
    setenv("TSRL_QUIET", "1", 1);
    execl(tsrl_bin.c_str(), "tsrl", "preprocess", "--lade", csv.c_str(), "--out", out.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "tsrl preprocess failed (status %d)\n", status);
    return 1;
  }
  rusage usage{};
  getrusage(RUSAGE_CHILDREN, &usage);
  std::printf("preprocess: %lld rows over %d days in %.2f s\n", static_cast<long long>(rows), kDays,
              seconds);
  tsrl::bench::RecordResult("preprocess_rows_per_s", rows / seconds, "rows/s");
  tsrl::bench::RecordResult("preprocess_peak_rss_mb", usage.ru_maxrss / 1024.0, "MB");
  fs::remove_all(out);
  return 0;
}
