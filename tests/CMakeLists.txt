find_package(GTest REQUIRED)
include(GoogleTest)

# One gtest executable per tests/ subfolder, from every *_test.cc in it.
function(homeo_test_dir dir)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  if(NOT srcs)
    return()
  endif()
  set(exe homeo_${dir}_tests)
  add_executable(${exe} ${srcs})
  target_link_libraries(${exe} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE
    HOMEO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    HOMEO_BUILD_DIR="${CMAKE_BINARY_DIR}"
    HOMEO_BINARY="$<TARGET_FILE:homeo>")
  # HOMEO_RATES: no calibration of the machine running the tests changes their cost estimates
  gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
    ENVIRONMENT "HOMEO_RATES=${CMAKE_BINARY_DIR}/no-such-rates.toml")
endfunction()

homeo_test_dir(learners homeo::learners homeo::core)
homeo_test_dir(robots homeo::robots homeo::core)
homeo_test_dir(analysis homeo::analysis homeo::core)
homeo_test_dir(data homeo::data ZLIB::ZLIB)
# encode_test.cc checks the encoder's pieces (data/src/zlib_block.h) against zlib and a plain shuffle
target_include_directories(homeo_data_tests PRIVATE ${CMAKE_SOURCE_DIR}/data/src)
homeo_test_dir(engine homeo::report homeo::cluster homeo::run PkgConfig::HDF5 SQLite::SQLite3)
add_dependencies(homeo_engine_tests homeo)

find_package(benchmark QUIET)
if(benchmark_FOUND)
  file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cc)
  if(bench_srcs)
    add_executable(homeo_microbench ${bench_srcs})
    target_link_libraries(homeo_microbench PRIVATE homeo::learners homeo::robots homeo::data benchmark::benchmark benchmark::benchmark_main)
  endif()
endif()

# homeo on a real single-node Slurm cluster (tests/slurm/slurm-cluster.sh, docs/cluster.md);
# skipped (exit 77), not passed, where the daemons cannot run. Not in the sanitizer builds: it
# tests the cluster path end to end, and the merge it drives is tested in-process there.
if(NOT HOMEO_SANITIZE)
  add_test(NAME SlurmCluster COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm-cluster.sh $<TARGET_FILE:homeo>)
  set_tests_properties(SlurmCluster PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 RUN_SERIAL TRUE)
endif()
