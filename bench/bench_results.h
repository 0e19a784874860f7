#pragma once
// Benchmarks record their headline figures in build/bench/results.csv (name,value,unit), the
// file `make bench` leaves behind. A figure recorded again replaces its old row.

#include <string>

namespace tsrl::bench {

// The results file: $TSRL_BENCH_RESULTS, or bench/results.csv next to the running binary.
std::string ResultsPath();
void RecordResult(const std::string& name, double value, const std::string& unit);

// Synthetic Hangzhou (orders + wind) in bench/hangzhou next to the results, built on first use.
std::string SyntheticCityDir();

}  // namespace tsrl::bench
