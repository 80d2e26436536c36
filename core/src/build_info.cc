#include "homeo/core/build_info.h"

#include "build_commit.h"  // generated at build time (cmake/commit.cmake)

namespace homeo {

const char* Version() { return HOMEO_VERSION; }
const char* GitCommit() { return HOMEO_GIT_COMMIT; }
const char* ModelVersion() { return HOMEO_MODEL_VERSION; }

}  // namespace homeo
