add_library(homeo_spec
  src/spec.cc
  src/schema.cc
)
add_library(homeo::spec ALIAS homeo_spec)
target_include_directories(homeo_spec PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_spec PUBLIC homeo::kinds PRIVATE tomlplusplus::tomlplusplus homeo_build_info)
