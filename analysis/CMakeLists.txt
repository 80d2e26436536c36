add_library(homeo_analysis
  src/metrics.cc
  src/pareto.cc
  src/stats.cc
)
add_library(homeo::analysis ALIAS homeo_analysis)
target_include_directories(homeo_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
