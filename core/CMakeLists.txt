# Header-only basics shared by every layer (random numbers). Depends on nothing.
add_library(homeo_core INTERFACE)
add_library(homeo::core ALIAS homeo_core)
target_include_directories(homeo_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The build's version and commit. The commit header is rewritten at every build when the commit
# changed (not only at configure time), so the report's provenance stays current.
set(commit_header ${CMAKE_BINARY_DIR}/generated/build_commit.h)
add_custom_target(homeo_commit_stamp
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${commit_header} -P ${CMAKE_SOURCE_DIR}/cmake/commit.cmake
  BYPRODUCTS ${commit_header}
  COMMENT "" VERBATIM)
add_library(homeo_build_info STATIC src/build_info.cc)
add_dependencies(homeo_build_info homeo_commit_stamp)
target_include_directories(homeo_build_info PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${CMAKE_BINARY_DIR}/generated)
target_compile_definitions(homeo_build_info PRIVATE
  HOMEO_VERSION="${PROJECT_VERSION}" HOMEO_MODEL_VERSION="${HOMEO_MODEL_VERSION}")
