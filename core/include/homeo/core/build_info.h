#pragma once
// What this build of homeo is: version, the commit it was built from (stamped at build time)
// and the model version that goes into every trial key.

namespace homeo {

const char* Version();       ///< e.g. "0.1.0"
const char* GitCommit();     ///< short hash, "-dirty" with uncommitted changes, or "unknown"
const char* ModelVersion();  ///< e.g. "homeo-model-2"

}  // namespace homeo
