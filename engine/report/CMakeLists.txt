add_library(homeo_report
  src/table_format.cc
  src/pareto.cc
  src/report.cc
  src/claims.cc
  src/reproduction.cc
  src/gnuplot.cc
  src/render_markdown.cc
  src/render_html.cc
)
add_library(homeo::report ALIAS homeo_report)
target_include_directories(homeo_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_report PUBLIC homeo::run homeo::analysis PRIVATE homeo_build_info)
