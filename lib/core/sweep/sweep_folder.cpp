#include "core/sweep/sweep_folder.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "core/config/run_folder.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/folder_lock.h"
#include "core/util/interrupt.h"
#include "core/util/strings.h"

namespace tsrl {

namespace {

// What a cell needs besides the spec, as inputs.yaml records it.
struct SweepInputs {
  std::string data, low;
  int threads = 1;
  std::vector<std::string> configs, sets;
};

SweepInputs InputsOf(const SweepOptions& o) {
  return {o.spec.data, o.spec.low, o.threads, o.spec.overrides.configs, o.spec.overrides.sets};
}

void EmitList(YAML::Emitter* out, const char* key, const std::vector<std::string>& items) {
  *out << YAML::Key << key << YAML::Value;
  if (items.empty()) *out << YAML::Flow;  // "config: []"
  *out << YAML::BeginSeq;
  for (const auto& item : items) *out << YAML::DoubleQuoted << item;
  *out << YAML::EndSeq;
}

std::string InputsYaml(const SweepInputs& in) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "data" << YAML::Value << YAML::DoubleQuoted << in.data;
  out << YAML::Key << "low" << YAML::Value << YAML::DoubleQuoted << in.low;
  out << YAML::Key << "threads" << YAML::Value << in.threads;
  EmitList(&out, "config", in.configs);
  EmitList(&out, "set", in.sets);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

// A list of inputs.yaml; null, like a missing key, is an empty list (docs/formats.md §12).
std::vector<std::string> ReadList(const YAML::Node& node) {
  std::vector<std::string> items;
  if (node && node.IsSequence())
    for (const auto& item : node) items.push_back(item.as<std::string>());
  return items;
}

SweepInputs ReadInputs(const std::string& path) {
  try {
    const YAML::Node root = YAML::Load(ReadFile(path));
    SweepInputs in;
    in.data = root["data"] ? root["data"].as<std::string>() : "";
    in.low = root["low"] ? root["low"].as<std::string>() : "";
    in.threads = root["threads"] ? root["threads"].as<int>() : 1;
    in.configs = ReadList(root["config"]);
    in.sets = ReadList(root["set"]);
    return in;
  } catch (const YAML::Exception& e) {
    throw UsageError(path + " is not a sweep's inputs.yaml (" + e.msg + "); choose another --out");
  }
}

std::string Describe(const std::vector<std::string>& items) {
  return items.empty() ? "none" : Join(items, " ");
}

// Throws UsageError naming the first input the folder's sweep ran with otherwise.
void CompareInputs(const SweepOptions& o, const SweepInputs& was, const SweepInputs& now,
                   bool compare_threads) {
  auto refuse = [&](const std::string& option, const std::string& then, const std::string& given) {
    throw UsageError(fmt::format(
        "{} was run with other {} ({} in its inputs.yaml, {} now); use the same ones or choose "
        "another --out",
        o.out_dir, option, then.empty() ? "none" : then, given.empty() ? "none" : given));
  };
  if (was.data != now.data) refuse("--data", was.data, now.data);
  if (was.low != now.low) refuse("--low", was.low, now.low);
  if (compare_threads && was.threads != now.threads)
    refuse("--threads", std::to_string(was.threads), std::to_string(now.threads));
  if (was.configs != now.configs) refuse("--config", Describe(was.configs), Describe(now.configs));
  if (was.sets != now.sets) refuse("--set", Describe(was.sets), Describe(now.sets));
}

// The comparison both PrepareSweepFolder and CheckSweepFolder make, once the folder holds a
// sweep.
void CompareWithFolder(const SweepOptions& o, bool compare_threads) {
  const std::string spec_copy = JoinPath(o.out_dir, "spec.yaml");
  const std::string inputs = JoinPath(o.out_dir, "inputs.yaml");
  if (ReadFile(spec_copy) != o.spec.text)
    throw UsageError(o.out_dir + " holds a sweep of another spec (its spec.yaml differs from " +
                     o.spec.path + "); choose another --out");
  if (FileExists(inputs)) CompareInputs(o, ReadInputs(inputs), InputsOf(o), compare_threads);
}

}  // namespace

std::string CellDir(const SweepOptions& o, size_t index) {
  return JoinPath(o.out_dir, CellName(index));
}

void PrepareSweepFolder(const SweepOptions& o) {
  // Cells started at once on a new folder (`--cell`, `--train-seed`) take turns, so that none
  // reads the folder while another is making it its own.
  const FolderLock turn = FolderLock::AwaitDirectory(o.out_dir);
  // A sweep folder is known by its spec.yaml; without one it must be new or empty, but for what
  // `ablate` puts there first (its spec and the cell it links a model into).
  const std::string spec_copy = JoinPath(o.out_dir, "spec.yaml");
  if (FileExists(spec_copy)) {
    CompareWithFolder(o, true);
  } else {
    RunFolderOptions fresh;
    fresh.expected = {"ablation.yaml", "cell-*"};
    RequireOwnFolder(o.out_dir, "sweep", fresh);
  }
  // spec.yaml last: the folder is a sweep's once both files are there.
  WriteFileAtomically(JoinPath(o.out_dir, "inputs.yaml"), InputsYaml(InputsOf(o)));
  WriteFileAtomically(spec_copy, o.spec.text);
}

void CheckSweepFolder(const SweepOptions& o) {
  if (!FileExists(JoinPath(o.out_dir, "spec.yaml")))
    throw UsageError(o.out_dir +
                     " holds no sweep (it has no spec.yaml): run the sweep first; --collect "
                     "builds sweep.csv from its cells");
  CompareWithFolder(o, false);
}

SweepStatus ReadSweepStatus(const SweepOptions& o) {
  SweepStatus status;
  status.cells = o.spec.points.size();
  for (size_t i = 0; i < status.cells; ++i) {
    if (i % 256 == 0) CheckInterrupt();
    if (RunStatus(CellDir(o, i)) == "complete")
      ++status.complete;
    else
      status.pending.push_back(i);
  }
  return status;
}

std::string CellList(const std::vector<size_t>& cells, size_t most) {
  std::vector<std::string> names;
  for (size_t i = 0; i < cells.size() && i < most; ++i) names.push_back(CellName(cells[i]));
  std::string text = Join(names, ", ");
  if (cells.size() > most) text += fmt::format(" and {} more", cells.size() - most);
  return text;
}

}  // namespace tsrl
