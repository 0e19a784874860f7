#pragma once
// The presets of experiments/configs, embedded at build time.

#include <string>
#include <vector>

namespace tsrl {

struct EmbeddedPreset {
  const char* name;  // file name without .yaml
  const char* yaml;
};

const std::vector<EmbeddedPreset>& EmbeddedPresets();
// nullptr when there is no such preset.
const char* FindEmbeddedPreset(const std::string& name);

}  // namespace tsrl
