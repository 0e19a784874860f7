#pragma once
// Facts about this build, recorded in every run's manifest.

namespace tsrl {

const char* TsrlVersion();
// Commit of the source tree at build time, with "-dirty" when it had uncommitted changes.
const char* GitCommit();
const char* BuildType();

}  // namespace tsrl
