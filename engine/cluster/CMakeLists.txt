add_library(homeo_cluster
  src/slurm.cc
)
add_library(homeo::cluster ALIAS homeo_cluster)
target_include_directories(homeo_cluster PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_cluster PUBLIC homeo::run PRIVATE tomlplusplus::tomlplusplus homeo_build_info)
