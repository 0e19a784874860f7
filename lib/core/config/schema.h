#pragma once
// The config schema's key table (internal to lib/core/config; schema.cpp): every Field in
// schema order, and lookups by dotted key.

#include <string>
#include <vector>

#include "core/config/schema_fields.h"

namespace tsrl::schema {

// Every key in schema order (the order of `tsrl config` and config.yaml).
const std::vector<Field>& Schema();
// The field of a dotted key; nullptr when there is none.
const Field* FindField(const std::string& key);
// Whether some key lies under the dotted `prefix` (e.g. "low.reward").
bool IsSection(const std::string& prefix);

}  // namespace tsrl::schema
