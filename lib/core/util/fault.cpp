#include "core/util/fault.h"

#include <cstdlib>

#include "core/util/strings.h"

namespace tsrl {

std::optional<std::string> InjectedFault(std::string_view name) {
  const char* spec = std::getenv("TSRL_FAULT_INJECT");
  if (!spec || !*spec) return std::nullopt;
  for (const auto& item : Split(spec, ',')) {
    std::string_view entry = Trim(item);
    size_t colon = entry.find(':');
    std::string_view key = entry.substr(0, colon);
    if (key == name)
      return std::string(colon == std::string_view::npos ? "" : entry.substr(colon + 1));
  }
  return std::nullopt;
}

}  // namespace tsrl
