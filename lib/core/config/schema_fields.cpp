#include "core/config/schema_fields.h"

#include <array>
#include <cmath>

#include "core/util/error.h"

namespace tsrl::schema {

namespace {

std::string Shown(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list of " + std::to_string(n.size());
  return "a map";
}

}  // namespace

void Bad(const std::string& expected, const YAML::Node& n) {
  throw FieldError{"expected " + expected + ", got " + Shown(n)};
}

std::string RangeText(const char* what, double lo, double hi, bool lo_open) {
  // Integral bounds as integers (1000000000000, not 1e+12), others as the shortest text.
  auto f = [](double v) {
    return v == std::floor(v) && std::abs(v) < 1e15 ? std::to_string(static_cast<int64_t>(v))
                                                    : FormatDouble(v);
  };
  std::string base = std::string("a") + (what[0] == 'i' ? "n " : " ") + what;
  if (lo == -kInf && hi == kInf) return base;
  if (hi == kInf) return base + (lo_open ? " > " : " >= ") + f(lo);
  if (lo == -kInf) return base + " <= " + f(hi);
  return base + " in " + (lo_open ? "(" : "[") + f(lo) + ", " + f(hi) + "]";
}

double ParseReal(const YAML::Node& n, double lo, double hi, bool lo_open, const std::string& exp) {
  if (!n.IsScalar()) Bad(exp, n);
  auto v = ParseDouble(n.Scalar());
  if (!v || *v < lo || *v > hi || (lo_open && *v == lo)) Bad(exp, n);
  return *v;
}

int64_t ParseInteger(const YAML::Node& n, double lo, double hi, const std::string& exp) {
  if (!n.IsScalar()) Bad(exp, n);
  auto v = ParseInt(n.Scalar());
  if (!v || *v < lo || *v > hi) Bad(exp, n);
  return *v;
}

void ConfigureEmitter(YAML::Emitter* e) { e->SetNullFormat(YAML::LowerNull); }

std::string ValueText(const Field& field, const Config& config) {
  YAML::Emitter e;
  ConfigureEmitter(&e);
  field.emit(e, config);
  if (!e.good()) throw RuntimeError("cannot write " + field.key + " as YAML: " + e.GetLastError());
  return e.c_str();
}

void EmitFlowList(YAML::Emitter& e, const std::vector<std::string>& items) {
  e << YAML::Flow << YAML::BeginSeq;
  for (const auto& item : items) e << item;
  e << YAML::EndSeq;
}

Field BboxField(const char* key, const char* doc) {
  std::string exp = "[lat_min, lat_max, lng_min, lng_max] in degrees";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() != 4) Bad(exp, n);
            double v[4];
            for (int i = 0; i < 4; ++i) v[i] = ParseReal(n[i], -180, 180, false, exp);
            if (!(v[0] < v[1]) || !(v[2] < v[3]) || v[0] < -90 || v[1] > 90)
              throw FieldError{"expected " + exp +
                               " with lat_min < lat_max <= 90 and lng_min < lng_max"};
            c.city.bbox = {v[0], v[1], v[2], v[3]};
          },
          [=](YAML::Emitter& e, const Config& c) {
            const Bbox& b = c.city.bbox;
            EmitFlowList(e, {FormatDouble(b.lat_min), FormatDouble(b.lat_max),
                             FormatDouble(b.lng_min), FormatDouble(b.lng_max)});
          }};
}

Field DepotField(const char* key, const char* doc) {
  std::string exp = "null (median of the accept GPS) or [lng, lat]";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (n.IsNull() || (n.IsSequence() && n.size() == 0)) {
              c.city.depot.reset();
              return;
            }
            if (!n.IsSequence() || n.size() != 2) Bad(exp, n);
            c.city.depot = LngLat{ParseReal(n[0], -180, 180, false, exp),
                                  ParseReal(n[1], -90, 90, false, exp)};
          },
          [=](YAML::Emitter& e, const Config& c) {
            if (!c.city.depot)
              e << YAML::Null;
            else
              EmitFlowList(e, {FormatDouble(c.city.depot->lng), FormatDouble(c.city.depot->lat)});
          }};
}

Field LevelsField(const char* key, const char* doc) {
  std::string exp = "a list of [rows, cols, slots] block sizes, integers >= 1";
  return {key, doc,
          [=](Config& c, const YAML::Node& n) {
            if (!n.IsSequence() || n.size() == 0) Bad(exp, n);
            c.coverage.levels.clear();
            for (const auto& lv : n) {
              if (!lv.IsSequence() || lv.size() != 3) Bad(exp, lv);
              std::array<int, 3> b;
              for (int i = 0; i < 3; ++i) b[i] = static_cast<int>(ParseInteger(lv[i], 1, 1e6, exp));
              c.coverage.levels.push_back(b);
            }
          },
          [=](YAML::Emitter& e, const Config& c) {
            e << YAML::Flow << YAML::BeginSeq;
            for (auto& b : c.coverage.levels)
              EmitFlowList(e, {std::to_string(b[0]), std::to_string(b[1]), std::to_string(b[2])});
            e << YAML::EndSeq;
          }};
}

}  // namespace tsrl::schema
