// Loading a config: the default preset, then each --config file (or embedded preset), then each
// --set. Each YAML document is flattened to dotted leaf keys, so an unknown key is reported with
// the file and line it came from and the key the user probably meant; the merged leaves are
// then parsed into Config by the key table (schema.cpp) and checked across keys.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "core/config/config.h"
#include "core/config/presets.h"
#include "core/config/schema.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

using schema::Field;
using schema::FieldError;
using schema::FindField;
using schema::IsSection;
using schema::Schema;

constexpr const char* kDefaultPreset = "hangzhou";

std::string Suggest(const std::string& key) {
  std::string best;
  int best_d = 1 << 30;
  for (const auto& f : Schema()) {
    int d = EditDistance(key, f.key);
    if (d < best_d) best_d = d, best = f.key;
  }
  std::string msg;
  if (best_d <= std::max<int>(2, key.size() / 3)) msg = "; did you mean '" + best + "'?";
  // List the keys of the deepest existing section.
  std::string section = key;
  while (true) {
    size_t dot = section.rfind('.');
    if (dot == std::string::npos) {
      section.clear();
      break;
    }
    section = section.substr(0, dot);
    if (IsSection(section)) break;
  }
  std::vector<std::string> list;  // in schema order
  for (const auto& f : Schema()) {
    if (!section.empty() && f.key.compare(0, section.size() + 1, section + ".") != 0) continue;
    std::string rest = section.empty() ? f.key : f.key.substr(section.size() + 1);
    size_t dot = rest.find('.');
    std::string child = dot == std::string::npos ? rest : rest.substr(0, dot) + ".*";
    if (std::find(list.begin(), list.end(), child) == list.end()) list.push_back(child);
  }
  msg += " (keys " +
         (section.empty() ? std::string("at the top level") : "under '" + section + "'") + ": " +
         Join(list, ", ") + ")";
  return msg;
}

struct Leaf {
  YAML::Node value;
  std::string origin;  // "file:line" or "--set k=v"
};
using FlatConfig = std::map<std::string, Leaf>;

void Flatten(const YAML::Node& node, const std::string& prefix, const std::string& file,
             FlatConfig* out) {
  if (!node.IsMap()) {
    std::string where = file + ":" + std::to_string(node.Mark().line + 1);
    if (prefix.empty()) throw UsageError(where + ": a config file must be a map of keys");
    throw UsageError(where + ": '" + prefix + "' is a section" + Suggest(prefix + ".x") +
                     ", not a value");
  }
  for (auto it = node.begin(); it != node.end(); ++it) {
    std::string name = it->first.Scalar();
    std::string key = prefix.empty() ? name : prefix + "." + name;
    std::string where = file + ":" + std::to_string(it->first.Mark().line + 1);
    if (FindField(key)) {
      (*out)[key] = Leaf{it->second, where};
    } else if (IsSection(key)) {
      Flatten(it->second, key, file, out);
    } else {
      throw UsageError(where + ": unknown key '" + key + "'" + Suggest(key));
    }
  }
}

void MergeDocument(const std::string& text, const std::string& name, FlatConfig* flat) {
  YAML::Node doc;
  try {
    doc = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw UsageError(name + ":" + std::to_string(e.mark.line + 1) + ": invalid YAML: " + e.msg);
  }
  if (doc.IsNull()) return;  // an empty file changes nothing
  Flatten(doc, "", name, flat);
}

void MergeFile(const std::string& file, FlatConfig* flat) {
  if (FileExists(file)) {
    MergeDocument(ReadSmallFile(file, kMaxConfigFileBytes, "config file"), file, flat);
    return;
  }
  std::string stem = file;
  if (stem.size() > 5 && stem.substr(stem.size() - 5) == ".yaml") stem.resize(stem.size() - 5);
  if (const char* preset = FindEmbeddedPreset(stem)) {
    MergeDocument(preset, "preset " + stem, flat);
    return;
  }
  std::vector<std::string> names;
  for (const auto& p : EmbeddedPresets()) names.push_back(p.name);
  throw UsageError("config file '" + file + "' not found (embedded presets: " + Join(names, ", ") +
                   ")");
}

void ApplySet(const std::string& assignment, FlatConfig* flat) {
  std::string origin = "--set " + assignment;
  size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) throw UsageError(origin + ": expected dotted.key=value");
  std::string key(Trim(assignment.substr(0, eq)));
  std::string value = assignment.substr(eq + 1);
  if (!FindField(key)) {
    if (IsSection(key))
      throw UsageError(origin + ": '" + key + "' is a section" + Suggest(key + ".x") +
                       "; set one key at a time");
    throw UsageError(origin + ": unknown key '" + key + "'" + Suggest(key));
  }
  YAML::Node node;
  try {
    node = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw UsageError(origin + ": value is not a YAML scalar or flow value: " + e.msg);
  }
  (*flat)[key] = Leaf{node, origin};
}

void Check(bool ok, const std::string& message) {
  if (!ok) throw UsageError("config: " + message);
}

