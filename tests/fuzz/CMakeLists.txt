# libFuzzer target for the spec parser and expander (clang only):
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DHOMEO_FUZZ=ON -DBUILD_TESTING=OFF
#   build-fuzz/bin/spec_fuzzer -max_total_time=60 <corpus dir> studies tests/specs/bad
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HOMEO_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
endif()
add_executable(spec_fuzzer spec_fuzzer.cc)
target_compile_options(spec_fuzzer PRIVATE -fsanitize=fuzzer)
target_link_options(spec_fuzzer PRIVATE -fsanitize=fuzzer)
target_link_libraries(spec_fuzzer PRIVATE homeo::spec)
