#pragma once
// Small string helpers shared by the parsers and writers.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tsrl {

std::string_view Trim(std::string_view s);
std::vector<std::string> Split(std::string_view s, char sep);
std::string Join(const std::vector<std::string>& parts, std::string_view sep);
std::string ToLower(std::string_view s);
// How a method's name is matched: case, spaces, '/', '-' and '_' do not count, so "w/o SD",
// "wo-sd" and "WO_SD" are one name.
std::string NameKey(std::string_view name);

// Strict parsers: the whole (trimmed) field must be a number. Empty, "nan" and garbage give
// nullopt, so callers can count the row as rejected.
std::optional<double> ParseDouble(std::string_view s);
std::optional<int64_t> ParseInt(std::string_view s);

// Shortest text that reads back as the same double; identical across runs and thread counts.
std::string FormatDouble(double v);
// Fixed number of decimals, for human-readable tables.
std::string FormatFixed(double v, int decimals);

// Levenshtein distance, used to suggest the key a user probably meant.
int EditDistance(std::string_view a, std::string_view b);

// Quotes an argument for display as a shell command line.
std::string ShellQuote(std::string_view arg);

}  // namespace tsrl