// Rules that involve more than one key.
void Validate(const Config& c) {
  // The name is a label in every CSV row, table and page: one line of text (a CSV field may
  // not span lines, docs/formats.md §1).
  for (size_t k = 0; k < c.city.name.size(); ++k) {
    const auto ch = static_cast<unsigned char>(c.city.name[k]);
    Check(ch >= 0x20 && ch != 0x7f, "city.name: character " + std::to_string(k + 1) +
                                        " is a control character (code " + std::to_string(int(ch)) +
                                        ": a line break, a tab, ...); give a name on one line");
  }
  Check(c.city.end_date >= c.city.start_date, "city.end_date is before city.start_date");
  Check(c.episode.end_min > c.episode.start_min, "episode.end must be after episode.start");
  Check(c.orders.min_window_min <= c.orders.max_window_min,
        "orders.min_window_min exceeds orders.max_window_min");
  Check(c.sensing.window_min_h <= c.sensing.window_max_h,
        "sensing.window_min_h exceeds sensing.window_max_h");
  Check(c.data.split[0] + c.data.split[1] + c.data.split[2] > 0, "data.split sums to zero");
  double episode_min = c.episode.end_min - c.episode.start_min;
  double slots = episode_min / c.coverage.slot_min;
  Check(std::abs(slots - std::round(slots)) < 1e-9,
        "coverage.slot_min (" + FormatDouble(c.coverage.slot_min) +
            ") must divide the episode length (" + FormatDouble(episode_min) + " min)");
  int dims[3] = {c.coverage.grid[0], c.coverage.grid[1], static_cast<int>(std::round(slots))};
  const char* names[3] = {"rows", "cols", "slots"};
  for (size_t k = 0; k < c.coverage.levels.size(); ++k)
    for (int d = 0; d < 3; ++d)
      Check(dims[d] % c.coverage.levels[k][d] == 0,
            "coverage.levels[" + std::to_string(k) + "] block " + names[d] + " " +
                std::to_string(c.coverage.levels[k][d]) + " does not divide " + names[d] + " " +
                std::to_string(dims[d]));
  Check(c.high.embed % c.high.heads == 0, "high.heads must divide high.embed");
  Check(c.coverage.levels[0] == (std::array<int, 3>{1, 1, 1}),
        "coverage.levels[0] must be the finest level [1, 1, 1]");
}

Config Resolve(const FlatConfig& flat) {
  Config config;
  for (const auto& field : Schema()) {
    auto it = flat.find(field.key);
    if (it == flat.end()) throw UsageError("config: key '" + field.key + "' has no value");
    try {
      field.parse(config, it->second.value);
    } catch (const FieldError& e) {
      throw UsageError(it->second.origin + ": key '" + field.key + "': " + e.message);
    }
  }
  Validate(config);
  return config;
}

}  // namespace

const char* FindEmbeddedPreset(const std::string& name) {
  for (const auto& p : EmbeddedPresets())
    if (name == p.name) return p.yaml;
  return nullptr;
}

Config LoadConfig(const std::vector<std::string>& files, const std::vector<std::string>& sets) {
  FlatConfig flat;
  MergeDocument(FindEmbeddedPreset(kDefaultPreset), std::string("preset ") + kDefaultPreset, &flat);
  for (const auto& f : files) MergeFile(f, &flat);
  for (const auto& s : sets) ApplySet(s, &flat);
  return Resolve(flat);
}

Config LoadConfigOver(const std::string& base_file, const std::vector<std::string>& files,
                      const std::vector<std::string>& sets) {
  FlatConfig flat;
  MergeDocument(FindEmbeddedPreset(kDefaultPreset), std::string("preset ") + kDefaultPreset, &flat);
  MergeFile(base_file, &flat);
  for (const auto& f : files) MergeFile(f, &flat);
  for (const auto& s : sets) ApplySet(s, &flat);
  return Resolve(flat);
}

Config ApplySets(const Config& config, const std::vector<std::string>& sets) {
  FlatConfig flat;
  MergeDocument(ConfigToYaml(config), "the resolved config", &flat);
  for (const auto& s : sets) ApplySet(s, &flat);
  return Resolve(flat);
}

std::string ConfigValueText(const Config& config, const std::string& key) {
  const Field* f = FindField(key);
  if (!f) throw UsageError("unknown key '" + key + "'" + Suggest(key));
  return schema::ValueText(*f, config);
}

int64_t ParseIntegerAs(const std::string& key, const std::string& text, const std::string& origin) {
  const Field* f = FindField(key);
  if (!f) throw UsageError("unknown key '" + key + "'" + Suggest(key));
  Config scratch;
  try {
    f->parse(scratch, YAML::Node(std::string(Trim(text))));
  } catch (const FieldError& e) {
    throw UsageError(origin + ": '" + text + "' (as " + key + "): " + e.message);
  }
  return std::stoll(schema::ValueText(*f, scratch));
}

int64_t ParseIntegerIn(const std::string& text, int64_t lo, int64_t hi, const std::string& origin) {
  std::string exp = schema::RangeText("integer", double(lo), double(hi), false);
  try {
    // One option's value is the integer alone: " 5" is refused as "0x10" is.
    if (Trim(text) != text) schema::Bad(exp, YAML::Node(text));
    return schema::ParseInteger(YAML::Node(text), double(lo), double(hi), exp);
  } catch (const FieldError& e) {
    throw UsageError(origin + ": " + e.message);
  }
}

}  // namespace tsrl
