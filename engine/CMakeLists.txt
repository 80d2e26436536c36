add_library(homeo_engine
  src/spec.cc
  src/schema.cc
  src/trial.cc
  src/run.cc
  src/bench.cc
  src/output.cc
  src/pareto_cmd.cc
  src/report.cc
)
add_library(homeo::engine ALIAS homeo_engine)
target_include_directories(homeo_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(homeo_engine PUBLIC
  HOMEO_VERSION="${PROJECT_VERSION}"
  HOMEO_MODEL_VERSION="${HOMEO_MODEL_VERSION}"
  HOMEO_GIT_COMMIT="${HOMEO_GIT_COMMIT}")
target_link_libraries(homeo_engine
  PUBLIC homeo::robots homeo::learners homeo::analysis homeo::data homeo::core
  PRIVATE tomlplusplus::tomlplusplus TBB::tbb Threads::Threads)

add_executable(homeo src/main.cc)
target_link_libraries(homeo PRIVATE homeo::engine Boost::program_options)
