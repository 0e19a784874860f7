#pragma once
// The field builders of the config schema (internal to lib/core/config): one Field per key,
// holding how to parse its YAML value into Config (with the allowed values in the error) and
// how to write it back through yaml-cpp's emitter, in flow style. The key table that uses them
// is schema.cpp.

#include <yaml-cpp/yaml.h>

#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/config/config.h"
#include "core/util/strings.h"

namespace tsrl::schema {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

// What was wrong with a value; the loader prefixes where it came from and the key.
struct FieldError {
  std::string message;
};

struct Field {
  std::string key;
  std::string doc;
  std::function<void(Config&, const YAML::Node&)> parse;
  // Writes the value (a scalar or a flow sequence) where the emitter stands.
  std::function<void(YAML::Emitter&, const Config&)> emit;
};

// The settings of every config YAML tsrl writes (`null` spelled out).
void ConfigureEmitter(YAML::Emitter* e);
// The value of `field` as YAML text on its own ("[20, 20]", "\"hangzhou\"", "0.5").
std::string ValueText(const Field& field, const Config& config);
// A flow sequence of the (plain) scalars `items`: [a, b, c].
void EmitFlowList(YAML::Emitter& e, const std::vector<std::string>& items);

// Throws FieldError "expected <expected>, got <what n holds>".
[[noreturn]] void Bad(const std::string& expected, const YAML::Node& n);
// "a number in [lo, hi]", "an integer >= lo", ... (`what` is "number" or "integer").
std::string RangeText(const char* what, double lo, double hi, bool lo_open);
double ParseReal(const YAML::Node& n, double lo, double hi, bool lo_open, const std::string& exp);
int64_t ParseInteger(const YAML::Node& n, double lo, double hi, const std::string& exp);

// The fields whose value spreads over several members of Config.
Field BboxField(const char* key, const char* doc);
Field DepotField(const char* key, const char* doc);
Field LevelsField(const char* key, const char* doc);

// The builders below take the key's name and an accessor `get` that returns a reference to the
// member on a Config and on a const Config (schema.cpp's TSRL_KEY writes both at once).

template <class Get>
Field Real(const char* key, Get get, double lo, double hi, const char* doc, bool lo_open = false) {
  std::string exp = RangeText("number", lo, hi, lo_open);
  return {key, doc,
          [=](Config& c, const YAML::Node& n) { get(c) = ParseReal(n, lo, hi, lo_open, exp); },
          [=](YAML::Emitter& e, const Config& c) { e << FormatDouble(get(c)); }};
}

template <class Get>
Field Positive(const char* key, Get get, double hi, const char* doc) {
  return Real(key, get, 0, hi, doc, /*lo_open=*/true);
}

template <class Get>
Field Int(const char* key, Get get, double lo, double hi, const char* doc) {
  std::string exp = RangeText("integer", lo, hi, false);
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            get(c) = static_cast<std::remove_reference_t<decltype(get(c))>>(
                ParseInteger(n, lo, hi, exp));
          },
          [=](YAML::Emitter& e, const Config& c) { e << std::to_string(get(c)); }};
}

template <class Get>
Field Seed(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            get(c) = static_cast<uint64_t>(ParseInteger(n, 0, 9.0e15, "an integer seed >= 0"));
          },
          [=](YAML::Emitter& e, const Config& c) { e << std::to_string(get(c)); }};
}

template <class Get>
Field Text(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsScalar() || Trim(n.Scalar()).empty()) Bad("a non-empty string", n);
            get(c) = std::string(Trim(n.Scalar()));
          },
          [=](YAML::Emitter& e, const Config& c) { e << YAML::DoubleQuoted << get(c); }};
}

template <class Get>
Field Flag(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            std::string v = n.IsScalar() ? ToLower(Trim(n.Scalar())) : "";
            if (v == "true" || v == "yes" || v == "on")
              get(c) = true;
            else if (v == "false" || v == "no" || v == "off")
              get(c) = false;
            else
              Bad("true or false", n);
          },
          [=](YAML::Emitter& e, const Config& c) { e << static_cast<bool>(get(c)); }};
}

template <class E, class Get>
Field Choice(const char* key, Get get, std::vector<std::pair<std::string, E>> options,
             const char* doc) {
  std::vector<std::string> names;
  for (auto& [name, value] : options) names.push_back(name);
  std::string exp = "one of: " + Join(names, ", ");
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsScalar()) Bad(exp, n);
            for (auto& [name, value] : options)
              if (ToLower(Trim(n.Scalar())) == name) {
                get(c) = value;
                return;
              }
            Bad(exp, n);
          },
          [=](YAML::Emitter& e, const Config& c) {
            for (auto& [name, value] : options)
              if (get(c) == value) {
                e << name;
                return;
              }
            e << YAML::DoubleQuoted << "?";
          }};
}

template <class Get>
Field DateField(const char* key, Get get, const char* doc) {
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            std::optional<Date> d;
            if (n.IsScalar()) d = ParseIsoDate(n.Scalar());
            if (!d) Bad("a date YYYY-MM-DD", n);
            get(c) = *d;
          },
          [=](YAML::Emitter& e, const Config& c) { e << FormatIsoDate(get(c)); }};
}

template <class Get>
Field Clock(const char* key, Get get, const char* doc) {
  return {
      key, doc,
      [=](Config& c, const YAML::Node& n) {
        std::optional<int> m;
        if (n.IsScalar()) m = ParseClock(n.Scalar());
        if (!m) Bad("a local time HH:MM", n);
        get(c) = *m;
      },
      [=](YAML::Emitter& e, const Config& c) { e << YAML::DoubleQuoted << FormatClock(get(c)); }};
}

template <size_t N, class Get>
Field IntArray(const char* key, Get get, double lo, double hi, const char* doc) {
  std::string exp = "a list of " + std::to_string(N) + " integers in [" + FormatDouble(lo) + ", " +
                    FormatDouble(hi) + "]";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() != N) Bad(exp, n);
            auto& out = get(c);
            for (size_t i = 0; i < N; ++i)
              out[i] = static_cast<int>(ParseInteger(n[i], lo, hi, exp));
          },
          [=](YAML::Emitter& e, const Config& c) {
            std::vector<std::string> items;
            for (int v : get(c)) items.push_back(std::to_string(v));
            EmitFlowList(e, items);
          }};
}

// A non-empty list of numbers in [lo, hi].
template <class Get>
Field RealList(const char* key, Get get, double lo, double hi, const char* doc) {
  std::string exp =
      "a non-empty list of numbers in [" + FormatDouble(lo) + ", " + FormatDouble(hi) + "]";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() == 0) Bad(exp, n);
            auto& out = get(c);
            out.clear();
            for (const auto& v : n) out.push_back(ParseReal(v, lo, hi, false, exp));
          },
          [=](YAML::Emitter& e, const Config& c) {
            std::vector<std::string> items;
            for (double v : get(c)) items.push_back(FormatDouble(v));
            EmitFlowList(e, items);
          }};
}

// A number >= 0, or `auto` (stored as an empty optional: the value is measured).
template <class Get>
Field AutoOrReal(const char* key, Get get, const char* doc) {
  std::string exp = "auto or a number >= 0";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (n.IsScalar() && ToLower(Trim(n.Scalar())) == "auto") {
              get(c).reset();
              return;
            }
            get(c) = ParseReal(n, 0, kInf, false, exp);
          },
          [=](YAML::Emitter& e, const Config& c) {
            e << (get(c) ? FormatDouble(*get(c)) : std::string("auto"));
          }};
}

}  // namespace tsrl::schema
