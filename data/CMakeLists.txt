add_library(homeo_data
  src/trajectory_file.cc
  src/zlib_block.cc
  src/results_db.cc
)
add_library(homeo::data ALIAS homeo_data)
target_include_directories(homeo_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(homeo_data PUBLIC homeo::core PRIVATE PkgConfig::HDF5 SQLite::SQLite3 ZLIB::ZLIB)
